"""Pictures of a simulated scene: a camera's render as an image, names drawn on it, PNG bytes,
an animated GIF of an executed plan.

Every simulated domain shows the VLM a labelled render of its scene and writes ``--gif``
recordings; these are the parts that do not depend on the domain (which camera, which
labels where, which frames are the domain's). PIL is imported when a picture is made, so
planning without pictures never loads it.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from typing import Any

from ..errors import CoastZ3Error
from .world import Camera, World

#: milliseconds a GIF frame is shown (the recorder takes one every 150 physics steps, 0.625
#: simulated seconds: the replay runs about eight times faster than real time)
GIF_FRAME_MS = 80


def render_image(world: World, camera: Camera) -> Any:
    """``camera``'s render of ``world`` as a PIL image."""
    from PIL import Image

    return Image.fromarray(world.render(camera))


def draw_label(draw: Any, centre: tuple[float, float], text: str) -> None:
    """``text`` in black on a white box centred at pixel ``centre`` (``draw``: a PIL
    ``ImageDraw``): readable on any background the scene has."""
    u, v = centre
    box = draw.textbbox((0, 0), text)
    w, h = box[2] - box[0], box[3] - box[1]
    draw.rectangle((u - w / 2 - 2, v - h / 2 - 2, u + w / 2 + 2, v + h / 2 + 2),
                   fill=(255, 255, 255))
    draw.text((u - w / 2, v - h / 2 - box[1]), text, fill=(0, 0, 0))


def png_bytes(image: Any) -> bytes:
    """``image`` (PIL) encoded as PNG."""
    buffer = io.BytesIO()
    image.save(buffer, format="PNG")
    return buffer.getvalue()


def write_gif(frames: Sequence[Any], path: str) -> None:
    """``frames`` (PIL images) as an endless animated GIF at ``path``; nothing when there
    are no frames. A path that cannot be written is a :class:`CoastZ3Error` naming it."""
    if not frames:
        return
    try:
        frames[0].save(path, save_all=True, append_images=list(frames[1:]),
                       duration=GIF_FRAME_MS, loop=0, optimize=False)
    except OSError as error:
        raise CoastZ3Error(f"cannot write {path}: {error.strerror}") from None
