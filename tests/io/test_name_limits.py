"""Names that fit: a temporary file's name stays short in any script, and a label that
passes the 255-byte check is written."""

from __future__ import annotations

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
