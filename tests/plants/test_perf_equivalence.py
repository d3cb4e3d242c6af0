"""The fast paths compute the same numbers as the plain ones (docs/performance.md).

* ``Pioneer.step`` (the stage-by-stage RK4) does not change its input and takes a
  single state as well as a batch.
* the compiled closed loop (linterp.native) is compared with the numpy engine in
  tests/native.
* the whole Table 1 closed loop equals an independent scalar Python loop
  (benchmarks/scalar_loop.py) to 1e-9 relative — the check the benchmark makes before it
  reports a time. The two differ only in rounding order (≈1e-13 measured); 1e-9 leaves
  room for platform libm differences while catching any change of computation.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import strategies as st

import linterp as L
from linterp.errors import LinterpError


def _case(seed: int, batch: int, spread: float = 1.0):
    rng = np.random.default_rng(seed)
    state = np.vstack(
        [
            rng.normal(0, 2, (2, batch)),
            rng.uniform(-4, 4, (1, batch)),
            rng.uniform(-1, 1, (2, batch)),
        ]
    )
    V = rng.uniform(-spread, spread, batch)
    W = rng.uniform(-2 * spread, 2 * spread, batch)
    return state, V, W


plant_options = st.fixed_dictionaries(
    {
        "parameters": st.sampled_from(sorted(L.PIONEER_PARAMETERS)),
        "a": st.sampled_from([0.0, 0.15, -0.3]),
        "substeps": st.integers(1, 12),
        "saturate": st.booleans(),
        "saturate_accel": st.booleans(),
    }
)


def test_step_does_not_modify_its_input():
    plant = L.Pioneer(backend="numpy")
    state, V, W = _case(3, 5)
    before = state.copy()
    plant.step(state, V, W, 0, 0.1)
    np.testing.assert_array_equal(state, before)


def test_backend_is_validated():
    with pytest.raises(LinterpError, match="backend"):
        L.Pioneer(backend="fortran")


# ------------------------------------------------------------------ whole closed loop
TS = 0.1
POSE0 = np.array([0.0, 0.0, np.pi / 4])
SPEEDS0 = (np.hypot(0.2, 0.2), 0.0)


def _table1(p: int, n: int, backend: str, v_law: str = "lsq"):
    rng = np.random.default_rng(100 + p)
    roots = rng.uniform(0.88, 0.99, size=(n, p + 1))
    ctrl = L.LinearInterpolation.from_roots(roots, TS, v_law=v_law)
    ref = L.sinusoid(TS, 60.0)
    res = L.simulate(
        ctrl, L.Pioneer(backend=backend), ref, POSE0, 600, speeds0=SPEEDS0, record=False
    )
    return ctrl, ref, res


@pytest.mark.parametrize("p", [0, 1, 2])
def test_table1_fast_path_equals_scalar_python_loop(p):
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
    from scalar_loop import simulate_one

    ctrl, ref, res = _table1(p, 3, "auto")
    theta = L.PIONEER_PARAMETERS["p3dx-laser"]
    for i in range(ctrl.batch):
        m = simulate_one(
            float(ctrl.k[i]),
            [float(v) for v in ctrl.K[i]],
            TS,
            ref.x.tolist(),
            ref.y.tolist(),
            600,
            tuple(POSE0),
            tuple(float(v) for v in SPEEDS0),
            theta,
        )
        for metric, value in m.items():
            assert getattr(res, metric)[i] == pytest.approx(value, rel=1e-9, abs=0), metric


def test_a_single_state_steps_like_a_batch_column():
    plant = L.Pioneer()
    state = np.array([[0.1, -0.2], [0.3, 0.0], [0.5, 2.0], [0.2, 0.7], [-0.3, 1.5]])
    both = plant.step(state.copy(), np.array([0.4, 0.9]), np.array([-0.3, 2.5]), 0, 0.1)
    one = plant.step(state[:, 1].copy(), 0.9, 2.5, 0, 0.1)
    np.testing.assert_array_equal(one, both[:, 1])
