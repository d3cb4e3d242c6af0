"""Parquet results: schema, metadata round trip, atomic writes, file naming."""

from __future__ import annotations

import json
from datetime import datetime

import numpy as np
import pyarrow.parquet as pq
import pytest
from helpers import small_config

import linterp
from linterp.errors import LinterpError
from linterp.io import results as results_mod
from linterp.io.names import find_tune_files, tune_filename
from linterp.io.results import ensure_writable_dir, ensure_writable_file, read_tune, write_tune
from linterp.scenario.config import config_from_dict
from linterp.tuning import tune


@pytest.fixture(scope="module")
def run2():
    return tune(small_config(), 2, n=12, seed=4, jobs=1)


def test_schema_and_metadata_round_trip(tmp_path, run2):
    path = write_tune(run2, tmp_path)
    assert path.name == "tune_li_lsq_p2.parquet"
    schema = pq.read_schema(path)
    assert schema.names == [
        "sim", "r1", "r2", "r3", "k", "K1", "K2",
        "cost", "iae", "ise", "effort", "status", "diverged_at",
        "p", "v_law", "controller", "scenario",
    ]  # fmt: skip
    assert str(schema.field("sim").type) == "int64"
    assert str(schema.field("diverged_at").type) == "int64"
    assert str(schema.field("status").type) == "string"
    df, meta = read_tune(path)
    np.testing.assert_array_equal(df["sim"], np.arange(12))
    np.testing.assert_array_equal(df[["r1", "r2", "r3"]].to_numpy(), run2.draws)
    assert df["cost"].to_numpy().tobytes() == run2.cost.tobytes()
    np.testing.assert_array_equal(df["K2"], run2.columns["K2"])
    assert set(df["status"]) <= {"ok", "diverged"}
    assert ((df["status"] == "diverged") == (df["diverged_at"] >= 0)).all()
    assert (meta["seed"], meta["p"], meta["n"], meta["v_law"]) == (4, 2, 12, "lsq")
    assert meta["version"] == linterp.__version__
    assert "created" not in meta and "wall_time_s" not in meta  # no clock time
    # the stored config is the full resolved one and validates again unchanged
    assert meta["config"] == json.loads(json.dumps(run2.config))
    assert config_from_dict(meta["config"]).data == run2.config


def test_diverged_rows_are_stored(tmp_path):
    r = tune(small_config("simulation.n_steps=600"), 2, n=12, seed=0, jobs=1, v_law="paper")
    df, meta = read_tune(write_tune(r, tmp_path))
    assert meta["v_law"] == "paper"
    div = df["status"] == "diverged"
    assert div.any() and np.isinf(df.loc[div, "cost"]).all()
    assert (df.loc[div, "diverged_at"] > 0).all()


def test_write_is_atomic(tmp_path, run2, monkeypatch):
    target = write_tune(run2, tmp_path)
    before = target.read_bytes()

    def broken(table, where, **kw):
        with open(where, "wb") as fh:
            fh.write(b"PAR1 half")  # a partial file, then the crash
        raise OSError("disk full")

    monkeypatch.setattr(pq, "write_table", broken)
    with pytest.raises(LinterpError, match="cannot write .*tune_li_lsq_p2.parquet.*disk full"):
        write_tune(run2, tmp_path)  # one CLI error line, not a traceback
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tune_li_lsq_p2.parquet"]


def test_file_names_and_discovery(tmp_path):
    assert tune_filename(0) == "tune_li_lsq_p0.parquet"
    assert tune_filename(1, "paper") == "tune_li_paper_p1.parquet"
    assert tune_filename(2, "arc") == "tune_li_arc_p2.parquet"
    assert tune_filename(0, "none", "vfo") == "tune_vfo_p0.parquet"
    names = [tune_filename(p, law) for p in (0, 2) for law in ("lsq", "paper", "arc")]
    names += [tune_filename(0, "none", c) for c in ("vfo", "kanayama")] + ["tune_li_lsq_p1.csv"]
    for name in names:
        (tmp_path / name).write_bytes(b"")
    assert sorted(find_tune_files(tmp_path)) == [0, 2]
    assert [f.name for f in find_tune_files(tmp_path, "paper").values()] == [
        "tune_li_paper_p0.parquet",
        "tune_li_paper_p2.parquet",
    ]
    assert list(find_tune_files(tmp_path, "none", "vfo")) == [0]
    assert find_tune_files(tmp_path / "none") == {}


def test_no_glob_mixes_the_laws_or_controllers(tmp_path):
    """The glob of one kind's files matches no other kind's (the stable-law glob once also
    matched the paper-law files, and a query mixed their divergences in)."""
    kinds = [("lsq", "li"), ("paper", "li"), ("arc", "li"), ("none", "vfo"), ("none", "kanayama")]
    for law, ctrl in kinds:
        for p in (0, 1, 2):
            (tmp_path / tune_filename(p, law, ctrl)).write_bytes(b"")
    for law, ctrl in kinds:
        pattern = tune_filename(0, law, ctrl).replace("_p0.", "_p*.")
        found = sorted(f.name for f in tmp_path.glob(pattern))
        assert found == sorted(tune_filename(p, law, ctrl) for p in (0, 1, 2)), pattern


def test_every_row_names_its_run(tmp_path, run2):
    df, _ = read_tune(write_tune(run2, tmp_path))
    assert (df["p"] == 2).all() and (df["v_law"] == "lsq").all()
    assert (df["controller"] == "li").all() and (df["scenario"] == run2.scenario).all()
    assert df["scenario"].iloc[0] == "table1"


def test_metadata_is_deterministic(tmp_path, monkeypatch):
    """The same run writes the same bytes (no creation or wall time in the file)."""
    monkeypatch.delenv("SOURCE_DATE_EPOCH", raising=False)
    a = write_tune(tune(small_config(), 1, n=6, seed=2, jobs=1), tmp_path / "a")
    b = write_tune(tune(small_config(), 1, n=6, seed=2, jobs=1), tmp_path / "b")
    assert a.read_bytes() == b.read_bytes()
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    _, meta = read_tune(write_tune(tune(small_config(), 1, n=6, seed=2, jobs=1), tmp_path / "c"))
    assert datetime.fromisoformat(meta["created"]) == datetime.fromisoformat(
        "2023-11-14T22:13:20+00:00"
    )
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "yesterday")
    with pytest.raises(LinterpError, match="SOURCE_DATE_EPOCH must be an integer"):
        write_tune(tune(small_config(), 1, n=6, seed=2, jobs=1), tmp_path / "d")


def test_every_file_records_the_numerical_libraries_versions(tmp_path, run2):
    """numpy in every file; mujoco only where the plant is MuJoCo's, scipy only where a
    search method drew with it; a writer's own ``versions`` is kept."""
    from importlib.metadata import PackageNotFoundError, version

    from linterp.io.results import read_frame, with_versions, write_columns, write_frame

    try:
        mujoco = version("mujoco")
    except PackageNotFoundError:  # the optional extra is absent: said so, not guessed
        mujoco = "not installed"
    _, meta = read_tune(write_tune(run2, tmp_path))
    assert meta["versions"] == {"numpy": np.__version__}
    mj = with_versions({"config": {"plant": {"kind": "mujoco"}}})["versions"]
    assert mj == {"numpy": np.__version__, "mujoco": mujoco}
    assert with_versions({"plant": "mujoco"})["versions"]["mujoco"] == mujoco
    assert with_versions({"method": "sobol"})["versions"]["scipy"] == version("scipy")
    assert "scipy" not in with_versions({"method": "random"})["versions"]
    assert "scipy" in with_versions({"draws": "method cmaes"})["versions"]
    own = {"versions": {"numpy": "1.0"}}
    assert with_versions(own) is own
    import pandas as pd

    df = pd.DataFrame({"x": [1.0]})
    assert read_frame(write_frame(df, {"plant": "pioneer"}, tmp_path / "f.parquet"))[1][
        "versions"
    ] == {"numpy": np.__version__}
    history = write_columns({"x": np.ones(2)}, {"method": "sobol"}, tmp_path / "h.parquet")
    assert "scipy" in json.loads(pq.read_schema(history).metadata[b"linterp"])["versions"]


def test_unreadable_files(tmp_path):
    with pytest.raises(LinterpError, match="does not exist"):
        read_tune(tmp_path / "tune_li_lsq_p0.parquet")
    bad = tmp_path / "tune_li_lsq_p0.parquet"
    bad.write_bytes(b"not parquet")
    with pytest.raises(LinterpError, match="not a readable Parquet file"):
        read_tune(bad)


def test_output_location_checks(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(LinterpError, match="exists and is not a directory"):
        ensure_writable_dir(f)
    with pytest.raises(LinterpError, match="is not a writable directory"):
        ensure_writable_dir(f / "sub")
    assert ensure_writable_dir(tmp_path / "new" / "dir").is_dir()
    with pytest.raises(LinterpError, match="is a directory"):
        ensure_writable_file(tmp_path)
    with pytest.raises(LinterpError, match="does not exist"):
        ensure_writable_file(tmp_path / "nodir" / "run.parquet")
    assert not (tmp_path / "nodir").exists()
    assert results_mod.META_KEY == b"linterp"


def test_unwritable_locations_are_found_before_writing(tmp_path, monkeypatch):
    # os.access says "writable" to root and on read-only mounts; the check must not rely
    # on it. Simulate such a filesystem: every file creation in the directory fails.
    import errno
    import tempfile

    d = tmp_path / "ro"
    d.mkdir()

    def refuse(*args, **kwargs):
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    with pytest.raises(LinterpError, match=r"^out '.*run.csv' is not writable: Read-only"):
        ensure_writable_file(d / "run.csv")
    with pytest.raises(LinterpError, match="cannot write .* Read-only file system"):
        with results_mod.atomic_path(d / "run.csv"):
            pass
    assert list(d.iterdir()) == []


def test_failed_write_is_one_error_and_leaves_nothing(tmp_path):
    target = tmp_path / "t.bin"
    target.write_bytes(b"old")
    with pytest.raises(LinterpError, match="cannot write .*No space left"):
        with results_mod.atomic_path(target) as tmp:
            tmp.write_bytes(b"half")
            raise OSError(28, "No space left on device")
    assert target.read_bytes() == b"old" and sorted(tmp_path.iterdir()) == [target]


def test_experiment_file_names_never_overlap_under_their_globs():
    from fnmatch import fnmatch

    from linterp.io import names

    runs = [names.experiment_run(e, lab) for e in ("square", "circles") for lab in ("C1", "C5")]
    assert runs[0] == "square_C1.parquet"
    seeded = [names.experiment_metrics("disturbance"), names.experiment_band("disturbance")]
    assert seeded == ["disturbance_metrics.parquet", "disturbance_band.parquet"]
    everything = runs + seeded + [names.experiment_figure_name("square")]
    assert [f for f in everything if fnmatch(f, names.experiment_runs_glob("square"))] == runs[:2]
    assert [f for f in everything if fnmatch(f, names.experiment_runs_glob())] == runs
    assert not fnmatch(
        names.experiment_run("square", "C2"), names.experiment_runs_glob(labels="C1")
    )
    assert names.experiment_figure_name("circles", "svg") == "circles.svg"
    assert fnmatch(names.single_circle_dir(1.5), names.single_circle_glob())
    assert names.single_circle_dir(2.0) == "circle-r2"
