"""Outputs: a temporary file's name stays short in any script, a label that passes the
255-byte check is written, and one `robust` run holds its --out."""

from __future__ import annotations

import pytest
from helpers import TABLE1
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from linterp._files import temp_prefix
from linterp.cli import app

runner = CliRunner()


@given(st.text(min_size=1, max_size=300))
def test_a_temporary_name_is_at_most_82_bytes(name):
    prefix = temp_prefix(name)
    assert len(prefix.encode()) <= 82 and prefix.startswith(".") and prefix.endswith(".")
    assert name.startswith(prefix[1:-1])


def test_a_label_of_57_emoji_is_written(tmp_path):
    label = "\U0001f600" * 57  # validate_{label}.parquet: 245 bytes, within the 255
    tune = ["tune", "--p", "1", "--n", "4", "--config", str(TABLE1), "--quiet",
            "--set", "simulation.n_steps=20", "--out", str(tmp_path / "t")]  # fmt: skip
    assert runner.invoke(app, tune).exit_code == 0
    res = runner.invoke(app, ["validate", "--gains", str(tmp_path / "t" / "tune_li_lsq_p1.parquet"),
                              "--scenario-set", "nominal", "--n-scenarios", "2", "--label", label,
                              "--out", str(tmp_path / "v")])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert (tmp_path / "v" / f"validate_{label}.parquet").is_file()
    assert (tmp_path / "v" / f"validate_{label}.json").is_file()


def test_a_second_robust_run_into_one_out_is_refused_at_once(tmp_path):
    from linterp._files import locked_dir

    out = tmp_path / "o"
    out.mkdir()
    args = ["robust", "--p", "1", "--n", "4", "--n-scenarios", "2", "--scenario-set", "nominal",
            "--config", str(TABLE1), "--set", "simulation.n_steps=20", "--quiet", "--out", str(out)]  # fmt: skip
    with locked_dir(out):  # as a running `robust` holds it
        res = runner.invoke(app, args)
    err = res.stderr.strip()
    assert res.exit_code == 2 and len(err.splitlines()) == 1 and "in use by" in err, err
    assert list(out.iterdir()) == []
    assert runner.invoke(app, args).exit_code == 0  # released: it runs


def _fail_on(monkeypatch, module, name, nth=1):
    """``module.name`` raising a full disk on its ``nth`` call."""
    import errno

    from linterp.errors import WriteFailed

    real, calls = getattr(module, name), []

    def failing(*args, **kwargs):
        calls.append(args)
        if len(calls) == nth:
            raise WriteFailed(f"cannot write: {errno.errorcode[errno.ENOSPC]}")
        return real(*args, **kwargs)

    monkeypatch.setattr(module, name, failing)
    return calls


def test_a_robust_run_whose_history_cannot_be_written_leaves_no_table(tmp_path, monkeypatch):
    import linterp.tuning.robust_tune as rt

    calls = _fail_on(monkeypatch, rt, "write_history")
    args = ["robust", "--p", "1", "--n", "4", "--n-scenarios", "2", "--scenario-set", "nominal",
            "--config", str(TABLE1), "--set", "simulation.n_steps=20", "--quiet",
            "--out", str(tmp_path / "o")]  # fmt: skip
    res = runner.invoke(app, args)
    assert calls and res.exit_code != 0 and "Traceback" not in res.output
    assert not (tmp_path / "o").exists() or list((tmp_path / "o").iterdir()) == []


@pytest.mark.parametrize("method", ["sobol", "cmaes"])
def test_a_search_whose_history_cannot_be_written_leaves_no_table(tmp_path, monkeypatch, method):
    """The candidates table and its history are one transaction: before, the candidates
    stayed behind alone when the history's write met a full disk."""
    import linterp.tuning.search as S

    calls = _fail_on(monkeypatch, S, "write_history")
    args = ["search", "--p", "1", "--method", method, "--budget", "4", "--config", str(TABLE1),
            "--set", "simulation.n_steps=20", "--quiet", "--out", str(tmp_path / "o")]  # fmt: skip
    res = runner.invoke(app, args)
    assert calls and res.exit_code == 2 and "Traceback" not in res.output, res.output
    assert not (tmp_path / "o").exists()


def test_a_validation_that_cannot_be_written_leaves_no_out(tmp_path, monkeypatch):
    import linterp.io.results as R

    tune = ["tune", "--p", "1", "--n", "4", "--config", str(TABLE1), "--quiet",
            "--set", "simulation.n_steps=20", "--out", str(tmp_path / "t")]  # fmt: skip
    assert runner.invoke(app, tune).exit_code == 0
    calls = _fail_on(monkeypatch, R, "write_frame")
    res = runner.invoke(app, ["validate", "--gains", str(tmp_path / "t" / "tune_li_lsq_p1.parquet"),
                              "--scenario-set", "nominal", "--n-scenarios", "2",
                              "--out", str(tmp_path / "v")])  # fmt: skip
    assert calls and res.exit_code != 0 and "Traceback" not in res.output
    assert not (tmp_path / "v").exists()


@pytest.mark.parametrize("command", ["validate", "robust"])
def test_ctrl_c_during_a_scenario_set_evaluation_is_one_line_and_130(tmp_path, command):
    """Before the compiled C loop, SIGINT here surfaced as a CPUDispatcher SystemError of
    77-88 lines and exit 1; the promise holds on the C loop: one line, exit 130."""
    import signal
    import subprocess
    import sys
    import time

    gains = tmp_path / "t" / "tune_li_lsq_p1.parquet"
    tune = ["tune", "--p", "1", "--n", "4", "--config", str(TABLE1), "--quiet",
            "--set", "simulation.n_steps=20", "--out", str(tmp_path / "t")]  # fmt: skip
    assert runner.invoke(app, tune).exit_code == 0
    args = {
        "validate": ["validate", "--gains", str(gains), "--n-scenarios", "20000"],
        "robust": ["robust", "--p", "1", "--n", "400", "--n-scenarios", "50", "--jobs", "1",
                   "--config", str(TABLE1)],
    }[command] + ["--scenario-set", "robust", "--out", str(tmp_path / "o")]  # fmt: skip
    proc = subprocess.Popen([sys.executable, "-m", "linterp", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    time.sleep(6)  # imported and simulating: a whole run takes over a minute
    assert proc.poll() is None, "finished before the interrupt"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
