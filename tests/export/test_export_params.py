"""``--lang json|toml|yaml``: the gains and settings alone, read back by real parsers, and
the library's input checks, atomic writes and file permissions."""

from __future__ import annotations

import json
import os
import sys

import numpy as np
import pytest
from export_fixtures import make_table
from hypothesis import given
from hypothesis import strategies as st

from linterp.errors import LinterpError
from linterp.export import export_controller
from linterp.export.params import _scalar, to_yaml
from linterp.export.spec import load_spec
from linterp.io.results import read_tune

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib


@pytest.fixture(scope="module")
def li_table(tmp_path_factory):
    return make_table(tmp_path_factory.mktemp("li"), "li", 2, "lsq")


@pytest.fixture(scope="module")
def vfo_table(tmp_path_factory):
    return make_table(tmp_path_factory.mktemp("vfo"), "vfo", 0, "lsq")


def _expected(table, sim):
    df, meta = read_tune(table)
    row = df[df["sim"] == sim].iloc[0]
    return row, meta


def test_json_toml_hold_the_table_row_exactly(li_table, tmp_path):
    row, meta = _expected(li_table, 4)
    for lang, load in (("json", json.loads), ("toml", tomllib.loads)):
        res = export_controller(li_table, out_dir=tmp_path, sim=4, lang=lang)
        (path,) = res.files
        data = load(path.read_text())
        assert data["k"] == row["k"] and data["K1"] == row["K1"] and data["K2"] == row["K2"]
        assert data["roots"] == [row["r1"], row["r2"], row["r3"]]
        assert data["p"] == 2 and data["v_law"] == "lsq" and data["antiwindup"] == "none"
        assert data["Ts"] == meta["config"]["simulation"]["Ts"] and data["sim"] == 4


def test_yaml_is_a_ros2_parameter_file(li_table, vfo_table, tmp_path):
    yaml = pytest.importorskip("yaml")
    row, _ = _expected(li_table, 2)
    res = export_controller(li_table, out_dir=tmp_path, sim=2, lang="yaml", node_name="tracker")
    data = yaml.safe_load(res.files[0].read_text())
    assert list(data) == ["tracker"] and list(data["tracker"]) == ["ros__parameters"]
    params = data["tracker"]["ros__parameters"]
    assert params["k"] == row["k"] and isinstance(params["p"], int)
    assert params["saturate_output"] is False and params["controller"] == "li"
    res = export_controller(vfo_table, out_dir=tmp_path, lang="yaml")
    params = yaml.safe_load(res.files[0].read_text())["linterp_vfo"]["ros__parameters"]
    best = load_spec(vfo_table)
    assert params["k_p"] == best.gains["k_p"] and params["k_a"] == best.gains["k_a"]


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_yaml_and_toml_floats_round_trip(x):
    yaml = pytest.importorskip("yaml")
    assert yaml.safe_load(f"v: {_scalar(x, True)}")["v"] == x  # a float, not a string
    assert tomllib.loads(f"v = {_scalar(x, False)}")["v"] == x


def test_yaml_strings_and_lists_round_trip():
    yaml = pytest.importorskip("yaml")
    p = {"s": 'a "quoted" path\\ with ü', "l": [1e-9, 2.0], "b": True, "i": 3}
    assert yaml.safe_load(to_yaml(p, "n"))["n"]["ros__parameters"] == p


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"lang": "rust"}, "lang must be one of"),
        ({"precision": "half"}, "precision must be one of"),
        ({"sim": 99}, "sim must be one of the table's sims, 0..5"),
        ({"sim": 1, "best": True}, "either --sim N or --best"),
        ({"best": False}, "give --sim N or --best"),
        ({"lang": "yaml", "node_name": "9bad"}, "node_name must be letters"),
        ({"node_name": "x"}, "node_name applies to lang='yaml'"),
        ({"options": {"antiwindup": "clamp"}}, "clamp must be a finite number > 0"),
        ({"options": {"windup": 1}}, "options must be among"),
        (
            {"options": {"antiwindup": "conditional"}},
            "limits (V_max m/s, W_max rad/s) are required",
        ),
    ],
)
def test_bad_input_is_one_line_naming_the_parameter(li_table, tmp_path, kwargs, message):
    with pytest.raises(LinterpError) as exc:
        export_controller(li_table, out_dir=tmp_path / "out", **kwargs)
    assert message in str(exc.value) and "\n" not in str(exc.value)
    assert not (tmp_path / "out").exists()  # nothing written on bad input


def test_baseline_tables_refuse_li_options(vfo_table, tmp_path):
    with pytest.raises(LinterpError, match="anti-windup options apply to the li controller"):
        export_controller(vfo_table, out_dir=tmp_path, options={"clamp": 0.1})


def test_missing_and_diverged_tables(tmp_path, li_table):
    with pytest.raises(LinterpError, match="does not exist"):
        export_controller(tmp_path / "nope.parquet", out_dir=tmp_path)
    # a table whose row 1 is marked diverged (as tune writes it: status and sample)
    import pyarrow as pa

    from linterp.io.results import META_KEY, write_table

    df, meta = read_tune(li_table)
    df.loc[1, "status"], df.loc[1, "diverged_at"] = "diverged", 17
    df.loc[1, "cost"] = float("inf")  # a run that diverged costs inf
    table = pa.Table.from_pandas(df, preserve_index=False)
    path = write_table(
        table.replace_schema_metadata({META_KEY: json.dumps(meta).encode()}), tmp_path / "t.parquet"
    )
    with pytest.raises(LinterpError, match="sim 1 of .* diverged at sample 17"):
        export_controller(path, out_dir=tmp_path, sim=1)


def test_files_are_atomic_and_honour_the_umask(li_table, tmp_path):
    old = os.umask(0o027)
    try:
        res = export_controller(li_table, out_dir=tmp_path, lang="c")
    finally:
        os.umask(old)
    assert {f.name for f in res.files} >= {"linterp_li.h", "linterp_li.c", "golden.csv",
                                           "test_golden.c", "Makefile", "README.md"}  # fmt: skip
    assert all((f.stat().st_mode & 0o777) == 0o640 for f in res.files)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f.name for f in res.files)


def test_golden_csv_is_the_closed_loop_and_reads_back_exactly(li_table, tmp_path):
    import csv

    res = export_controller(li_table, out_dir=tmp_path)
    with open(tmp_path / "golden.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    g = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
    for name in ("x", "y", "theta", "V", "W", "state_U2_t"):
        assert np.array_equal(g[name], res.golden.columns[name])
    # the poses are a closed loop: the next pose is the plant's answer, not the reference
    assert np.array_equal(g["x_ref_next"][:-1], g["x_ref"][1:])
    assert not np.array_equal(g["x"][1:], g["x_ref"][1:])
    assert res.golden.cost == pytest.approx(res.spec.cost, rel=1e-12)
    # and the trace is the table's own scenario: same number of steps
    _, meta = read_tune(li_table)
    assert res.golden.n_steps == meta["config"]["simulation"]["n_steps"] == len(rows)
