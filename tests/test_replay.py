"""The shared replay, picture and GIF helpers of the simulated domains (coast_z3.sim.execute,
coast_z3.sim.images); the pick-and-place loop itself runs in each domain's end-to-end test."""

from __future__ import annotations

import numpy as np
import pytest

from coast_z3.errors import CoastZ3Error
from coast_z3.sim.execute import ExecutionReport, replay
from coast_z3.sim.fixtures import add_table
from coast_z3.sim.geometry import Pose
from coast_z3.sim.images import draw_label, png_bytes, render_image, write_gif
from coast_z3.sim.world import Camera, World

CAMERA = Camera(target=(0.5, 0.0, 0.0), distance=1.0, yaw=90.0, pitch=-60.0, width=64,
                height=48)


def _world() -> World:
    world = World()
    add_table(world)
    world.add_box("cube", (0.04, 0.04, 0.04), (0.5, 0.0, 0.021))
    return world


def test_replay_checks_where_bodies_are_then_asks_the_domain(tmp_path):
    judged = []

    def judge(report: ExecutionReport) -> ExecutionReport:
        judged.append(report.errors["cube"])
        return ExecutionReport(False, "the domain's goal is not met", report.errors)

    gif = tmp_path / "run.gif"
    with _world() as world:
        run = replay(world, [], {"cube": world.pose("cube")}, camera=CAMERA, gif=str(gif),
                     judge=judge)
        assert (run.ok, run.reason) == (False, "the domain's goal is not met")
        assert judged and judged[0] < 0.005  # the cube stayed; the domain had the last word
        assert run.frames >= 2 and gif.read_bytes()[:6] == b"GIF89a"
        elsewhere = {"cube": Pose((0.5, 0.3, 0.021))}
        run = replay(world, [], elsewhere, camera=CAMERA, judge=judge)
        assert not run.ok and "cube is 0.300 m off" in run.reason and run.frames == 0
        assert len(judged) == 1  # a body not where planned: no goal check


def test_pictures_label_encode_and_a_gif_that_cannot_be_written_names_its_path(tmp_path):
    from PIL import ImageDraw

    with _world() as world:
        image = render_image(world, CAMERA)
    assert image.size == (64, 48)
    draw_label(ImageDraw.Draw(image), (32, 24), "x")
    around = np.asarray(image.crop((26, 18, 39, 31)))
    assert np.all(around == 255, axis=2).sum() > 20  # the label's white box
    assert around.min() < 80  # and the dark text in it
    assert png_bytes(image)[:8] == b"\x89PNG\r\n\x1a\n"
    write_gif([], str(tmp_path / "none.gif"))
    assert not (tmp_path / "none.gif").exists()  # no frames, no file
    with pytest.raises(CoastZ3Error, match="cannot write .*no-such-dir"):
        write_gif([image], str(tmp_path / "no-such-dir" / "x.gif"))
