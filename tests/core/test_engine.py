"""Closed-loop engine: batch == singles, costs-only mode, divergence handling, and the
measured `paper`-law finding of docs/reproduction.md on the Table 1 scenario."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import TABLE1_POSE0, TABLE1_SPEEDS0, TS

import linterp as L
from linterp.core.cost import METRICS
from linterp.core.engine import simulate as numpy_simulate

N_SHORT = 80


def member(ctrl, b):
    """Controller b of a batch, as a batch of one."""
    return L.LinearInterpolation(
        k=ctrl.k[b : b + 1],
        K=ctrl.K[b : b + 1],
        Ts=ctrl.Ts,
        v_law=ctrl.v_law,
        theta_ref0=ctrl.theta_ref0,
    )


def plant_member(plant, b):
    if isinstance(plant, L.ActuatorDisturbance) and plant.deltas.shape[2] > 1:
        return L.ActuatorDisturbance(plant.plant, plant.deltas[:, :, b : b + 1])
    return plant


def assert_batch_equals_singles(ctrl, plant, ref, pose0, n_steps, **kw):
    batch = L.simulate(ctrl, plant, ref, pose0, n_steps, **kw)
    quiet = L.simulate(ctrl, plant, ref, pose0, n_steps, record=False, **kw)
    # costs-only mode: same metrics bit for bit, no trajectories kept
    for m in METRICS:
        assert getattr(quiet, m).tobytes() == getattr(batch, m).tobytes()
    assert quiet.diverged_at.tobytes() == batch.diverged_at.tobytes()
    assert quiet.states is None and quiet.V is None and quiet.W is None
    pose0 = np.asarray(pose0, dtype=float)
    for b in range(ctrl.batch):
        p0 = pose0[:, b] if pose0.ndim == 2 else pose0
        one = L.simulate(member(ctrl, b), plant_member(plant, b), ref, p0, n_steps, **kw)
        assert one.diverged_at[0] == batch.diverged_at[b]
        assert one.window_start[0] == batch.window_start[b]
        np.testing.assert_allclose(one.states[..., 0], batch.states[..., b], rtol=0, atol=1e-12)
        np.testing.assert_allclose(one.V[:, 0], batch.V[:, b], rtol=0, atol=1e-12)
        np.testing.assert_allclose(one.W[:, 0], batch.W[:, b], rtol=0, atol=1e-12)
        for m in METRICS:
            a, c = getattr(one, m), getattr(batch, m)[b]
            assert (a == c == np.inf) or abs(a - c) <= 1e-12 * max(1.0, abs(c)), (m, a, c)
    return batch


PLANTS = {
    "kinematic": lambda rng, B: L.Kinematic(),
    "uncertain": lambda rng, B: L.UncertainKinematic(
        np.array([[1e-3, 1e-5], [-1e-3, 0], [1e-4, 0]])
    ),
    "pioneer": lambda rng, B: L.Pioneer(),
    "mobilesim": lambda rng, B: L.MobileSim(),
    "disturbed": lambda rng, B: L.ActuatorDisturbance.from_rng(L.Pioneer(), rng, N_SHORT, 0.2, B),
    "disturbed-shared": lambda rng, B: L.ActuatorDisturbance.from_rng(
        L.MobileSim(), rng, N_SHORT, 0.2, 1
    ),
}


@pytest.mark.parametrize("plant_name", list(PLANTS))
@pytest.mark.parametrize("p", [0, 2])
def test_batch_equals_singles(rng, table1_reference, plant_name, p):
    B = 3
    roots = rng.uniform(0.88, 0.99, size=(B, p + 1))
    ctrl = L.LinearInterpolation.from_roots(roots, TS)
    plant = PLANTS[plant_name](rng, B)
    pose0 = np.array(TABLE1_POSE0)[:, None] + rng.normal(0, 0.1, size=(3, B))
    res = assert_batch_equals_singles(
        ctrl,
        plant,
        table1_reference,
        pose0,
        N_SHORT,
        speeds0=TABLE1_SPEEDS0,
        window=L.CostWindow(start_time=1.0),
    )
    assert not res.diverged.any()
    assert res.states.shape == (N_SHORT + 1, plant.n_state, B)
    assert res.V.shape == res.W.shape == (N_SHORT, B)
    assert list(res.status) == ["ok"] * B


def test_divergence_flagged_others_unaffected():
    # the paper law on the kinematic plant, heading 1.5 rad off the tangent θ_ref,0:
    # some runs diverge (V = d·Δθ/(2 Ts sin α') explodes as α' → 0), most do not
    ref = L.sinusoid(TS, 60.0)
    roots = np.random.default_rng(0).uniform(0.88, 0.99, (10, 2))
    ctrl = L.LinearInterpolation.from_roots(roots, TS, v_law="paper", theta_ref0="tangent")
    res = assert_batch_equals_singles(ctrl, L.Kinematic(), ref, (0.0, -0.5, 1.5), None)
    div = res.diverged
    assert 0 < div.sum() < res.batch
    assert set(res.status[div]) == {"diverged"} and set(res.status[~div]) == {"ok"}
    ex, ey = res.errors
    dist = np.hypot(ex, ey)
    for b in np.flatnonzero(div):
        n = res.diverged_at[b]
        assert 0 < n < res.n_steps
        # flagged at the first sample beyond 10 m (or non-finite), frozen from there on
        assert not dist[n, b] <= 10.0 and (dist[:n, b] <= 10.0).all()
        assert (res.states[n:, :, b] == res.states[n, :, b]).all()
        assert (res.V[n:, b] == 0).all() and (res.W[n:, b] == 0).all()
        for m in METRICS:
            assert getattr(res, m)[b] == np.inf
    ok = ~div
    assert np.isfinite(res.states[:, :, ok]).all()
    assert np.isfinite(res.V[:, ok]).all() and np.isfinite(res.W[:, ok]).all()
    for m in METRICS:
        assert np.isfinite(getattr(res, m)[ok]).all()


def test_huge_initial_offset_diverges_at_step_zero():
    ref = L.line(TS, 5.0)
    ctrl = L.LinearInterpolation.from_roots(np.full((3, 2), 0.9), TS)
    pose0 = np.array([[0.0, 0.0, 0.3], [0.0, 50.0, 0.2], [0.0, 0.0, 0.0]])
    # already moving: a diverged run must be frozen (state held), not left coasting
    res = assert_batch_equals_singles(ctrl, L.Pioneer(), ref, pose0, 30, speeds0=(0.2, 0.1))
    np.testing.assert_array_equal(res.diverged_at, [-1, 0, -1])
    assert (res.states[:, :, 1] == res.states[0, :, 1]).all() and res.cost[1] == np.inf
    assert (res.V[:, 1] == 0).all() and (res.W[:, 1] == 0).all()
    assert np.isfinite(res.cost[[0, 2]]).all()


class NaNAt:
    """Wraps a controller and returns NaN controls for one member from step `n_bad`."""

    def __init__(self, inner, member, n_bad):
        self.inner, self.member, self.n_bad = inner, member, n_bad
        self.Ts, self.batch, self.name = inner.Ts, inner.batch, "nan"

    def initial_state(self, pose, reference):
        return self.inner.initial_state(pose, reference)

    def step(self, state, pose, reference, n):
        V, W, s = self.inner.step(state, pose, reference, n)
        if n >= self.n_bad:
            V = V.copy()
            V[self.member] = np.nan
        return V, W, s


def test_non_finite_controls_are_flagged_at_their_step(rng):
    ref = L.sinusoid(TS, 10.0)
    inner = L.LinearInterpolation.from_roots(rng.uniform(0.88, 0.99, (3, 3)), TS)
    res = L.simulate(NaNAt(inner, 1, 37), L.Kinematic(), ref, (0.0, 0.0, np.pi / 4))
    # the numpy engine on both sides (a custom controller runs there)
    clean = numpy_simulate(inner, L.Kinematic(), ref, (0.0, 0.0, np.pi / 4))
    np.testing.assert_array_equal(res.diverged_at, [-1, 37, -1])
    assert np.isfinite(res.states).all() and np.isfinite(res.V).all()
    assert (res.states[37:, :, 1] == clean.states[37, :, 1]).all()
    for b in (0, 2):
        assert res.states[..., b].tobytes() == clean.states[..., b].tobytes()
        assert res.cost[b] == clean.cost[b]
    assert res.cost[1] == np.inf


def test_paper_law_finding_on_table1_scenario(table1_reference):
    # docs/reproduction.md / CONTEXT Table 1 scenario: Pioneer P3-DX model with all saturations,
    # robot on the sinusoid and moving with it, roots U(0.88, 0.99), 50 seeded draws per p.
    # The `paper` law ends every run diverged or with C > 1 (measured minimum ≈ 13); lsq
    # and arc never diverge and stay below C = 1 (measured maximum ≈ 0.39, for p = 0 with
    # k near 0.99 — so the tighter "C < 0.1" does not hold for p = 0 and is not asserted).
    rng = np.random.default_rng(np.random.SeedSequence(0))
    roots = {p: rng.uniform(0.88, 0.99, size=(50, p + 1)) for p in range(3)}
    minima = {}
    for law in L.V_LAWS:
        for p in range(3):
            ctrl = L.LinearInterpolation.from_roots(roots[p], TS, v_law=law)
            res = L.simulate(
                ctrl,
                L.Pioneer(),
                table1_reference,
                TABLE1_POSE0,
                speeds0=TABLE1_SPEEDS0,
                record=False,
            )
            if law == "paper":
                assert (res.diverged | (res.cost > 1.0)).all(), (p, res.cost.min())
            else:
                assert not res.diverged.any()
                assert res.cost.max() < 1.0, (law, p, res.cost.max())
                minima[law, p] = res.cost.min()
    for law in ("lsq", "arc"):  # and the paper's ordering of the minima, p0 > p1 > p2
        assert minima[law, 0] > minima[law, 1] > minima[law, 2], minima


def test_simulate_validation():
    ref = L.sinusoid(TS, 5.0)
    ctrl = L.LinearInterpolation.from_roots(np.full((2, 1), 0.9), TS)
    with pytest.raises(L.LinterpError, match="n_steps"):
        L.simulate(ctrl, L.Kinematic(), ref, (0, 0, 0), 51)
    with pytest.raises(L.LinterpError, match="n_steps"):
        L.simulate(ctrl, L.Kinematic(), ref, (0, 0, 0), 0)
    with pytest.raises(L.LinterpError, match="Ts"):
        L.simulate(ctrl, L.Kinematic(), L.sinusoid(0.05, 5.0), (0, 0, 0))
    with pytest.raises(L.LinterpError, match="pose0"):
        L.simulate(ctrl, L.Kinematic(), ref, np.zeros((3, 3)))
    with pytest.raises(L.LinterpError, match="pose0"):
        L.simulate(ctrl, L.Kinematic(), ref, (0, np.nan, 0))
    with pytest.raises(L.LinterpError, match="divergence_distance"):
        L.simulate(ctrl, L.Kinematic(), ref, (0, 0, 0), divergence_distance=0.0)
    quiet = L.simulate(ctrl, L.Kinematic(), ref, (0, 0, 0), record=False)
    with pytest.raises(L.LinterpError, match="costs-only"):
        quiet.errors  # noqa: B018
    with pytest.raises(L.LinterpError, match="costs-only"):
        quiet.cumulative_cost()


def test_result_to_pandas_and_time_axis():
    ref = L.sinusoid(TS, 5.0)
    ctrl = L.LinearInterpolation.from_roots(np.full((2, 2), 0.9), TS)
    res = L.simulate(ctrl, L.Kinematic(), ref, (0.0, 0.1, np.pi / 4))
    np.testing.assert_allclose(res.t, np.arange(51) * TS)
    df = res.to_pandas(1)
    assert len(df) == 51 and np.isnan(df["V"].iloc[-1])
    np.testing.assert_array_equal(df["x"], res.states[:, 0, 1])
    np.testing.assert_array_equal(df["e_y"], ref.y - res.states[:, 1, 1])
    assert df["cum_cost"].iloc[-1] == pytest.approx(res.cost[1], rel=1e-12)


@pytest.mark.parametrize("law", L.V_LAWS)
def test_error_obeys_the_linear_recursion_on_the_kinematic_plant(rng, law):
    # θ_ref,0 = θ_0 keeps e_θ ≡ 0, so h ≡ 0 and each position error component follows the
    # linear closed loop of eqs. (17), (22), (24) exactly, on any reference: p = 0 gives
    # e_n = k^n e_0; for p ≥ 1 e_{n+1} = k e_n − Σ K_j U_j,n+1 with the integrators of
    # eqs. (20), (23), which the test re-runs on its own.
    ref = L.sinusoid(TS, 8.0)
    B, p = 3, 2
    roots = rng.uniform(0.5, 0.95, size=(B, p + 1))
    ctrl = L.LinearInterpolation.from_roots(roots, TS, v_law=law)
    pose0 = np.array([[0.3, -0.2, 0.1], [-0.4, 0.25, 0.0], [0.2, 1.0, -2.0]])
    res = L.simulate(ctrl, L.Kinematic(), ref, pose0)
    ex, ey = res.errors
    for b in range(B):
        e = np.array([ex[0, b], ey[0, b]])
        U = np.zeros((p, 2))
        for n in range(res.n_steps):
            U[0] += TS * e
            for j in range(1, p):
                U[j] += TS * U[j - 1]
            e = ctrl.k[b] * e - ctrl.K[b] @ U
            assert abs(e[0] - ex[n + 1, b]) < 1e-11 and abs(e[1] - ey[n + 1, b]) < 1e-11


def test_p0_error_is_geometric_on_kinematic_plant():
    ref = L.lemniscate(TS, 10.0)
    ks = np.array([0.3, 0.7, 0.95])
    ctrl = L.LinearInterpolation(k=ks, K=np.zeros((3, 0)), Ts=TS)
    res = L.simulate(ctrl, L.Kinematic(), ref, (0.5, -0.5, 2.0))
    ex, ey = res.errors
    n = np.arange(res.n_steps + 1)[:, None]
    np.testing.assert_allclose(ex, ks**n * ex[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ey, ks**n * ey[0], rtol=0, atol=1e-12)


def test_heading_stays_unwrapped_over_two_laps():
    # two counter-clockwise laps of the 1.5 m circle: θ grows by 4π, never wrapped
    ref = L.circle(TS, radius=1.5, speed=0.3, laps=2.0)
    ctrl = L.LinearInterpolation.from_roots([0.9, 0.92], TS)
    res = L.simulate(ctrl, L.Kinematic(), ref, (1.5, 0.0, np.pi / 2))
    th = res.states[:, 2, 0]
    assert th[-1] - th[0] == pytest.approx(4 * np.pi, abs=0.05)
    assert np.abs(np.diff(th)).max() < 0.1  # no 2π jumps
    ex, ey = res.errors
    assert np.hypot(ex, ey).max() < 1e-9  # on the reference from the start, h ≡ 0


def _one_run(batch=1):
    ref = L.sinusoid(TS, 10.0)
    ctrl = L.LinearInterpolation.from_roots(np.full((batch, 2), 0.9), TS)
    return L.simulate(ctrl, L.Kinematic(), ref, (0.0, 0.1, 0.0))


def test_a_single_run_has_scalar_metrics_and_a_batch_arrays():
    one, many = _one_run(), _one_run(3)
    for m in ("cost", "iae", "ise", "effort"):
        assert isinstance(getattr(one, m), float)
        assert getattr(many, m).shape == (3,)
        assert one.metrics()[m].shape == (1,)  # the arrays, whatever the batch
        assert getattr(one, m) == getattr(many, m)[0]


def test_repr_is_a_summary_not_the_arrays():
    one, many = _one_run(), _one_run(3)
    text = repr(one)
    assert len(text) < 200 and "batch=1" in text and f"cost={one.cost:.6g}" in text
    assert "status='ok'" in text and "array" not in text
    assert len(repr(many)) < 200 and "diverged=0/3" in repr(many)


def test_plot_returns_the_axes_and_to_pandas_a_table():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    res = _one_run()
    axes = res.plot()
    assert len(axes) == 3 and all(hasattr(a, "plot") for a in axes)
    robot = [ln for ln in axes[0].get_lines() if ln.get_label() == "robot"][0]
    np.testing.assert_array_equal(robot.get_xdata(), res.states[:, 0, 0])
    plt.close("all")
    fig, ax = plt.subplots()
    assert res.plot(ax=ax)[0] is ax
    plt.close(fig)
    df = res.to_pandas()
    assert list(df.columns[:3]) == ["t", "x", "y"] and len(df) == res.n_steps + 1
    lower = [c.lower() for c in df.columns]
    assert len(set(lower)) == len(lower)  # no two columns differ only in case
