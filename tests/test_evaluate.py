"""scripts/evaluate.py on the shipped bundle: both backends, JSON + Markdown + PNG."""
import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_evaluate_writes_outputs(tmp_path):
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "evaluate.py"), "--task", "go2_jump", "--trials", "5",
                        "--device", "cpu", "--out", str(tmp_path)], capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    files = set(os.listdir(tmp_path))
    assert {"eval.json", "eval.md", "velocity.png", "body_position_error.png", "foot_error.png"} <= files
    data = json.loads((tmp_path / "eval.json").read_text())
    for side in ("training_backend", "sim2sim"):
        s = data[side]["summary"]
        assert 0.0 <= s["success"] <= 1.0 and s["jump_distance_commanded"] == s["jump_distance_commanded"]
    assert "| success rate |" in (tmp_path / "eval.md").read_text()
    assert (tmp_path / "velocity.png").stat().st_size > 10_000
