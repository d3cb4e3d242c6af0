"""The compiled loop's entry points: batch == singles, the same bytes for any thread
count, None for what it does not cover, tuning's switch (compiled or numpy path: the same
table to round-off), and the one-line fallback when the extension is missing."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers import pinned_atan2

import linterp as L
from linterp import native, tuning
from linterp.core.controllers import LinearInterpolation
from linterp.core.cost import METRICS
from linterp.errors import LinterpError
from linterp.native import loop as kernel
from linterp.scenario import Scenario
from linterp.scenario.config import load_config
from linterp.tuning.sampling import use_kernel
from linterp.tuning.spec import resolve_run

pytestmark = pytest.mark.skipif(not native.available(), reason="compiled loop not built")

TS = 0.1
TABLE1 = "configs/table1.toml"


def _result_bytes(res) -> bytes:
    parts = [res.metrics()[m].tobytes() for m in METRICS]
    parts += [res.diverged_at.tobytes(), res.window_start.tobytes()]
    if res.states is not None:
        parts += [res.states.tobytes(), res.V.tobytes(), res.W.tobytes()]
    return b"".join(parts)


def _batch(rng, B, p=2, v_law="lsq"):
    return LinearInterpolation.from_roots(rng.uniform(0.88, 0.99, (B, p + 1)), TS, v_law=v_law)


@pytest.mark.parametrize("record", [False, True])
def test_batch_equals_singles(table1_reference, record):
    # off-reference start with the paper law: a mix of diverging and converging runs
    rng = np.random.default_rng(3)
    ctrl = _batch(rng, 70, v_law="paper")
    pose0 = np.vstack([rng.normal(0, 0.3, (2, 70)), rng.uniform(-1, 1, (1, 70))])
    plant = L.Pioneer()
    whole = kernel.simulate(ctrl, plant, table1_reference, pose0, 300, record=record)
    assert whole.diverged.any() and not whole.diverged.all()
    for b in range(70):
        one = dataclasses.replace(ctrl, k=ctrl.k[b : b + 1], K=ctrl.K[b : b + 1])
        res = kernel.simulate(one, plant, table1_reference, pose0[:, b], 300, record=record)
        for m in METRICS:
            assert res.metrics()[m].tobytes() == whole.metrics()[m][b : b + 1].tobytes()
        assert res.diverged_at[0] == whole.diverged_at[b]
        if record:
            assert res.states[..., 0].tobytes() == whole.states[..., b].tobytes()


def test_same_bytes_for_any_thread_count(table1_reference):
    rng = np.random.default_rng(4)
    ctrl = _batch(rng, 203, p=3)
    args = (ctrl, L.Pioneer(), table1_reference, (0.0, -0.5, 0.0), 400)
    want = _result_bytes(kernel.simulate(*args, record=True, threads=1))
    for threads in (2, 3, 7, 64, 300):
        got = kernel.simulate(*args, record=True, threads=threads)
        assert _result_bytes(got) == want, threads


def test_costs_only_equals_full_trace(table1_reference):
    rng = np.random.default_rng(5)
    ctrl = _batch(rng, 9)
    args = (ctrl, L.MobileSim(), table1_reference, (0.1, -0.4, 1.0), 500)
    a, b = kernel.simulate(*args, record=False), kernel.simulate(*args, record=True)
    assert a.states is None and b.states.shape == (501, 5, 9)
    for m in METRICS:
        assert a.metrics()[m].tobytes() == b.metrics()[m].tobytes()


def test_not_covered_returns_none(table1_reference):
    class Custom(LinearInterpolation):
        pass

    ctrl = Custom(k=np.array([0.9]), K=np.zeros((1, 0)), Ts=TS)
    assert "Custom" in kernel.unsupported(ctrl, L.Kinematic())
    assert kernel.simulate(ctrl, L.Kinematic(), table1_reference, (0, 0, 0), 10) is None

    @dataclasses.dataclass(frozen=True)
    class Plant(L.Kinematic):
        pass

    plain = _batch(np.random.default_rng(0), 1)
    assert "Plant" in kernel.unsupported(plain, Plant())
    assert kernel.simulate(plain, Plant(), table1_reference, (0, 0, 0), 10) is None


def test_bad_input_same_message_as_engine(table1_reference):
    ctrl = _batch(np.random.default_rng(0), 2)
    for kw in ({"n_steps": 10_000}, {"divergence_distance": -1.0}):
        with pytest.raises(LinterpError) as want:
            L.simulate(ctrl, L.Kinematic(), table1_reference, (0, 0, 0), **kw)
        with pytest.raises(LinterpError) as got:
            kernel.simulate(ctrl, L.Kinematic(), table1_reference, (0, 0, 0), **kw)
        assert str(got.value) == str(want.value)
    with pytest.raises(LinterpError, match="threads must be an integer >= 1"):
        kernel.simulate(ctrl, L.Kinematic(), table1_reference, (0, 0, 0), threads=0)


@pytest.mark.parametrize("controller,p", [("li", 0), ("li", 2), ("vfo", 0), ("kanayama", 0)])
def test_run_chunk_kernel_equals_numpy_path(monkeypatch, controller, p):
    cfg = load_config(TABLE1)
    spec = resolve_run(cfg, p, n=40, seed=0, controller=controller)
    draws = tuning.draw(spec)
    fast = tuning.run_chunk(spec, draws, threads=2)
    monkeypatch.setenv("LINTERP_NATIVE", "0")
    assert not use_kernel(spec)
    with pinned_atan2():
        slow = tuning.run_chunk(spec, draws)
    assert fast.keys() == slow.keys()
    for k in fast:
        assert fast[k].tobytes() == slow[k].tobytes(), k


def test_tune_uses_threads_and_gives_the_numpy_table(monkeypatch):
    cfg = load_config(TABLE1)
    fast = tuning.tune(cfg, 1, n=30, jobs=2, chunk_size=7, backend="loky")
    assert fast.extra == {"kernel_threads": 2}
    monkeypatch.setenv("LINTERP_NATIVE", "0")
    with pinned_atan2():
        slow = tuning.tune(cfg, 1, n=30, jobs=1, backend="sequential")
    assert slow.extra == {}
    for k in slow.columns:
        assert fast.columns[k].tobytes() == slow.columns[k].tobytes(), k


def test_run_costs_matches_scenario_run():
    sc = Scenario.from_config(load_config(TABLE1))
    ctrl = _batch(np.random.default_rng(6), 11, p=1)
    out = kernel.run_costs(sc, ctrl, threads=1)
    with pinned_atan2():
        ref = sc.run(ctrl, record=False)
    for m in METRICS:
        assert out[m].tobytes() == ref.metrics()[m].tobytes()
    assert out["window_start"].tobytes() == ref.window_start.tobytes()


def test_controller_Ts_is_the_one_used(table1_reference):
    # the engine accepts a reference whose Ts differs by < 1e-12 and then uses the
    # controller's Ts for the plant and the costs; so must the kernel
    ref = dataclasses.replace(table1_reference, Ts=TS + 5e-13)
    ctrl = _batch(np.random.default_rng(9), 3)
    with pinned_atan2():
        want = L.simulate(ctrl, L.Pioneer(), ref, (0.0, -0.2, 0.3), 200)
    got = kernel.simulate(ctrl, L.Pioneer(), ref, (0.0, -0.2, 0.3), 200)
    assert _result_bytes(got) == _result_bytes(want)


def test_robust_workloads_are_covered(table1_reference):
    """Back-calculation anti-windup, per-member Pioneer parameters and per-member
    references (robust tuning and validation) run compiled; the equivalence tests compare
    their numbers with the numpy engine."""
    ctrl = _batch(np.random.default_rng(1), 2)
    back = LinearInterpolation.from_roots(
        np.full((2, 2), 0.9), TS, antiwindup="backcalc", limits=(0.75, 1.745), k_aw=0.3
    )
    assert kernel.unsupported(back, L.Pioneer()) is None
    rows = np.array([L.PIONEER_PARAMETERS["p3dx-laser"]] * 2).T
    assert kernel.unsupported(ctrl, L.Pioneer(theta_rows=rows)) is None
    ref2 = dataclasses.replace(
        table1_reference, **{k: np.stack([getattr(table1_reference, k)] * 2, axis=1)
                             for k in ("x", "y", "dx", "dy", "ddx", "ddy")}
    )  # fmt: skip
    assert kernel.unsupported(ctrl, L.Pioneer(), ref2) is None
    assert kernel.simulate(back, L.Pioneer(), table1_reference, (0, 0, 0), 20) is not None


def test_above_the_compiled_integrators_is_left_to_numpy(table1_reference):
    p = native.extension().PMAX + 1
    ctrl = LinearInterpolation.from_roots(np.full((1, p + 1), 0.9), TS)
    assert "integrators" in kernel.unsupported(ctrl, L.Kinematic())
    assert kernel.simulate(ctrl, L.Kinematic(), table1_reference, (0, 0, 0), 5) is None


_FALLBACK = """
import sys
{block}
import numpy as np
from linterp.scenario.config import load_config
from linterp.tuning import montecarlo
res = montecarlo.tune(load_config("configs/table1.toml"), 0, n=4, jobs=1, backend="sequential")
res2 = montecarlo.tune(load_config("configs/table1.toml"), 1, n=4, jobs=1, backend="sequential")
print(np.isfinite(res.columns["cost"]).all(), np.isfinite(res2.columns["cost"]).all())
"""


@pytest.mark.parametrize(
    "block,why",
    [
        ("sys.modules['linterp.native._loop'] = None  # an install without the extension",
         "did not load"),
        ("import os; os.environ['LINTERP_NATIVE'] = '0'", None),
    ],
)  # fmt: skip
def test_missing_extension_falls_back_in_one_line(block, why):
    """Without the compiled loop the numpy engine runs, and says so once, in one line
    (silently when LINTERP_NATIVE=0 asked for it)."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", _FALLBACK.format(block=block)],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "True True"
    lines = proc.stderr.strip().splitlines()
    if why is None:
        assert lines == [], proc.stderr
        return
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("linterp: the compiled closed loop is not available")
    assert why in lines[0] and "numpy engine" in lines[0]
