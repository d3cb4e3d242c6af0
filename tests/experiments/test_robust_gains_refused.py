"""`experiment --gains robust` refuses a controller that has no robust gains, instead of
running it silently with the config's hand-set gains."""

from __future__ import annotations

from helpers import ROOT
from typer.testing import CliRunner

from linterp.cli import app

runner = CliRunner()


def test_missing_robust_controller_is_refused_before_any_work(tmp_path):
    res = tmp_path / "res"
    (res / "robust").mkdir(parents=True)
    (res / "robust" / "tune_robust_li_p0_candidates.parquet").write_bytes(b"")  # C1 only
    out = tmp_path / "exp"
    r = runner.invoke(app, ["experiment", "square", "--gains", "robust", "--results", str(res),
                            "--controllers", "C1,C4", "--out", str(out),
                            "--config", str(ROOT / "configs/experiments.toml")])  # fmt: skip
    assert r.exit_code == 2, r.output
    assert "no robust gains for C4 (tune_robust_vfo_p0_candidates.parquet)" in r.stderr
    assert "C1" not in r.stderr.split("for ")[1].split(" in ")[0]
    assert "--controllers" in r.stderr and not out.exists()
    assert not (res / "robust" / "gains").exists()  # nothing exported either
