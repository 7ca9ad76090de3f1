"""A pytest integration test of the APF stack: the pattern to copy into your own project.

`launch` starts the three processes of one run, supervises them and writes the run folder;
the test reads `summary.json` (the keys of `planner plan --json`) and the exit code
(0 reached, 1 another outcome, 2 bad input, 3 the stack could not start).

    python3 -m pytest clients/python/test_launch_example.py

Environment: APF_LAUNCH is the `launch` binary (default target/debug/launch, what the README builds); APF_RUNS a
folder for the run folders (default: pytest's tmp_path).
"""

import json
import os
import subprocess
from pathlib import Path

import pytest

LAUNCH = os.environ.get("APF_LAUNCH", "target/debug/launch")


@pytest.fixture
def runs(tmp_path):
    return Path(os.environ.get("APF_RUNS", tmp_path))


def run_stack(*args, run_dir, timeout=300):
    """Runs one stack to its end; returns the exit code, stdout and the summary (if any)."""
    done = subprocess.run(
        [LAUNCH, *args, "--run-dir", str(run_dir)],
        capture_output=True,
        text=True,
        timeout=timeout,  # a hung stack fails the test instead of hanging it
    )
    summary_file = run_dir / "summary.json"
    summary = json.loads(summary_file.read_text()) if summary_file.exists() else None
    return done.returncode, done.stdout + done.stderr, summary


def test_the_default_stack_reaches_the_goal(runs):
    code, out, summary = run_stack(run_dir=runs / "default")
    assert code == 0, out
    assert summary["outcome"] == "reached"
    assert summary["min_clearance"] > 0.0
    assert "open it in the viewer: rerun" in out
    # Every process's log is in the run folder.
    for name in ("planner", "sensor-sim", "viewer-bridge"):
        assert (runs / "default" / f"{name}.log").exists()


def test_a_bad_launch_file_is_exit_2_naming_the_field(runs):
    bad = runs / "bad.toml"
    runs.mkdir(parents=True, exist_ok=True)
    bad.write_text('scenario = "x.toml"\nalgorithm = "teleport"\n')
    code, out, summary = run_stack(str(bad), run_dir=runs / "bad")
    assert code == 2, out
    assert "`algorithm`" in out and "teleport" in out
    assert summary is None
