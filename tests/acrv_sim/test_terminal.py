"""The long commands' progress: one line redrawn in place on a terminal, a line every
ACRV_PROGRESS_PERIOD_S of wall time otherwise (acrv_sim.terminal), seen through a real
pseudo-terminal and a real pipe."""

from __future__ import annotations

import io
import json
import os
import pty
import re
import select
import subprocess
import sys
import time
from pathlib import Path

import pytest

from acrv_sim.recording.flight_log import load_flight_log
from acrv_sim.terminal import PERIOD_VARIABLE, ProgressLine

SHORT = ["--engine", "inprocess", "--set", "termination.max_time_s=60"]
PROGRESS = re.compile(r"t = +[0-9.]+ s  altitude")


def test_terminal_line_is_redrawn_in_place_and_ended_once() -> None:
    out = io.StringIO()
    line = ProgressLine(stream=out, tty=True)
    line.update("one")
    line.update("two")  # within the redraw period: not drawn
    line.update("three", force=True)
    line.close("four")
    text = out.getvalue()
    assert text == "\rone\x1b[K\rthree\x1b[K\rfour\x1b[K\n"


def test_log_gets_a_line_per_period(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(PERIOD_VARIABLE, "0.05")
    out = io.StringIO()
    line = ProgressLine(stream=out, tty=False)
    for i in range(6):
        line.update(f"step {i}")
        time.sleep(0.03)
    line.close()
    lines = out.getvalue().splitlines()
    assert lines[0] == "step 0" and 2 <= len(lines) <= 4  # every other update, about
    monkeypatch.setenv(PERIOD_VARIABLE, "not a number")
    assert ProgressLine(stream=io.StringIO(), tty=False).period_s == 10.0


def run_in_pty(argv: list[str], timeout_s: float = 300.0) -> tuple[int, bytes]:
    """Run argv with stdin/stdout/stderr on a new pseudo-terminal; (exit status, all output)."""
    main, child = pty.openpty()
    process = subprocess.Popen(argv, stdin=child, stdout=child, stderr=child, close_fds=True)
    os.close(child)
    output = b""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        ready, _, _ = select.select([main], [], [], 0.5)
        if ready:
            try:
                chunk = os.read(main, 65536)
            except OSError:  # the child side closed: all read
                break
            if not chunk:
                break
            output += chunk
        elif process.poll() is not None:
            break
    os.close(main)
    return process.wait(timeout=30), output


def test_a_run_on_a_terminal_shows_one_updating_line(tmp_path: Path) -> None:
    code, output = run_in_pty(
        [sys.executable, "-m", "acrv_sim.cli", "run", *SHORT, "--out", str(tmp_path / "r")]
    )
    text = output.decode(errors="replace")
    assert code == 0, text[-2000:]
    redraws = re.findall(r"\r" + PROGRESS.pattern, text)
    assert redraws, text[-2000:]
    # every progress update is a redraw: no progress text starts a line of its own
    progress_lines = [ln for ln in text.replace("\r\n", "\n").split("\n") if PROGRESS.search(ln)]
    assert len(progress_lines) == 1, progress_lines[:5]


@pytest.mark.parametrize(("period", "expected"), [("1000", 1), ("0", 61)])
def test_a_piped_run_prints_a_line_per_period(tmp_path: Path, period: str, expected: int) -> None:
    """Period 1000 s: the first update only; period 0: every update (one per simulated second,
    t = 0 ... 60 s)."""
    result = subprocess.run(
        [sys.executable, "-m", "acrv_sim.cli", "run", *SHORT, "--out", str(tmp_path / "r")],
        capture_output=True,
        text=True,
        env={**os.environ, PERIOD_VARIABLE: period},
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    lines = [ln for ln in result.stderr.splitlines() if PROGRESS.search(ln)]
    assert "\r" not in result.stderr
    assert len(lines) == expected


def test_a_run_whose_terminal_goes_away_still_ends_with_its_files(tmp_path: Path) -> None:
    """The terminal window is closed mid-flight (the pseudo-terminal's other side is gone, so
    every write to it fails with EIO): the progress line stops, the run still stops its nodes
    and writes its summary and bag."""
    main, child = pty.openpty()
    out = tmp_path / "r"
    flight = ["--set", "termination.max_time_s=60"]  # the ROS engine: nodes to stop, a bag
    cmd = [sys.executable, "-m", "acrv_sim.cli", "run", *flight, "--out", str(out)]
    process = subprocess.Popen(cmd, stdin=child, stdout=child, stderr=child, close_fds=True)
    os.close(child)
    seen = b""
    deadline = time.monotonic() + 240
    while not PROGRESS.search(seen.decode(errors="replace")) and time.monotonic() < deadline:
        if select.select([main], [], [], 0.5)[0]:
            seen += os.read(main, 65536)
    os.close(main)  # the window is gone
    process.wait(timeout=300)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is True, summary
    assert summary["sim_time_s"] == pytest.approx(60.0)
    assert len(load_flight_log(out).topics["/acrv/plant/state"]["step"]) == 6001
