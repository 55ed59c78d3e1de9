"""examples/highway_rollout.py: the table for both safety modes, files and GIF, and Ctrl-C keeping what was collected."""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

from PIL import Image

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "highway_rollout.py"
ENV = {**os.environ, "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy"}


def test_rollout_writes_table_files_plot_and_gif(tmp_path):
    result = subprocess.run([sys.executable, str(EXAMPLE), "--episodes", "2", "--out", str(tmp_path)], capture_output=True, text=True, timeout=300, env=ENV)
    assert result.returncode == 0, result.stderr
    table = [line for line in result.stdout.splitlines() if line.startswith("| ")]
    policies = ["chicken", "always-yield", "never-yield"]
    assert [tuple(cell.strip() for cell in line.split("|")[1:3]) for line in table[1:]] == [
        (mode, policy) for mode in ("envelope", "none") for policy in policies]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["complete"] and [s["episodes"] for s in summary["summary"]] == [2] * 6  # 2, not the default
    assert summary["config"]["safety"] == ["envelope", "none"]
    assert all(0 <= s["crash_rate"] <= 1 and 0 <= s["through_rate"] <= 1 and s["mean_return"] < 0 for s in summary["summary"])
    for s in summary["summary"]:  # "none" never brakes for the envelope
        assert s["safety"] == "envelope" or s["ego_envelope_brakes"] == s["ego_emergency_stops"] == s["traffic_emergency_stops"] == 0
    lines = (tmp_path / "episodes.csv").read_text().splitlines()
    assert len(lines) == 1 + 12 and lines[0].startswith("safety,policy,episode,seed,")  # 2 modes x 3 policies x 2
    assert (tmp_path / "summary.png").stat().st_size > 0 and (tmp_path / "summary.svg").stat().st_size > 0
    gif = Image.open(tmp_path / "episode.gif")
    assert gif.n_frames > 5 and gif.size == (900, 260)


def test_one_safety_mode(tmp_path):
    result = subprocess.run([sys.executable, str(EXAMPLE), "--episodes", "1", "--safety", "none", "--no-gif", "--out", str(tmp_path)],
                            capture_output=True, text=True, timeout=300, env=ENV)
    assert result.returncode == 0, result.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert [(s["safety"], s["policy"]) for s in summary["summary"]] == [("none", p) for p in ("chicken", "always-yield", "never-yield")]
    assert not (tmp_path / "episode.gif").exists()


def test_ctrl_c_writes_partial_results_marked_incomplete(tmp_path):
    process = subprocess.Popen([sys.executable, str(EXAMPLE), "--episodes", "100000", "--out", str(tmp_path)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    seen = ""
    deadline = time.monotonic() + 120
    while max(map(int, re.findall(r"\| (\d+)/", seen)), default=0) < 3 and time.monotonic() < deadline:  # tqdm's count
        seen += process.stderr.read(1)
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["complete"] is False and summary["summary"][0]["episodes"] >= 3
    assert "INCOMPLETE" in stdout and "Traceback" not in stderr
