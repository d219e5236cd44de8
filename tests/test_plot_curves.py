"""scripts/plot_curves.py: resumed runs read as one curve, a PNG written, bad input one line."""
import os
import subprocess
import sys

import pytest

from tests.conftest import script

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
plot_curves = script("plot_curves")


def write_run(d, steps, box=False):
    from torch.utils.tensorboard import SummaryWriter

    w = SummaryWriter(str(d))
    for s in steps:
        w.add_scalar("Train/mean_episode_length", 10.0 * s, s)
        w.add_scalar("/jump/apex", 0.01 * s, s)
        if box:
            w.add_scalar("/terrain/box_height", 0.05 * s, s)
            w.add_scalar("/terrain/on_box", 0.1, s)
    w.close()


def test_resumed_runs_join_and_png_is_written(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    write_run(a, range(0, 5))
    write_run(b, range(3, 8))   # a resume repeats iterations 3, 4: kept once
    curves = plot_curves.read_run([str(a), str(b)], [t for t, _ in plot_curves.PANELS])
    assert curves["Train/mean_episode_length"][0] == list(range(8))
    assert curves["/jump/distance"] == ([], [])
    out = tmp_path / "c.png"
    assert plot_curves.main([str(a), str(b), "--out", str(out)]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"


def test_a_box_run_gets_the_curriculum_panels(tmp_path, capsys):
    flat, box = tmp_path / "flat", tmp_path / "box"
    write_run(flat, range(3))
    write_run(box, range(3), box=True)
    assert plot_curves.main([str(flat), "--out", str(tmp_path / "f.png")]) == 0
    assert "(4 panels)" in capsys.readouterr().out
    assert plot_curves.main(["--label", f"flat={flat}", "--label", f"box={box}", "--out", str(tmp_path / "b.png")]) == 0
    assert "(6 panels)" in capsys.readouterr().out
    assert plot_curves.read_run([str(box)], ["/terrain/box_height"])["/terrain/box_height"][1] == \
        pytest.approx([0.0, 0.05, 0.1])


def test_missing_run_is_one_line_error(tmp_path):
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "plot_curves.py"), str(tmp_path / "nope")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "is not a run directory" in r.stderr
    assert "Traceback" not in r.stderr
