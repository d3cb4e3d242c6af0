"""Families as strata: objectives within each family, then across, by hand."""

from __future__ import annotations

import numpy as np
import pytest

from linterp.errors import LinterpError
from linterp.scenario.sets import Families, load_scenario_set, parse_scenario_set
from linterp.tuning.objectives import parse_objective
from linterp.tuning.strata import family_summary, stratified_objective

# two candidates, six scenarios in three families: a (3), b (2), sq (1)
C = np.array([[1.0, 2.0, 6.0, 4.0, 8.0, 100.0], [3.0, 3.0, 3.0, 1.0, 1.0, np.inf]])
LABELS = np.array(["a", "a", "a", "b", "b", "sq"])


def test_max_across_families_by_hand():
    fam = Families(aggregate="max")
    comb, per = stratified_objective(C, LABELS, parse_objective("mean"), fam)
    # a: mean(1, 2, 6) = 3, b: mean(4, 8) = 6, sq: 100 -> max 100; row 1: 3, 1, inf -> inf
    assert per["a"].tolist() == [3.0, 3.0]
    assert per["b"].tolist() == [6.0, 1.0]
    assert comb.tolist() == [100.0, np.inf]


def test_unpassable_family_never_sets_the_objective():
    fam = Families(aggregate="max", unpassable=("sq",))
    comb, per = stratified_objective(C, LABELS, parse_objective("max"), fam)
    # a: max 6 / 3, b: max 8 / 1; the square (100 / inf) is reported, not combined
    assert comb.tolist() == [8.0, 3.0]
    assert per["sq"].tolist() == [100.0, np.inf]
    # a divergence in the unpassable family still makes the candidate infeasible
    div = np.zeros(C.shape, dtype=bool)
    div[0, 5] = True
    comb, _ = stratified_objective(C, LABELS, parse_objective("max"), fam, div)
    assert comb.tolist() == [np.inf, 3.0]


def test_weighted_mean_by_hand():
    fam = Families(aggregate="mean", weights=(("a", 3.0), ("b", 1.0)), unpassable=("sq",))
    comb, _ = stratified_objective(C, LABELS, parse_objective("cvar:0.5"), fam)
    # cvar:0.5 of a (1, 2, 6): m = 1.5 -> (6 + 0.5·2)/1.5 = 14/3; of b (4, 8): 8
    # row 0: (3·14/3 + 1·8)/4 = 22/4 = 5.5; row 1: a 3, b 1 -> (9 + 1)/4 = 2.5
    assert comb == pytest.approx([5.5, 2.5])


def test_every_family_unpassable_is_refused():
    fam = Families(unpassable=("a", "b", "sq"))
    with pytest.raises(LinterpError, match="unpassable"):
        stratified_objective(C, LABELS, parse_objective("max"), fam)


def test_family_summary_flags_the_unpassable():
    rows = family_summary(C[0], LABELS, Families(unpassable=("sq",)), ("mean", "max"))
    assert [(r["family"], r["n"], r["mean"], r["max"], r["unpassable"]) for r in rows] == [
        ("a", 3, 3.0, 6.0, False),
        ("b", 2, 6.0, 8.0, False),
        ("sq", 1, 100.0, 100.0, True),
    ]


def _set(families: dict | None = None, **traj) -> dict:
    data = {
        "set": {"name": "t", "Ts": 0.1, "duration": 2.0},
        "trajectory": [
            {"kind": "line", "speed": 0.2, **traj},
            {"kind": "circle", "radius": 1.0, "speed": 0.2},
        ],
        "initial": {"offset": 0.3, "at_rest": 0.5},
    }
    if families is not None:
        data["families"] = families
    return data


def test_draws_carry_their_family():
    sset = parse_scenario_set(_set())
    for sc in sset.draw(0, 12):
        assert sc.family == f"{sc.kind}/{'rest' if sc.at_rest else 'moving'}"
    lab = parse_scenario_set(_set({"by": "label"}, family="straight"))
    assert {sc.family for sc in lab.draw(0, 12)} <= {"straight", "circle"}


def test_families_do_not_change_the_draws():
    a = parse_scenario_set(_set()).draw(3, 5)
    b = parse_scenario_set(_set({"by": "label", "aggregate": "mean"})).draw(3, 5)
    for x, y in zip(a, b, strict=True):
        assert x.pose0.tobytes() == y.pose0.tobytes() and x.kind == y.kind


@pytest.mark.parametrize(
    "fam, msg",
    [({"by": "x"}, "families.by"), ({"aggregate": "sum"}, "families.aggregate"),
     ({"unpassable": "sq"}, "families.unpassable"), ({"bogus": 1}, "families.bogus")],
)  # fmt: skip
def test_bad_families_section(fam, msg):
    with pytest.raises(LinterpError, match=msg):
        parse_scenario_set(_set(fam))


def test_packaged_robust_draws_unchanged_by_the_families_field():
    sc = load_scenario_set("robust-v1").draw(0, 1)[0]
    assert sc.family.startswith(sc.kind + "/")
