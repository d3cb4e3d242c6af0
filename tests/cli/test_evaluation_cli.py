"""The evaluation's options of `linterp robust` and `linterp validate` from the command line."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from linterp.cli import app
from linterp.io.results import read_tune
from linterp.scenario.sets import SETS_DIR

runner = CliRunner()


def _short_limits(tmp_path):
    text = (SETS_DIR / "limits.toml").read_text().replace("duration = 40.0", "duration = 4.0")
    f = tmp_path / "lim.toml"
    f.write_text(text.replace('name = "limits"', 'name = "lim"'))
    return f


def test_window_families_and_reversing_from_the_command_line(tmp_path):
    sset = _short_limits(tmp_path)
    args = ["robust", "--p", "0", "--n", "4", "--n-scenarios", "10", "--scenario-set", str(sset),
            "--cost", "window", "--window", "late:1:4", "--max-reversing-share", "1",
            "--out", str(tmp_path), "--jobs", "1", "--quiet"]  # fmt: skip
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    assert "families    max of the per-family values" in res.output
    assert "(unpassable)" in res.output
    cand = tmp_path / "tune_lim_li_p0_candidates.parquet"
    df, meta = read_tune(cand)
    assert meta["window"] == "late:1:4" and meta["max_reversing_share"] == 1.0
    assert meta["families"]["unpassable"] == ["squares", "beyond the speed limit"]
    assert {"reversing_share_max", "time_to_reach_median", "peak_error_median", "jerk_mean"} <= set(
        df
    )
    res = runner.invoke(app, ["validate", "--gains", str(cand), "--scenario-set", str(sset),
                              "--n-scenarios", "12", "--cost", "window", "--out", str(tmp_path)])  # fmt: skip
    assert res.exit_code == 0, res.output
    s = json.loads((tmp_path / "validate_tune_lim_li_p0_candidates.json").read_text())
    assert s["window"] == "late:1:4" and sum(r["n"] for r in s["families"]) == 12
    assert "per family" in res.output


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (["--window", "late:5:2"], "window must be"),
        (["--window", "common"], "common needs a comparison"),
        (["--max-reversing-share", "1.5"], "--max-reversing-share"),
    ],
)
def test_bad_evaluation_options(tmp_path, extra, fragment):
    out = tmp_path / "never"
    res = runner.invoke(app, ["robust", "--p", "0", "--n", "2", "--scenario-set", "offset",
                              "--out", str(out), *extra])  # fmt: skip
    assert res.exit_code == 2 and fragment in res.stderr, res.output
    assert not out.exists()
