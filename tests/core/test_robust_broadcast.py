"""Per-run references and per-run plant parameters (engine, trajectories, plants, baselines).

A batch whose reference is (N+1, B) and whose Pioneer has (6, B) parameters must give,
bit for bit, the runs of each column alone with a shared reference and its own
parameter set; a shared reference tiled into columns must change nothing.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import ROOT

from linterp.core.baselines import VFO, Kanayama
from linterp.core.controllers import LinearInterpolation
from linterp.core.engine import simulate
from linterp.core.trajectories import Reference, circle, sinusoid
from linterp.errors import LinterpError
from linterp.plants import PIONEER_PARAMETERS, Pioneer

TS = 0.1
N = 120


def _stack(refs: list[Reference]) -> Reference:
    cols = {f: np.stack([getattr(r, f)[: N + 1] for r in refs], axis=1) for f in
            ("x", "y", "dx", "dy", "ddx", "ddy")}  # fmt: skip
    return Reference(TS, name="stacked", **cols)


def _controllers(B: int):
    return [
        LinearInterpolation.from_roots(np.tile([0.9, 0.95], (B, 1)), TS),
        LinearInterpolation.from_roots(np.tile([0.9], (B, 1)), TS, theta_ref0="tangent"),
        VFO(np.full(B, 1.0), np.full(B, 2.0), TS),
        Kanayama(np.full(B, 1.0), np.full(B, 4.0), np.full(B, 4.0), TS),
    ]


def _compiled(*args, **kw):
    from linterp import native
    from linterp.native import loop

    if not native.available():
        pytest.skip("compiled loop not built")
    return loop.simulate(*args, **kw)


@pytest.mark.parametrize("run", [simulate, _compiled], ids=["numpy", "compiled"])
def test_per_run_reference_and_theta_equal_single_runs(run):
    refs = [sinusoid(TS, duration=N * TS), circle(TS, radius=1.0, duration=N * TS)]
    names = ["p3dx-laser", "p3dx"]
    rows = np.array([PIONEER_PARAMETERS[nm] for nm in names]).T
    poses = np.array([[0.2, -0.3, 0.5], [0.0, 0.1, 1.2]]).T
    for ctrl2, ctrl1 in zip(_controllers(2), _controllers(1), strict=True):
        plant = Pioneer(theta_rows=rows)
        both = run(ctrl2, plant, _stack(refs), poses, N)
        for b in range(2):
            one = run(ctrl1, Pioneer(names[b]), refs[b], poses[:, b], N)
            np.testing.assert_array_equal(both.states[:, :, b], one.states[:, :, 0])
            np.testing.assert_array_equal(both.cost[b], one.metrics()["cost"][0])
            np.testing.assert_array_equal(both.V[:, b], one.V[:, 0])


def test_tiled_shared_reference_changes_nothing():
    ref = sinusoid(TS, duration=N * TS)
    pose = [0.0, 0.0, np.pi / 4]
    for ctrl in _controllers(3):
        a = simulate(ctrl, Pioneer(), ref, pose, N)
        b = simulate(ctrl, Pioneer(), _stack([ref] * 3), pose, N)
        np.testing.assert_array_equal(a.states, b.states)
        np.testing.assert_array_equal(a.errors[0], b.errors[0])
        np.testing.assert_array_equal(a.cumulative_cost(), b.cumulative_cost())


def test_per_run_reference_batch_must_match():
    ref = _stack([sinusoid(TS, duration=N * TS)] * 2)
    with pytest.raises(LinterpError, match="per-run `reference` must have shape"):
        simulate(_controllers(3)[0], Pioneer(), ref, [0, 0, 0], N)


def test_theta_rows_validated():
    with pytest.raises(LinterpError, match="theta_rows"):
        Pioneer(theta_rows=np.ones((5, 2)))
    with pytest.raises(LinterpError, match="θ1 and θ2"):
        Pioneer(theta_rows=-np.ones((6, 2)))


@pytest.mark.parametrize("controller_file", ["tune_li_lsq_p2", "tune_kanayama_p0"])
def test_committed_tuning_results_are_reproduced_bit_for_bit(controller_file):
    """After the per-run edits (engine, Pioneer kernel, Kanayama), the Table 1 tuning
    files are reproduced exactly: their first 12 rows (tests/data), recomputed from their
    roots/gains."""

    from linterp.core.families import FAMILIES
    from linterp.io.results import read_tune
    from linterp.scenario.config import config_from_dict
    from linterp.tuning import resolve_run, run_chunk

    df, meta = read_tune(ROOT / "tests" / "data" / f"{controller_file}_head12.parquet")
    cols = FAMILIES[meta["controller"]].draw_columns(meta["p"])
    draws = df[cols].to_numpy()[:12]
    cfg = config_from_dict(meta["config"])
    law = meta["v_law"] if meta["controller"] == "li" else None
    spec = resolve_run(cfg, meta["p"], v_law=law, controller=meta["controller"])
    out = run_chunk(spec, draws)
    for m in ("cost", "iae", "effort", "diverged_at"):
        np.testing.assert_array_equal(out[m], df[m].to_numpy()[:12], err_msg=m)
