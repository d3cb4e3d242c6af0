"""Search methods (random, sobol, cmaes, tpe): bounds, seeds, a known optimum, byte-identity."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from linterp.core.families import KANAYAMA, LI, LI_PAIR
from linterp.core.gains import characteristic_polynomial, gains_from_pair, gains_from_roots
from linterp.errors import LinterpError
from linterp.scenario.config import load_config
from linterp.tuning.montecarlo import run_tune
from linterp.tuning.objectives import parse_objective, robust_objective
from linterp.tuning.optimize import (
    METHODS,
    ROOT_BOXES,
    method_seed,
    optimise,
    search_space,
)
from linterp.tuning.search import history_columns, search_set, search_single
from linterp.tuning.spec import resolve_run

pytest.importorskip("cmaes")
pytest.importorskip("optuna")


def _bowl(centre):
    return lambda x: {"cost": ((x - centre) ** 2).sum(axis=1)}


def _draw_rows_uniform(space, seed):
    rng = np.random.default_rng(seed)
    return lambda lo, hi: space.to_draws(rng.uniform(size=(hi - lo, space.dim)))


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(
    "fam,p,ranges",
    [
        (LI, 2, {"roots": ROOT_BOXES["paper"]}),
        (LI, 1, {"roots": ROOT_BOXES["open"]}),
        (LI_PAIR, 2, {"roots": ROOT_BOXES["paper"]}),
        (KANAYAMA, 0, dict(KANAYAMA.ranges)),
    ],
)
def test_every_method_stays_strictly_inside_the_box(method, fam, p, ranges):
    space = search_space(fam, p, ranges)
    # a bowl centred outside the box pulls every method towards its edge
    centre = space.high + 0.5 * (space.high - space.low)
    rows = _draw_rows_uniform(space, 1)
    tr = optimise(method, space, _bowl(centre), 120, method_seed(3, p, 0, method), rows=rows)
    assert tr.draws.shape == (120, space.dim)
    assert (tr.draws > space.low).all() and (tr.draws < space.high).all()
    k = space.sorted_columns
    assert (np.diff(tr.draws[:, :k], axis=1) >= 0).all()  # the real roots are sorted
    if method == "cmaes":  # it did reach the edge it was pulled to
        assert np.abs(tr.draws[np.argmin(tr.cost)] - space.high).max() < 1e-3 * space.high.max()


def test_the_pair_space_is_p_minus_1_roots_rho_and_phi_in_0_pi():
    space = search_space(LI_PAIR, 2, {"roots": (0.5, 0.9)})
    assert space.columns == ("r1", "rho", "phi")
    assert space.sorted_columns == 1
    np.testing.assert_array_equal(space.low, [0.5, 0.5, 0.0])
    np.testing.assert_array_equal(space.high, [0.9, 0.9, np.pi])


def test_cmaes_finds_the_minimum_of_a_quadratic_bowl_in_root_space_to_1e_6():
    space = search_space(LI, 2, {"roots": ROOT_BOXES["paper"]})
    rstar = np.array([0.9, 0.93, 0.97])  # sorted, inside the box
    tr = optimise("cmaes", space, _bowl(rstar), 1000, method_seed(0, 2, 0, "cmaes"))
    best = tr.draws[np.argmin(tr.cost)]
    assert np.abs(best - rstar).max() < 1e-6
    assert tr.batch.max() > 10  # many generations, each one batch


@pytest.mark.parametrize("method", ["sobol", "cmaes", "tpe"])
def test_the_same_seed_gives_an_identical_history_and_another_seed_another(method):
    cfg = load_config()
    a = search_single(resolve_run(cfg, 1, seed=5, jobs=1), method, 40)[1]
    b = search_single(resolve_run(cfg, 1, seed=5, jobs=2), method, 40)[1]  # jobs: no effect
    c = search_single(resolve_run(cfg, 1, seed=6, jobs=1), method, 40)[1]
    for k in ("cost", "k", "K1"):
        np.testing.assert_array_equal(a.columns[k], b.columns[k])
    np.testing.assert_array_equal(a.draws, b.draws)
    np.testing.assert_array_equal(a.batch, b.batch)
    assert not np.array_equal(a.draws, c.draws)


def test_the_history_does_not_depend_on_chunking_on_a_scenario_set():
    from linterp.scenario.sets import load_scenario_set

    cfg, sset = load_config(), load_scenario_set("nominal")
    kw = dict(n_scenarios=3, objective="cvar:0.5", cost="whole")
    spec = resolve_run(cfg, 1, seed=2, jobs=1, backend="sequential")
    r1, t1 = search_set(sset, spec, "cmaes", 14, **kw)
    spec2 = dataclasses.replace(spec, jobs=2, backend="loky")
    r2, t2 = search_set(sset, spec2, "cmaes", 14, **kw)
    np.testing.assert_array_equal(t1.cost, t2.cost)
    np.testing.assert_array_equal(r1.columns["cost_whole"], r2.columns["cost_whole"])
    assert r1.n == 14 and list(np.unique(r1.columns["sim"])) == list(range(14))
    # the objective the search minimised is CVaR_0.5 of the result's cost matrix
    C = r1.matrix("cost_whole")
    np.testing.assert_array_equal(
        t1.cost, robust_objective(C, parse_objective("cvar:0.5"), r1.feasible("whole"))
    )


def test_random_search_is_the_tables_random_draws_bit_for_bit():
    cfg = load_config()
    spec = resolve_run(cfg, 2, n=300, jobs=1)
    res, tr = search_single(spec, "random", 300)
    ref = run_tune(spec)
    np.testing.assert_array_equal(res.draws, ref.draws)
    for k in ("cost", "k", "K1", "K2", "iae", "diverged_at"):
        np.testing.assert_array_equal(res.columns[k], ref.columns[k])
    assert set(tr.batch) == {0}


def test_history_columns_are_the_same_for_every_method():
    cfg = load_config()
    spec = resolve_run(cfg, 0, jobs=1)
    names = set()
    for m in METHODS:
        res, tr = search_single(spec, m, 12)
        h = history_columns(tr, spec.draw_columns, seed=0, gain_columns=res.param_columns)
        names.add(tuple(h))
        np.testing.assert_array_equal(h["best_so_far"], np.minimum.accumulate(h["cost"]))
        np.testing.assert_array_equal(h["n_sims"], np.arange(1, 13))
    assert len(names) == 1


def test_infinite_costs_stay_infinite_and_the_search_goes_on():
    space = search_space(LI, 1, {"roots": ROOT_BOXES["open"]})

    def half_infeasible(x):
        c = ((x - 0.5) ** 2).sum(axis=1)
        return {"cost": np.where(x[:, 0] < 0.3, np.inf, c)}

    for m in ("sobol", "cmaes", "tpe"):
        tr = optimise(m, space, half_infeasible, 60, method_seed(0, 1, 0, m))
        assert np.isinf(tr.cost[tr.draws[:, 0] < 0.3]).all()
        assert np.isfinite(tr.best_so_far[-1]) and tr.best_so_far[-1] < 0.05


def test_an_unknown_method_is_refused():
    space = search_space(LI, 0, {"roots": ROOT_BOXES["paper"]})
    with pytest.raises(LinterpError, match="method must be one of random, sobol, cmaes, tpe"):
        optimise("grid", space, _bowl(np.array([0.9])), 5, method_seed(0, 0, 0, "random"))


# ----------------------------------------------------------------------------- complex pair


def test_pair_gains_are_eq_26_for_p_1():
    rho, phi, Ts = 0.9, 0.4, 0.1
    k, K = gains_from_pair(np.zeros((1, 0)), [rho], [phi], Ts)
    assert k[0] == pytest.approx(rho**2, rel=1e-15)
    assert K[0, 0] == pytest.approx((1 - 2 * rho * np.cos(phi) + rho**2) / Ts, rel=1e-14)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(0.05, 0.95), min_size=0, max_size=3),
    st.floats(0.05, 0.95),
    st.floats(0.05, 3.0),
)
def test_pair_gains_put_the_roots_of_P_where_asked(real, rho, phi):
    r = np.array([real])
    k, K = gains_from_pair(r, [rho], [phi], 0.1)
    # P(z) of the gains, coefficient by coefficient, is Π(z − root) over the asked roots
    # (compared as coefficients: np.roots is ill-conditioned at a near-multiple root)
    got = characteristic_polynomial(k, K, 0.1)[0]
    want = np.poly(np.r_[real, rho * np.exp(1j * phi), rho * np.exp(-1j * phi)])
    np.testing.assert_allclose(got, want.real, rtol=0, atol=1e-12)
    assert np.abs(want.imag).max() < 1e-15


def test_a_vanishing_angle_is_the_double_real_root():
    k1, K1 = gains_from_pair(np.array([[0.9]]), [0.95], [1e-9], 0.1)
    k2, K2 = gains_from_roots(np.array([[0.9, 0.95, 0.95]]), 0.1)
    np.testing.assert_allclose(k1, k2, rtol=1e-15)
    np.testing.assert_allclose(K1, K2, rtol=1e-12)


@pytest.mark.parametrize("bad", [dict(rho=[1.0], phi=[0.3]), dict(rho=[0.5], phi=[np.pi])])
def test_a_pair_outside_the_unit_circle_or_at_pi_is_refused(bad):
    with pytest.raises(LinterpError, match="open interval"):
        gains_from_pair(np.zeros((1, 0)), bad["rho"], bad["phi"], 0.1)


def test_the_pair_family_needs_p_at_least_1():
    with pytest.raises(LinterpError, match="needs `p` >= 1"):
        resolve_run(load_config(), 0, controller=LI_PAIR)


def test_an_infeasible_candidate_is_told_a_penalty_graded_by_its_failed_share():
    from linterp.tuning.optimize import PENALTY, told

    cols = {"cost": np.array([0.5, np.inf, np.inf]), "infeasible_share": np.array([0, 0.25, 1])}
    np.testing.assert_array_equal(told(cols), [0.5, 1.25 * PENALTY, 2 * PENALTY])
    np.testing.assert_array_equal(told({"cost": np.array([np.inf])}), [PENALTY])


@pytest.mark.parametrize("method", ["cmaes", "tpe"])
def test_the_graded_penalty_leads_the_search_into_a_small_feasible_corner(method):
    space = search_space(KANAYAMA, 0, {"K_x": (0, 1), "K_y": (0, 1), "K_theta": (0, 1)})

    def corner(x, graded=True):  # feasible only where every coordinate exceeds 0.9
        fail = np.clip(0.9 - x, 0, None).mean(axis=1)  # how far from feasible
        out = {"cost": np.where(fail == 0, x.sum(axis=1), np.inf)}
        return out | ({"infeasible_share": fail} if graded else {})

    for seed in range(3):
        tr = optimise(method, space, corner, 150, method_seed(seed, 0, 2, method))
        assert np.isfinite(tr.cost).any()
        assert (tr.draws[np.isfinite(tr.cost)] > 0.9).all()
    # told a flat penalty, the same searches never get there (a plateau gives no ranking)
    flat = [optimise(method, space, lambda x: corner(x, False), 150,
                     method_seed(seed, 0, 2, method)) for seed in range(3)]  # fmt: skip
    assert not any(np.isfinite(tr.cost).any() for tr in flat)


@pytest.mark.parametrize("method", METHODS)
def test_progress_hears_each_batch_and_the_history_is_the_same(method):
    space = search_space(LI, 2, {"roots": ROOT_BOXES["paper"]})
    rows = _draw_rows_uniform(space, 5)
    bowl, counts = _bowl(np.array([0.9, 0.91, 0.95])), []
    a = optimise(method, space, bowl, 50, method_seed(1, 2, 0, method), rows=rows)
    b = optimise(method, space, bowl, 50, method_seed(1, 2, 0, method),
                 rows=_draw_rows_uniform(space, 5), progress=counts.append)  # fmt: skip
    assert counts[-1] == 50 and counts == sorted(set(counts))
    assert len(counts) == len(set(b.batch.tolist()))  # one report per batch
    assert a.draws.tobytes() == b.draws.tobytes() and a.cost.tobytes() == b.cost.tobytes()
