"""After the simulation, writing the figures and a plant's artifacts (the planar GIF) shows progress."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from PIL import Image

from ruledsl.cli.common import ProgressBar
from ruledsl.run.loop import RunSpec, run
from tests.ruledsl.cli.test_cli_run import TOY_RULES
from tests.toyplant import ToyPlant


class CountingToy(ToyPlant):
    """A toy plant whose artifact is written in three counted steps, like the planar GIF's frames."""

    def artifacts(self, out_dir, progress=None):
        p = Path(out_dir) / "toy.gif"
        for i in range(4):
            if progress is not None:
                progress("toy.gif", i, 3)
        p.write_text("frames\n")
        return [p]


def test_the_runner_reports_figures_and_counted_artifact_steps(tmp_path):
    rules = tmp_path / "toy.rules"
    rules.write_text(TOY_RULES)
    seen: list[dict] = []
    summary = run(RunSpec(ruleset=rules, plant="tests.ruledsl.run.test_progress_stages:CountingToy", out=tmp_path / "o"),
                  progress=seen.append)
    assert summary["artifacts"] == ["toy.gif"]
    stages = [i for i in seen if "stage" in i]
    assert stages == [{"stage": "figures"}] + [{"stage": "toy.gif", "step": i, "steps": 3} for i in range(4)]
    assert seen[-1].get("done") is True and seen.index(stages[-1]) < len(seen) - 1  # stages come before the end


def test_a_plant_whose_artifacts_take_no_progress_still_works(tmp_path):
    rules = tmp_path / "toy.rules"
    rules.write_text(TOY_RULES)
    seen: list[dict] = []
    summary = run(RunSpec(ruleset=rules, plant="tests.toyplant:ToyPlant", out=tmp_path / "o"), progress=seen.append)
    assert summary["artifacts"] == ["toy-artifact.txt"]
    assert [i["stage"] for i in seen if "stage" in i] == ["figures"]


def test_the_bar_shows_the_file_being_written_and_its_count():
    buf = io.StringIO()
    bar = ProgressBar(buf, force=True)
    bar({"t": 1.0, "cycle": 1, "cycles": 1, "phase": "fill", "wall_s": 0.5})
    bar({"stage": "figures"})
    bar({"stage": "animation.gif", "step": 0, "steps": 171})
    bar({"stage": "animation.gif", "step": 171, "steps": 171})
    lines = buf.getvalue().split("\r")
    assert "writing figures" in lines[-3] and lines[-3].startswith("[" + "#" * ProgressBar.WIDTH + "]")
    assert lines[-2].startswith("[" + "-" * ProgressBar.WIDTH + "] writing animation.gif  0/171")
    assert lines[-1].startswith("[" + "#" * ProgressBar.WIDTH + "] writing animation.gif  171/171")
    bar({"done": True})
    assert buf.getvalue().endswith("\r")  # the line is wiped at the end


def test_planar_gif_reports_every_frame(tmp_path):
    """plants.planar.view draws recorded frames into a GIF and reports each one (no pymunk run needed)."""
    from plants.planar.view import write_artifacts

    rng = np.random.default_rng(0)

    def frame(t: float) -> dict:
        pos = rng.uniform([0.0, 0.0], [4.0, 2.0], size=(40, 2)).astype(np.float32)
        return {"t": t, "pos": pos, "lane": np.zeros(40, dtype=int), "r": np.full(40, 0.05, dtype=np.float32),
                "bodies": [(1.0 + t, 1.0, 0.0), (2.0 + t, 1.5, 0.1), (3.0 + t, 1.0, 0.0), (0.5 + t, 0.8, 0.0),
                           (2.0 + t, 0.8, 0.0)],
                "inputs": {"throttle": 0.5, "gear": "F1"}, "payload": 0.0, "delivered": 0.0, "haul": False,
                "edge": (3.5 + t, 0.1)}

    class Sim:
        def __init__(self):
            self.geometry = {"chassis": [(-1, -0.3), (1, -0.3), (1, 0.3), (-1, 0.3)], "arm_half": 0.8,
                             "bucket": [(0, 0), (0.3, -0.3), (0.6, 0)], "R": 0.6}
            self.frames = [frame(0.2 * k) for k in range(5)]
            self.snapshot = self.frames[2]
            self.frame_interval = 0.2

    calls: list[tuple] = []
    written = write_artifacts(Sim(), tmp_path, animate=True, progress=lambda *a: calls.append(a))
    assert [p.name for p in written] == ["planar_snapshot.png", "animation.gif"]
    assert calls == [("planar_snapshot.png", 0, 1)] + [("animation.gif", i, 5) for i in range(6)]
    with Image.open(tmp_path / "animation.gif") as gif:
        assert gif.n_frames == 5
