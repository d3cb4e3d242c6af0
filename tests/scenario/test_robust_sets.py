"""Scenario sets: reproducible, chunking-invariant draws; validation; the held-out rule."""

from __future__ import annotations

import copy
import math
import sys

import numpy as np
import pytest
from helpers import ROOT
from hypothesis import given, settings
from hypothesis import strategies as st

from linterp.core.trajectories import square
from linterp.errors import LinterpError
from linterp.scenario import Scenario
from linterp.scenario.config import load_config
from linterp.scenario.sets import (
    SETS_DIR,
    TUNING_STREAM,
    VALIDATION_STREAM,
    Range,
    check_held_out,
    load_scenario_set,
    packaged_sets,
    parse_scenario_set,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def _raw(name: str) -> dict:
    return tomllib.loads((SETS_DIR / f"{name}.toml").read_text())


def _same(a, b) -> bool:
    return (
        a.kind == b.kind
        and a.params == b.params
        and np.array_equal(a.pose0, b.pose0)
        and np.array_equal(a.speeds0, b.speeds0)
        and np.array_equal(a.theta, b.theta)
        and np.array_equal(a.deltas, b.deltas)
        and np.array_equal(a.reference.x, b.reference.x)
    )


def test_packaged_sets_load():
    # the three sets of the redesign and the question sets of the evaluation
    assert packaged_sets() == sorted(
        ["nominal", "offset", "robust", "approach", "mismatch", "limits", "noise-delay",
         "robust-v1"]
    )  # fmt: skip
    for name in packaged_sets():
        s = load_scenario_set(name)
        assert s.name == name and s.n_steps == round(s.duration / s.Ts)


@pytest.mark.parametrize("name", ["offset", "robust-v1", "mismatch", "noise-delay", "robust"])
def test_draws_reproducible_and_chunking_invariant(name):
    s = load_scenario_set(name)
    whole = s.draw(7, 10)
    again = s.draw(7, 10)
    parts = s.draw(7, 3) + s.draw(7, 4, start=3) + s.draw(7, 3, start=7)
    assert all(_same(a, b) for a, b in zip(whole, again, strict=True))
    assert all(_same(a, b) for a, b in zip(whole, parts, strict=True))
    val = s.draw(7, 10, stream=VALIDATION_STREAM)
    assert not any(_same(a, b) for a, b in zip(whole, val, strict=True))
    other = s.draw(8, 10, stream=TUNING_STREAM)
    assert not any(_same(a, b) for a, b in zip(whole, other, strict=True))
    for sc in whole:
        assert sc.reference.n_steps == s.n_steps and sc.deltas.shape == (s.n_steps, 2)
        d = math.hypot(sc.pose0[0] - sc.reference.x[0], sc.pose0[1] - sc.reference.y[0])
        assert d == pytest.approx(sc.offset, abs=1e-12)


def test_robust_draws_cover_the_declared_ranges():
    s = load_scenario_set("robust-v1")
    draws = s.draw(0, 200)
    kinds = {d.kind for d in draws}
    assert kinds == {"sinusoid", "circle", "line", "square", "lemniscate"}
    radii = [d.params["radius"] for d in draws if d.kind == "circle"]
    assert all(not (1.4 < r < 1.6 or 2.4 < r < 2.6 or 3.4 < r < 3.6) for r in radii)
    assert {d.parameters for d in draws} == {"p3dx-laser", "p3dx", "pioneer2"}
    on = [d for d in draws if d.disturbance_bound > 0]
    assert 60 < len(on) < 140 and all(np.abs(d.deltas).max() <= d.disturbance_bound for d in on)
    assert all(not d.deltas.any() for d in draws if d.disturbance_bound == 0)


def test_nominal_set_is_the_table1_scenario():
    table1 = Scenario.from_config(load_config(ROOT / "configs/table1.toml", []))
    s = load_scenario_set("nominal")
    assert s.n_steps == table1.n_steps and s.Ts == table1.Ts
    for sc in s.draw(0, 3):
        np.testing.assert_array_equal(sc.pose0, table1.pose0)
        np.testing.assert_array_equal(sc.speeds0, table1.speeds0)
        for f in ("x", "y", "dx", "dy"):
            np.testing.assert_array_equal(getattr(sc.reference, f), getattr(table1.reference, f))
        assert sc.theta.tolist() == list(table1.plant.theta)


@pytest.mark.parametrize(
    ("path", "value", "match"),
    [
        (("initial", "offset"), [2.0, 1.0], "initial.offset"),
        (("plant", "spread"), 0.7, r"plant.spread.*\[0, 0.5\]"),
        (("plant", "parameters"), ["p3at"], "plant.parameters"),
        (("disturbance", "bound"), [0.1, 1.5], "disturbance.bound"),
        (("set", "Ts"), -0.1, "set.Ts"),
        (("initial", "color"), 1, "initial.color"),
    ],
)
def test_bad_keys_are_one_line_errors(path, value, match):
    data = copy.deepcopy(_raw("offset"))
    data[path[0]][path[1]] = value
    with pytest.raises(LinterpError, match=match) as exc:
        parse_scenario_set(data)
    assert "\n" not in str(exc.value)


def test_bad_trajectory_keys():
    data = copy.deepcopy(_raw("offset"))
    data["trajectory"][1]["radius"] = [[0.0, 1.0]]
    with pytest.raises(LinterpError, match=r"trajectory\[1\].radius"):
        parse_scenario_set(data)
    data = copy.deepcopy(_raw("offset"))
    data["trajectory"][0]["kind"] = "spiral"
    with pytest.raises(LinterpError, match=r"trajectory\[0\].kind"):
        parse_scenario_set(data)


def test_family_section_is_an_unknown_key():
    # "family" names a controller family only: a [[family]] table is not read as trajectories
    data = copy.deepcopy(_raw("offset"))
    data["family"] = data.pop("trajectory")
    with pytest.raises(LinterpError, match=r"^scenario set section 'family' is unknown; allowed: "):
        parse_scenario_set(data)


# ------------------------------------------------------------------- held-out rule


def test_set_named_after_an_experiment_is_refused():
    data = copy.deepcopy(_raw("offset"))
    data["set"]["name"] = "Square"
    with pytest.raises(LinterpError, match="Sec. 5 experiment"):
        check_held_out(parse_scenario_set(data))
    data = copy.deepcopy(_raw("offset"))
    data["trajectory"][0]["label"] = "disturbance"
    with pytest.raises(LinterpError, match="Sec. 5 experiment"):
        check_held_out(parse_scenario_set(data))


def test_support_containing_the_circles_is_refused():
    data = copy.deepcopy(_raw("offset"))
    data["trajectory"][1]["radius"] = [0.8, 4.5]  # no gap at 1.5, 2.5, 3.5
    with pytest.raises(LinterpError, match="circles r=1.5"):
        check_held_out(parse_scenario_set(data))
    # the same circles can never start 1.5 m off: the set is then allowed
    data["initial"]["offset"] = [0.2, 1.2]
    check_held_out(parse_scenario_set(data))


def test_support_containing_the_square_and_the_disturbance_is_refused():
    data = copy.deepcopy(_raw("robust-v1"))
    data["trajectory"][3]["side"] = [1.0, 3.0]
    with pytest.raises(LinterpError, match="'square'"):
        check_held_out(parse_scenario_set(data))
    data = copy.deepcopy(_raw("robust-v1"))
    data["initial"]["offset"] = [0.0, 2.0]  # on-reference, moving starts, disturbance on
    with pytest.raises(LinterpError, match="'disturbance'"):
        check_held_out(parse_scenario_set(data))


def test_csv_file_of_the_square_is_refused(tmp_path):
    ref = square(0.1, side=2.0, speed=0.3, start=(5.0, -3.0))  # translated: same path
    f = tmp_path / "loop.csv"
    rows = ["t,x,y"] + [
        f"{t:.10g},{x:.12g},{y:.12g}" for t, x, y in zip(ref.t, ref.x, ref.y, strict=True)
    ]
    f.write_text("\n".join(rows) + "\n")
    data = copy.deepcopy(_raw("offset"))
    data["set"]["duration"] = 20.0
    data["trajectory"] = [{"kind": "csv", "paths": [str(f)]}]
    with pytest.raises(LinterpError, match="'square'"):
        check_held_out(parse_scenario_set(data, base=tmp_path))
    data["trajectory"] = [{"kind": "csv", "paths": [str(f)], "label": "loop"}]
    data["initial"]["heading_error"] = [0.5, 1.0]  # the Sec. 5 square starts with error 0
    check_held_out(parse_scenario_set(data, base=tmp_path))


_ROBUST = load_scenario_set("robust-v1")


@settings(max_examples=15, deadline=None)
@given(
    st.integers(0, 2**32), st.integers(0, 50), st.lists(st.integers(1, 3), min_size=1, max_size=3)
)
def test_any_chunking_gives_the_same_scenarios(seed, start, sizes):
    total = sum(sizes)
    whole = _ROBUST.draw(seed, total, start=start)
    parts, a = [], start
    for k in sizes:
        parts += _ROBUST.draw(seed, k, start=a)
        a += k
    assert all(_same(x, y) for x, y in zip(whole, parts, strict=True))
    assert [x.index for x in whole] == list(range(start, start + total))


@settings(max_examples=100, deadline=None)
@given(
    st.lists(st.tuples(st.floats(0, 10), st.floats(0, 5)), min_size=1, max_size=4),
    st.floats(0, 1, exclude_max=True),
)
def test_range_draws_stay_in_the_union(ivs, u):
    intervals = [[a, a + w] for a, w in ivs]
    r = Range.parse("k", intervals if len(intervals) > 1 else intervals[0])
    v = r.sample(u)
    assert any(a - 1e-12 <= v <= b + 1e-12 for a, b in r.intervals)
    assert r.contains(v)
