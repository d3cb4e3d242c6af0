"""The progress bar on a real terminal: Ctrl-C during a loky run with step reports.

With the bar shown, loky worker processes report through a multiprocessing manager
process; a Ctrl-C (SIGINT to the whole foreground group, as a terminal sends it) must still
end the run with the one resume line and exit code 130, and leave no process behind.
"""

from __future__ import annotations

import os
import re
import select
import signal
import subprocess
import sys
import time

import pytest
from helpers import ROOT, alive

pty = pytest.importorskip("pty")


def _read(fd, out: bytearray, limit_s: float) -> None:
    r, _, _ = select.select([fd], [], [], limit_s)
    if r:
        try:
            out += os.read(fd, 65536)
        except OSError:  # the terminal closed with the process
            pass


def _children(pid: int) -> list[int]:
    ps = subprocess.run(["ps", "--ppid", str(pid), "-o", "pid="], capture_output=True, text=True)
    return [int(x) for x in ps.stdout.split()]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="needs /proc and a pty")
def test_ctrl_c_with_the_bar_and_loky_step_reports(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), LINTERP_NATIVE="0")
    master, slave = pty.openpty()
    args = ["tune", "--p", "2", "--n", "40000", "--jobs", "2", "--out", str(tmp_path)]
    proc = subprocess.Popen(
        [sys.executable, "-m", "linterp", *args],
        stdin=slave,
        stdout=slave,
        stderr=slave,
        env=env,
        start_new_session=True,
    )
    os.close(slave)
    out = bytearray()
    try:
        deadline = time.monotonic() + 120
        moving = re.compile(rb"\b([1-9]\d*)/40000")  # the bar shows a count that moved
        while not moving.search(out) and time.monotonic() < deadline and proc.poll() is None:
            _read(master, out, 0.2)
        assert moving.search(out), out.decode(errors="replace")[-2000:]
        kids = _children(proc.pid)
        assert len(kids) >= 3  # two workers and the manager at least
        os.killpg(proc.pid, signal.SIGINT)
        while proc.poll() is None and time.monotonic() < deadline:
            _read(master, out, 0.2)
        _read(master, out, 0.5)
        text = out.decode(errors="replace")
        assert proc.returncode == 130, text[-2000:]
        assert "interrupted: " in text and "--resume" in text
        assert "Traceback" not in text
        gone = time.monotonic() + 30
        while any(alive(k) for k in kids) and time.monotonic() < gone:
            time.sleep(0.1)
        assert not [k for k in kids if alive(k)]
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)
