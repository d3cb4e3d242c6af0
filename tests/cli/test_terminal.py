"""What the terminal shows: the run's header before the run, the bar on stderr (never
glued to a summary), robust tuning's bar moving early, wall time with start-up."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys

import pytest
from helpers import ROOT, small_config

from linterp.api import robust_tune, tune
from linterp.scenario.sets import SETS_DIR

pty = pytest.importorskip("pty")


def _recorder(events):
    @contextlib.contextmanager
    def progress(description, total, unit="sims"):
        events.append(("bar", description))
        yield lambda k: events.append(("count", k))
        events.append(("bar closed", description))

    return progress


def test_tune_hears_the_start_before_the_run_and_the_result_after(tmp_path):
    events = []
    tune(p="0,1", n=6, config=small_config(), out=tmp_path, jobs=1, backend="sequential",
         progress=_recorder(events), on_start=lambda s: events.append(("start", s.p)),
         on_result=lambda r: events.append(("result", r.summary.spec.p)))  # fmt: skip
    kinds = [e[0] for e in events if e[0] != "count"]
    assert kinds == ["start", "bar", "bar closed", "result"] * 2
    assert [e[1] for e in events if e[0] in ("start", "result")] == [0, 0, 1, 1]


def test_robust_bar_moves_in_at_least_four_blocks_per_worker(tmp_path):
    text = (SETS_DIR / "robust-v1.toml").read_text().replace("duration = 40.0", "duration = 2.0")
    sset = tmp_path / "tiny.toml"
    sset.write_text(text.replace('name = "robust-v1"', 'name = "tiny"'))
    events = []
    robust_tune(p=0, scenario_set=str(sset), n=40, n_scenarios=2, jobs=1, backend="sequential",
                out=tmp_path, progress=_recorder(events), config=small_config(),
                on_start=lambda s: events.append(("start", s.p)))  # fmt: skip
    counts = [e[1] for e in events if e[0] == "count"]
    assert events[0] == ("start", 0)
    # before: one block of 1024 candidates (2048 // S), the bar jumped from 0 to 40
    assert len(counts) >= 4 and counts[-1] == 40 and counts[0] < 40


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="needs /proc and a pty")
def test_bar_on_the_terminal_leaves_stdout_clean(tmp_path):
    """stderr a terminal, stdout a file: the file holds the header first, then the
    summary, and not a frame of the bar; the wall time names the start-up too."""
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), TERM="xterm")
    master, slave = pty.openpty()
    with open(tmp_path / "stdout.txt", "wb") as out:
        proc = subprocess.run(
            [sys.executable, "-m", "linterp", "tune", "--p", "1", "--n", "3000", "--jobs", "1",
             "--set", "simulation.n_steps=200", "--out", str(tmp_path / "r")],
            stdin=slave, stdout=out, stderr=slave, env=env, timeout=300,
        )  # fmt: skip
    os.close(slave)
    os.close(master)
    assert proc.returncode == 0
    text = (tmp_path / "stdout.txt").read_text()
    lines = text.splitlines()
    assert lines[0].startswith("tune li p=1  n=3000") and "ETA" not in text and "\r" not in text
    wall = next(ln for ln in lines if "wall time" in ln)
    run_s, since = (float(w) for w in wall.replace(";", "").split() if w.replace(".", "").isdigit())
    assert "since the command started (start-up included)" in wall and since >= run_s
