"""The summaries of MuJoCo results name the MuJoCo release that computed them (its
contact solver sets every cost); the analytic plants' summaries keep their bytes."""

from __future__ import annotations

from pathlib import Path

from linterp.report.experiments import _scenario_lines
from linterp.report.table1 import _describe_source

META = {
    "plant": "mujoco",
    "reference": "circles",
    "versions": {"numpy": "2.4.6", "mujoco": "9.9.1"},
}
TUNE = {"p": 1, "n": 200, "v_law": "lsq", "seed": 0, "version": "0.1.0"}


def test_experiment_summary_names_the_mujoco_release():
    (line,) = [ln for ln in _scenario_lines("circles", META) if ln.startswith("Plant:")]
    assert line == "Plant: `mujoco` (MuJoCo 9.9.1); reference: circles."
    analytic = dict(META, plant="pioneer", versions={"numpy": "2.4.6"})
    (line,) = [ln for ln in _scenario_lines("circles", analytic) if ln.startswith("Plant:")]
    assert line == "Plant: `pioneer`; reference: circles."


def test_table1_provenance_names_the_mujoco_release():
    path = Path("tune_li_lsq_p1.parquet")
    mj = _describe_source(path, TUNE | {"versions": {"numpy": "2", "mujoco": "9.9.1"}})
    assert mj.endswith("linterp 0.1.0, MuJoCo 9.9.1")
    assert _describe_source(path, TUNE | {"versions": {"numpy": "2"}}).endswith("linterp 0.1.0")
