"""What the VLM sees of a toy scene: a labelled side view (PNG) and a text description.

The picture is drawn with Pillow: the table as a long bar, the goal region shaded on it,
each block a labelled rectangle whose width is to scale. The description states the same
geometry in numbers, in a stable order, so that two runs with the same seed produce the same
bytes (the transcript hashes images, and a replay must see the same prompt).
"""

from __future__ import annotations

import io

from . import ToyScene

WIDTH, HEIGHT = 800, 260
_MARGIN = 40
_COLOURS = {"red": (214, 39, 40)}
_PALETTE = ((31, 119, 180), (44, 160, 44), (148, 103, 189), (140, 86, 75), (127, 127, 127),
            (188, 189, 34), (23, 190, 207))

GRASP_SPECIFICATION = (
    "The gripper picks a block from above, whatever its neighbours: picking never fails. "
    "A placement samples a centre for the block uniformly inside the target region (the "
    "whole block must lie inside it) and then checks that the block does not overlap any "
    "other block standing on the line; a region too full for the block makes every sample "
    "collide, so that placement fails to refine.")


def _colour(name: str, index: int) -> tuple[int, int, int]:
    return _COLOURS.get(name, _PALETTE[index % len(_PALETTE)])


def render_png(geometry: ToyScene) -> bytes:
    """The scene as PNG bytes (``WIDTH`` x ``HEIGHT``, RGB)."""
    from PIL import Image, ImageDraw, ImageFont

    image = Image.new("RGB", (WIDTH, HEIGHT), (255, 255, 255))
    draw = ImageDraw.Draw(image)
    font = ImageFont.load_default()
    low, high = geometry.regions["table"]
    scale = (WIDTH - 2 * _MARGIN) / (high - low)

    def x(value: float) -> float:
        return _MARGIN + (value - low) * scale

    floor = HEIGHT - 70
    draw.rectangle([x(low), floor, x(high), floor + 14], fill=(120, 90, 60))
    for name, (a, b) in sorted(geometry.regions.items()):
        if name == "table":
            continue
        draw.rectangle([x(a), floor - 120, x(b), floor], fill=(255, 236, 179),
                       outline=(230, 160, 0), width=2)
        draw.text((x(a) + 4, floor - 116), f"{name} region", fill=(150, 90, 0), font=font)
    for index, (name, centre) in enumerate(sorted(geometry.poses.items())):
        half = geometry.widths[name] / 2
        draw.rectangle([x(centre - half), floor - 40, x(centre + half), floor - 1],
                       fill=_colour(name, index), outline=(0, 0, 0))
        draw.text((x(centre - half) + 2, floor - 56), name, fill=(0, 0, 0), font=font)
    for tick in range(int(low), int(high) + 1, 2):
        draw.line([x(tick), floor + 14, x(tick), floor + 20], fill=(0, 0, 0))
        draw.text((x(tick) - 4, floor + 24), str(tick), fill=(0, 0, 0), font=font)
    buffer = io.BytesIO()
    image.save(buffer, format="PNG", optimize=False)
    return buffer.getvalue()


def describe(geometry: ToyScene) -> str:
    """The geometric description: regions, then blocks by name, with what supports them."""
    lines = ["Scene: blocks on a line (1-D world, metres along the table).", "Regions:"]
    for name, (a, b) in sorted(geometry.regions.items()):
        lines.append(f"  {name}: interval [{a:.3f}, {b:.3f}] (length {b - a:.3f})")
    lines.append("Blocks (name, centre, width, interval occupied, regions containing it):")
    for name in sorted(geometry.poses):
        centre, width = geometry.poses[name], geometry.widths[name]
        inside = [r for r, span in sorted(geometry.regions.items())
                  if geometry.contained(name, centre, span)]
        lines.append(f"  {name}: centre {centre:.3f}, width {width:.3f}, occupies "
                     f"[{centre - width / 2:.3f}, {centre + width / 2:.3f}], in "
                     f"{', '.join(inside) or 'no region'}")
    lines.append(f"Goal: {geometry.goal_block} inside the {geometry.goal_region} region.")
    return "\n".join(lines)
