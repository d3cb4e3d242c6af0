"""A catalogue of hostile inputs, across every command, and what each must give.

Every case is one command line a new user or a careless script could type. Each must:
exit with code 2; print exactly one line on stderr (``error: …``) naming the option,
config key or file at fault; print no traceback; and create, change or remove nothing in
the test's world (its output directories, inputs and working directory are checksummed
before and after the case).

``{W}`` in a case is the world directory (see :func:`world`): a good config, hostile
configs and CSV files, results directories whose files lie about what they are, an
existing output directory with a finished table, and an unfinished checkpoint.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import stat
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from helpers import TABLE1
from typer.testing import CliRunner

from linterp.cli import app
from linterp.io.results import META_KEY, write_tune
from linterp.scenario.config import load_config
from linterp.scenario.sets import SETS_DIR
from linterp.tuning.montecarlo import tune

runner = CliRunner()
LONG = "n" * 300  # longer than any file system's name limit (255 bytes)
FAST = ["--set", "simulation.n_steps=20", "--n", "4", "--quiet"]


def _tree_checksum(root: Path) -> str:
    """Names, kinds, modes and contents of everything under ``root``."""
    h = hashlib.sha256()
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames.sort()
        for name in sorted(dirnames + filenames):
            p = Path(dirpath) / name
            st = p.lstat()
            h.update(f"{p.relative_to(root)}|{stat.S_IFMT(st.st_mode)}|{st.st_mode:o}|".encode())
            if stat.S_ISREG(st.st_mode):
                h.update(p.read_bytes())
            elif stat.S_ISLNK(st.st_mode):
                h.update(os.readlink(p).encode())
    return h.hexdigest()


def _csv_config(w: Path, name: str, body: bytes | str | None, extra: str = "") -> None:
    """configs/csv_<name>.toml: the Table 1 config with a CSV trajectory at csv/<name>."""
    path = w / "csv" / name
    if body is not None:
        path.write_bytes(body if isinstance(body, bytes) else body.encode())
    text = TABLE1.read_text()
    head, rest = text.split("\n[trajectory]", 1)
    rest = rest[rest.index("\n[plant]") :]
    traj = f'\n[trajectory]\nkind = "csv"\npath = "{path}"\n{extra}\n'
    (w / "configs" / f"csv_{name}.toml").write_text(head + traj + rest)


def _lying_results(w: Path, good: Path) -> None:
    """res/<case>/: one results directory per way a tuning file can lie or be broken."""
    table = pq.read_table(good)
    meta = json.loads(table.schema.metadata[META_KEY])

    def put(case, tab, name="tune_li_lsq_p1.parquet"):
        d = w / "res" / case
        d.mkdir(parents=True)
        pq.write_table(tab, d / name)

    def with_meta(raw):
        return table.replace_schema_metadata({META_KEY: raw})

    put("renamed_p2", table, "tune_li_lsq_p2.parquet")
    put("meta_p5", with_meta(json.dumps(meta | {"p": 5}).encode()))
    put("meta_paper", with_meta(json.dumps(meta | {"v_law": "paper"}).encode()))
    put("meta_vfo", with_meta(json.dumps(meta | {"controller": "vfo"}).encode()))
    put("meta_n_wrong", with_meta(json.dumps(meta | {"n": 99}).encode()))
    put("meta_not_json", with_meta(b"{not json"))
    put("meta_list", with_meta(b"[1, 2]"))
    put("meta_empty", with_meta(b"{}"))
    put("meta_p_string", with_meta(json.dumps(meta | {"p": "1"}).encode()))
    put("meta_config_list", with_meta(json.dumps(meta | {"config": []}).encode()))
    put("no_meta", table.replace_schema_metadata({}))
    put("no_cost", table.drop(["cost"]))
    put("no_status", table.drop(["status"]))
    put("no_root", table.drop(["r2"]))
    put("no_gain", table.drop(["K1"]))
    i = table.column_names.index("cost")
    strings = pa.array([str(v) for v in table.column("cost").to_pylist()])
    put("string_cost", table.set_column(i, "cost", strings))
    put("zero_rows", table.slice(0, 0))
    put("extra_root", table.append_column("r3", table.column("r1")))
    for case, body in {
        "garbage": os.urandom(4096),
        "empty_file": b"",
        "truncated": good.read_bytes()[:300],
        "text": b"sim,cost\n0,1\n",
    }.items():
        d = w / "res" / case
        d.mkdir(parents=True)
        (d / "tune_li_lsq_p1.parquet").write_bytes(body)
    d = w / "res" / "dir_named_parquet"
    (d / "tune_li_lsq_p1.parquet").mkdir(parents=True)
    d = w / "res" / "no_paper"  # a good stable table, but the paper-law file is missing
    d.mkdir(parents=True)
    shutil.copy(good, d / "tune_li_lsq_p1.parquet")


def _plots(w: Path) -> None:
    """plot/: saved runs that are broken, and one good run saved under a figure's name."""
    d = w / "plot"
    d.mkdir()
    head = "t,x,y,theta,x_ref,y_ref,V,W\n"
    row = "0.1,0,0,0,0,0,0,0\n"
    for name, body in {
        "empty.csv": b"",
        "header.csv": head.encode(),
        "one.csv": (head + row).encode(),
        "binary.csv": os.urandom(2000),
        "nul.csv": (head + "0,0\x00,0,0,0,0,0,0\n" + row).encode(),
        "nan.csv": (head + "0,nan,0,0,0,0,0,0\n" + row).encode(),
        "garbage.parquet": os.urandom(3000),
    }.items():
        (d / name).write_bytes(body)
    sim = ["simulate", "--p", "1", "--roots", "0.9,0.9", *G, "--set", "simulation.n_steps=20"]
    r = runner.invoke(app, [a.replace("{W}", str(w)) for a in [*sim, "--out", f"{d}/run.parquet"]])
    assert r.exit_code == 0, r.output
    t = pq.read_table(d / "run.parquet")
    meta = json.loads(t.schema.metadata[META_KEY])
    for name, raw in {
        "not_json": b"{not json",
        "list": b"[1]",
        "soon": json.dumps(meta | {"diverged_at": "soon"}).encode(),
    }.items():
        pq.write_table(t.replace_schema_metadata({META_KEY: raw}), d / f"{name}.parquet")
    shutil.copy(d / "run.parquet", d / "run.png")


def _kinds(w: Path, good: Path) -> None:
    """kinds/: copies of a good table with other names, damaged, and linterp's other kinds
    of table (a robust run's three tables, an exported gains table)."""
    d = w / "kinds"
    d.mkdir()
    table = pq.read_table(good)
    meta = json.loads(table.schema.metadata[META_KEY])
    cfg = meta["config"]

    def put(name, tab=table, new_meta=None):
        if new_meta is not None:
            tab = tab.replace_schema_metadata({META_KEY: json.dumps(new_meta).encode()})
        pq.write_table(tab, d / name)

    def col(name, values):
        i = table.column_names.index(name)
        return table.set_column(i, name, pa.array(values, type=table.schema.field(name).type))

    cost = table.column("cost").to_pylist()
    for c in ("K1", "cost", "sim"):
        put(f"no_{c}.parquet", table.drop([c]))
    put("zero.parquet", table.slice(0, 0))
    put("config_empty.parquet", new_meta=meta | {"config": {}})
    put("ts_fast.parquet", new_meta=meta | {"config": cfg | {"simulation": cfg["simulation"]
                                                              | {"Ts": "fast"}}})  # fmt: skip
    put("draws_zz.parquet", new_meta=meta | {"draw_columns": ["r1", "zz"]})
    put("nan_cost.parquet", col("cost", [float("nan"), *cost[1:]]))
    put("neg_cost.parquet", col("cost", [-1.0, *cost[1:]]))
    put("nan_gain.parquet", col("K1", [float("nan"), *table.column("K1").to_pylist()[1:]]))
    put("dup_sims.parquet", col("sim", [0, 0, 1, 2]))
    put("sims_10.parquet", col("sim", [10, 11, 12, 13]))
    put("diverged_finite.parquet", col("status", ["diverged", "ok", "ok", "ok"]))
    put("nan_root.parquet", col("r1", [float("nan"), *table.column("r1").to_pylist()[1:]]))
    put("gains_lie.parquet", col("K1", [v * 1.01 for v in table.column("K1").to_pylist()]))
    (w / "userdir").mkdir()
    (w / "userdir" / "README.md").write_text("the user's own notes\n")
    for case in ("nan_cost", "neg_cost", "nan_gain", "dup_sims", "diverged_finite"):
        (w / "res" / f"k_{case}").mkdir()
        shutil.copy(d / f"{case}.parquet", w / "res" / f"k_{case}" / "tune_li_lsq_p1.parquet")
    _plots(w)
    _robust_inputs(w, good)


def _robust_inputs(w: Path, good: Path) -> None:
    """rob/: a robust run's three tables; res/robust_*/: bad robust report inputs; rres/:
    candidates for `experiment --gains robust`; configs/set_*.toml: bad set names."""
    rob = [*G, "--out", f"{w}/rob", "--scenario-set", "nominal", "--n-scenarios", "2"]
    r = runner.invoke(app, [a.replace("{W}", str(w)) for a in ["robust", "--p", "1", *FAST, *rob]])
    assert r.exit_code == 0, r.output
    cand = pq.read_table(w / "rob" / "tune_nominal_li_p1_candidates.parquet")
    (w / "rres" / "robust").mkdir(parents=True)  # what `experiment --gains robust` reads
    pq.write_table(cand, w / "rres" / "robust" / "tune_robust_li_p1_candidates.parquet")
    text = (SETS_DIR / "nominal.toml").read_text()
    (w / "configs" / "set_binary.toml").write_bytes(os.urandom(600))
    for case, old_new in {
        "params_nested": ('parameters = ["p3dx-laser"]', 'parameters = [["p3dx-laser"]]'),
        "speeds_bools": ("speeds = [0.28284271247461906, 0.0]", "speeds = [true, false]"),
    }.items():
        assert old_new[0] in text
        (w / "configs" / f"set_{case}.toml").write_text(text.replace(*old_new))
    traj = 'kind = "sinusoid"\namplitude = 1.0\nomega = 0.2\nspeed = 0.2\n'
    assert traj in text
    for case, path in {
        "csv_zero": "/dev/zero",
        "csv_missing": "no_such.csv",
        "csv_dir": ".",
    }.items():
        body = text.replace(traj, f'kind = "csv"\npaths = [{json.dumps(path)}]\n')
        (w / "configs" / f"set_{case}.toml").write_text(body)
    for case, name in {"slash": "a/b", "long": "s" * 300, "control": "a\x1bb"}.items():
        body = text.replace('name = "nominal"', f"name = {json.dumps(name)}")
        assert body != text
        (w / "configs" / f"set_{case}.toml").write_text(body)
    for case, files in {
        "not_json": {"validate_x.json": b"{not json"},
        "no_parquet": {"validate_x.json": b'{"label": "x"}'},
        "no_mean": {"tune_nominal_li_p1_candidates.parquet": cand.drop(["mean"])},
    }.items():
        r = w / "res" / f"robust_{case}"
        (r / "robust").mkdir(parents=True)
        shutil.copy(good, r / "tune_li_lsq_p1.parquet")
        for name, body in files.items():
            if isinstance(body, bytes):
                (r / "robust" / name).write_bytes(body)
            else:
                pq.write_table(body, r / "robust" / name)


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    w = tmp_path_factory.mktemp("world")
    for sub in ("configs", "csv", "cwd", "res", "empty"):
        (w / sub).mkdir()
    shutil.copy(TABLE1, w / "configs" / "good.toml")
    (w / "configs" / "bad.toml").write_text("[[[\n")
    (w / "configs" / "binary.toml").write_bytes(os.urandom(512))
    (w / "configs" / "typo.toml").write_text(TABLE1.read_text() + "\n[extra]\nx = 1\n")
    (w / "configs" / "wrongtype.toml").write_text(
        TABLE1.read_text().replace("n = 1000 ", 'n = "many" ')
    )
    (w / "afile").write_text("not a directory\n")
    big = "t,x,y\n" + "0," + "9" * 200_000 + ",0\n"  # one field over csv's 128 KiB limit
    rows = "".join(f"{i / 10:.1f},{i / 10:.1f},0\n" for i in range(30))
    for name, body, extra in [
        ("binary.csv", os.urandom(4096), ""),
        ("longline.csv", big, ""),
        ("nul.csv", "t,x,y\n0,0\x00,0\n", ""),
        ("empty.csv", "", ""),
        ("header_only.csv", "t,x,y\n", ""),
        ("no_header.csv", rows, ""),
        ("nan.csv", "t,x,y\n" + rows.replace("0.5,0.5", "0.5,nan"), ""),
        ("words.csv", "t,x,y\n" + rows + "a,b,c\n", ""),
        ("backwards.csv", "t,x,y\n0.2,0,0\n0.1,0,0\n0.0,0,0\n", ""),
        ("spacing.csv", "t,x,y\n" + "".join(f"{i * 0.3:.1f},{i},0\n" for i in range(9)), ""),
        ("missing.csv", None, ""),
        ("huge_resample.csv", "t,x,y\n0,0,0\n1e9,1,0\n2e9,2,0\n", "resample = true"),
    ]:
        _csv_config(w, name, body, extra)
    cfg = load_config(TABLE1, ["simulation.n_steps=20"])
    res = tune(cfg, 1, n=4, backend="sequential")
    good = write_tune(res, w / "good")
    _lying_results(w, good)
    _kinds(w, good)
    out = w / "out"  # a finished table that no refused command may touch
    write_tune(tune(cfg, 0, n=4, backend="sequential"), out)
    ck = w / "ckpt"  # an unfinished run of p = 1, n = 4, chunks of 2
    ck_cfg = ["--config", w / "configs" / "good.toml", "--out", ck, "--chunk-size", "2"]
    r = runner.invoke(app, [str(a) for a in ["tune", "--p", "1", *FAST, *ck_cfg]])
    assert r.exit_code == 0, r.output
    (ck / "tune_li_lsq_p1").mkdir()
    (ck / "tune_li_lsq_p1.parquet").rename(ck / "kept.parquet")
    manifest = {
        "format": "linterp-tune-checkpoint/1",
        "config_hash": "0" * 64,
        "seed": 0,
        "p": 1,
        "n": 4,
        "v_law": "lsq",
        "controller": "li",
        "config": {},
        "chunk_plan": {"n": 4, "chunk_size": 2, "n_chunks": 2},
    }
    (ck / "tune_li_lsq_p1" / "manifest.json").write_text(json.dumps(manifest))
    return w


G = ["--config", "{W}/configs/good.toml"]
T = ["tune", "--p", "1", *G, "--out", "{W}/new"]  # a tune that would otherwise run
S = ["simulate", "--p", "1", "--roots", "0.9,0.9", *G]
R = ["robust", "--p", "1", *G, "--out", "{W}/new", "--scenario-set", "nominal"]  # would run
B = ["benchmark", "--train-set", "nominal", "--test-set", "nominal", *G, "--out", "{W}/newb"]
RP = ["report", "--out", "{W}/rep", "--no-paper-law", "--results"]
E = ["experiment", "square", "--out", "{W}/exp"]
CAL = ["calibrate", "--out", "{W}/cal.json"]
X = ["export", "--out", "{W}/exported"]
VG = ["validate", "--scenario-set", "nominal", "--n-scenarios", "2", "--out", "{W}/val", "--gains"]
VG0 = ["validate", "--n-scenarios", "2", "--gains", "{W}/good/tune_li_lsq_p1.parquet"]
V = [*VG, "{W}/good/tune_li_lsq_p1.parquet"]  # a validate that would otherwise run


K = "{W}/kinds"
GOOD = "{W}/good/tune_li_lsq_p1.parquet"
MATRIX = "{W}/rob/tune_nominal_li_p1_matrix.parquet"
HISTORY = "{W}/rob/tune_nominal_li_p1_history.parquet"
SG = ["simulate", *G, "--gains"]
VG1 = ["validate", "--scenario-set", "nominal", "--n-scenarios", "2", "--gains"]


def _set(key_value: str, fragment: str | None = None):
    return ([*T, *FAST, "--set", key_value], fragment or key_value.split("=")[0])


def _csv(name: str, fragment: str | None = None):
    args = ["tune", "--p", "1", "--config", f"{{W}}/configs/csv_{name}.toml", "--out", "{W}/new"]
    return ([*args, *FAST], fragment or name)


def _lie(case: str, fragment: str):
    return ([*RP, f"{{W}}/res/{case}"], fragment)


CASES = {
    # ---- tune: the command line ----------------------------------------------------
    "tune-p-negative": ([*T, "--p", "-1"], "--p"),
    "tune-p-21": ([*T, "--p", "21"], "--p"),
    "tune-p-word": ([*T, "--p", "two"], "--p"),
    "tune-p-empty": ([*T, "--p", ""], "--p"),
    "tune-p-float": ([*T, "--p", "1.5"], "--p"),
    "tune-p-double-comma": ([*T, "--p", "1,,2"], "--p"),
    "tune-p-all-and-more": ([*T, "--p", "all,3"], "--p"),
    "tune-p-missing": (["tune", *G], "--p"),
    "tune-n-zero": ([*T, "--n", "0"], "--n"),
    "tune-n-negative": ([*T, "--n", "-5"], "--n"),
    "tune-n-word": ([*T, "--n", "abc"], "--n"),
    "tune-n-float": ([*T, "--n", "1e3"], "--n"),
    "tune-n-huge": ([*T, "--n", str(10**12)], "--n"),
    "tune-n-empty": ([*T, "--n", ""], "--n"),
    "tune-seed-negative": ([*T, "--seed", "-1"], "--seed"),
    "tune-seed-word": ([*T, "--seed", "x"], "--seed"),
    "tune-jobs-zero": ([*T, "--jobs", "0"], "--jobs"),
    "tune-jobs-negative": ([*T, "--jobs", "-3"], "--jobs"),
    "tune-jobs-float": ([*T, "--jobs", "1.5"], "--jobs"),
    "tune-chunk-zero": ([*T, "--chunk-size", "0"], "--chunk-size"),
    "tune-chunk-word": ([*T, "--chunk-size", "x"], "--chunk-size"),
    "tune-v-law": ([*T, "--v-law", "fast"], "--v-law"),
    "tune-backend": ([*T, "--backend", "mpi"], "--backend"),
    "tune-controller": ([*T, "--controller", "foo"], "--controller"),
    "tune-controller-default-out": (
        ["tune", "--p", "1", *G, "--controller", "foo"],
        "--controller",
    ),
    "tune-n-huge-default-out": (["tune", "--p", "1", *G, "--n", "100000000000"], "--n"),
    "tune-controller-empty": ([*T, "--controller", ""], "--controller"),
    "tune-unknown-option": ([*T, "--bogus"], "--bogus"),
    "tune-scheduler-without-dask": ([*T, "--scheduler", "tcp://127.0.0.1:1"], "--scheduler"),
    "tune-dask-no-scheduler": ([*T, "--backend", "dask"], "--scheduler"),
    "tune-dask-no-scheme": (
        [*T, "--backend", "dask", "--scheduler", "127.0.0.1:8786"],
        "--scheduler",
    ),
    "tune-dask-port-0": ([*T, "--backend", "dask", "--scheduler", "tcp://h:0"], "--scheduler"),
    "tune-dask-port-big": (
        [*T, "--backend", "dask", "--scheduler", "tcp://h:70000"],
        "--scheduler",
    ),
    "tune-dask-http": ([*T, "--backend", "dask", "--scheduler", "http://h:80"], "--scheduler"),
    "tune-dask-no-host": ([*T, "--backend", "dask", "--scheduler", "tcp://:8786"], "--scheduler"),
    "tune-dask-spaces": ([*T, "--backend", "dask", "--scheduler", "tcp://a b:1"], "--scheduler"),
    # ---- tune: where it writes -----------------------------------------------------
    "tune-out-devnull": ([*T, "--out", "/dev/null"], "--out"),
    "tune-out-file": ([*T, "--out", "{W}/afile"], "--out"),
    "tune-out-under-file": ([*T, "--out", "{W}/afile/sub"], "--out"),
    "tune-out-proc": ([*T, "--out", "/proc/linterp-out"], "--out"),
    "tune-out-long-name": ([*T, "--out", f"{{W}}/{LONG}"], "--out"),
    "tune-out-long-parent": ([*T, "--out", f"{{W}}/{LONG}/sub"], "--out"),
    "tune-out-unfinished-run": (["tune", "--p", "1", *G, "--out", "{W}/ckpt", *FAST], "--resume"),
    "tune-resume-other-config": (
        ["tune", "--p", "1", *G, "--out", "{W}/ckpt", *FAST, "--resume"],
        "cannot resume",
    ),
    "tune-resume-other-n": (
        ["tune", "--p", "1", *G, "--out", "{W}/ckpt", *FAST, "--resume", "--n", "5"],
        "n (checkpoint 4, now 5)",
    ),
    # ---- tune: the config file -------------------------------------------------------
    "config-missing": (["tune", "--p", "1", "--config", "{W}/configs/none.toml"], "none.toml"),
    "config-dir": (["tune", "--p", "1", "--config", "{W}/configs"], "configs"),
    "config-invalid-toml": (["tune", "--p", "1", "--config", "{W}/configs/bad.toml"], "bad.toml"),
    "config-binary": (["tune", "--p", "1", "--config", "{W}/configs/binary.toml"], "binary.toml"),
    "config-unknown-section": (["tune", "--p", "1", "--config", "{W}/configs/typo.toml"], "extra"),
    "config-wrong-type": (
        ["tune", "--p", "1", "--config", "{W}/configs/wrongtype.toml"],
        "tuning.n",
    ),
    "config-long-name": (["tune", "--p", "1", "--config", f"{{W}}/{LONG}.toml"], LONG[:20]),
    "config-dev-zero": (["tune", "--p", "1", "--config", "/dev/zero"], "/dev/zero"),
    "config-under-file": (["tune", "--p", "1", "--config", "{W}/afile/x.toml"], "x.toml"),
    # ---- tune: --set ---------------------------------------------------------------
    "set-no-equals": ([*T, "--set", "noeq"], "--set"),
    "set-no-key": ([*T, "--set", "=3"], "--set"),
    "set-unknown-key": _set("plant.wheels=4"),
    "set-unknown-section": _set("rocket.fuel=1"),
    "set-n-string": _set("tuning.n=abc"),
    "set-n-zero": _set("tuning.n=0"),
    "set-n-float": _set("tuning.n=2.5"),
    "set-n-huge": (
        [*T, "--quiet", "--set", "tuning.n=100000000000"],
        "n = 100000000000 needs about",
    ),
    "set-n-too-big": _set("tuning.n=10000000000000", "tuning.n"),
    "set-n-nan": _set("tuning.n=nan"),
    "set-seed-negative": _set("tuning.seed=-1"),
    "set-root-low-high": _set("tuning.root_low=1.5"),
    "set-root-high-zero": _set("tuning.root_high=0"),
    "set-root-low-over-high": (
        [*T, *FAST, "--set", "tuning.root_low=0.95", "--set", "tuning.root_high=0.9"],
        "0 < a < b < 1",
    ),
    "set-chunk-zero": _set("tuning.chunk_size=0"),
    "set-ts-zero": _set("simulation.Ts=0"),
    "set-ts-negative": _set("simulation.Ts=-0.1"),
    "set-ts-nan": _set("simulation.Ts=nan"),
    "set-ts-tiny": _set("simulation.Ts=1e-300", "duration"),
    "set-ts-inf": _set("simulation.Ts=inf"),
    "set-steps-zero": _set("simulation.n_steps=0"),
    "set-steps-huge": (
        [*T, "--n", "4", "--quiet", "--set", "simulation.n_steps=100000000000"],
        "simulation.n_steps",
    ),
    "set-steps-beyond-reference": (
        [*T, "--n", "4", "--quiet", "--set", "simulation.n_steps=601"],
        "simulation.n_steps",
    ),
    "set-divergence-zero": _set("simulation.divergence_distance=0"),
    "set-duration-huge": _set("trajectory.duration=1e12", "duration"),
    "set-duration-negative": _set("trajectory.duration=-1"),
    "set-duration-zero": _set("trajectory.duration=0"),
    "set-duration-nan": _set("trajectory.duration=nan"),
    "set-omega-huge": _set("trajectory.omega=1e308", "omega"),
    "set-omega-zero": _set("trajectory.omega=0"),
    "set-speed-huge": _set("trajectory.speed=1e308", "speed"),
    "set-amplitude-inf": _set("trajectory.amplitude=inf"),
    "set-kind": _set("trajectory.kind=spiral"),
    "set-key-of-other-kind": _set("trajectory.radius=2", "trajectory.radius"),
    "set-start-short": _set("trajectory.start=[1]"),
    "set-plant-kind": _set("plant.kind=tank"),
    "set-plant-parameters": _set("plant.parameters=foo"),
    "set-substeps-zero": _set("plant.substeps=0"),
    "set-substeps-huge": _set("plant.substeps=1000000000"),
    "set-u-max-negative": _set("plant.u_max=-1"),
    "set-saturate-word": _set("plant.saturate=maybe"),
    "set-pose-short": _set("initial.pose=[1,2]"),
    "set-pose-word": _set("initial.pose=x"),
    "set-pose-nan": _set("initial.pose=[nan,0,0]"),
    "set-speeds-inf": _set("initial.speeds=[inf,0]"),
    "set-v-law": _set("controller.v_law=x"),
    "set-controller-name": _set("controller.name=x", "x"),
    "set-theta-ref0": _set("controller.theta_ref0=x"),
    "set-start-time-negative": _set("cost.start_time=-1"),
    # ---- tune: CSV trajectories ------------------------------------------------------
    "csv-binary": _csv("binary.csv"),
    "csv-long-line": _csv("longline.csv"),
    "csv-nul": _csv("nul.csv"),
    "csv-empty": _csv("empty.csv"),
    "csv-header-only": _csv("header_only.csv"),
    "csv-no-header": _csv("no_header.csv"),
    "csv-nan": _csv("nan.csv"),
    "csv-words": _csv("words.csv"),
    "csv-backwards": _csv("backwards.csv"),
    "csv-spacing": _csv("spacing.csv"),
    "csv-missing": _csv("missing.csv"),
    "csv-huge-resample": _csv("huge_resample.csv"),
    # ---- simulate ------------------------------------------------------------------
    "sim-p-21": (["simulate", "--p", "21", "--roots", "0.9", *G], "--p"),
    "sim-p-negative": (["simulate", "--p", "-1", "--roots", "0.9", *G], "--p"),
    "sim-p-word": (["simulate", "--p", "a", "--roots", "0.9", *G], "--p"),
    "sim-roots-missing": (["simulate", "--p", "1", *G], "--roots"),
    "sim-roots-empty": (["simulate", "--p", "1", "--roots", "", *G], "--roots"),
    "sim-roots-words": (["simulate", "--p", "1", "--roots", "a,b", *G], "--roots"),
    "sim-roots-count": (["simulate", "--p", "1", "--roots", "0.9", *G], "--roots"),
    "sim-roots-above-1": (["simulate", "--p", "1", "--roots", "1.5,0.9", *G], "--roots"),
    "sim-roots-zero": (["simulate", "--p", "1", "--roots", "0,0.9", *G], "--roots"),
    "sim-roots-nan": (["simulate", "--p", "1", "--roots", "nan,0.9", *G], "--roots"),
    "sim-roots-inf": (["simulate", "--p", "1", "--roots", "inf,0.9", *G], "--roots"),
    "sim-out-suffix": ([*S, "--out", "{W}/run.txt"], "--out"),
    "sim-out-dir": ([*S, "--out", "{W}/empty"], "--out"),
    "sim-out-no-dir": ([*S, "--out", "{W}/nodir/run.csv"], "--out"),
    "sim-out-proc": ([*S, "--out", "/proc/linterp.csv"], "--out"),
    "sim-out-long": ([*S, "--out", f"{{W}}/{LONG}.csv"], "--out"),
    "sim-out-under-file": ([*S, "--out", "{W}/afile/run.csv"], "--out"),
    "sim-plot-suffix": ([*S, "--plot", "{W}/run.jpg"], "--plot"),
    "sim-plot-long": ([*S, "--plot", f"{{W}}/{LONG}.png"], "--plot"),
    "sim-plot-dir": ([*S, "--plot", "{W}/empty"], "--plot"),
    "sim-v-law": ([*S, "--v-law", "x"], "--v-law"),
    "sim-config-missing": (
        ["simulate", "--p", "1", "--roots", "0.9,0.9", "--config", "{W}/no.toml"],
        "no.toml",
    ),
    "sim-duration-huge": ([*S, "--set", "trajectory.duration=1e12"], "duration"),
    "sim-bad-set": ([*S, "--set", "plant.wheels=4"], "plant.wheels"),
    # ---- report: the directories -----------------------------------------------------
    "report-results-missing": ([*RP, "{W}/res/none"], "--results"),
    "report-results-file": ([*RP, "{W}/afile"], "--results"),
    "report-results-devnull": ([*RP, "/dev/null"], "--results"),
    "report-results-empty": ([*RP, "{W}/empty"], "--results"),
    "report-results-long": ([*RP, f"{{W}}/{LONG}"], "--results"),
    "report-out-file": (
        ["report", "--no-paper-law", "--results", "{W}/good", "--out", "{W}/afile"],
        "--out",
    ),
    "report-out-proc": (
        ["report", "--no-paper-law", "--results", "{W}/good", "--out", "/proc/rep"],
        "--out",
    ),
    "report-out-long": (
        ["report", "--no-paper-law", "--results", "{W}/good", "--out", f"{{W}}/{LONG}"],
        "--out",
    ),
    "report-paper-missing": (
        ["report", "--results", "{W}/res/no_paper", "--out", "{W}/rep"],
        "tune_li_paper_p1",
    ),
    # ---- report: files that are not what they claim ----------------------------------
    "lie-renamed": _lie("renamed_p2", "tune_li_lsq_p2.parquet"),
    "lie-meta-p": _lie("meta_p5", "p = 5"),
    "lie-meta-v-law": _lie("meta_paper", "tune_li_paper_p1"),
    "lie-meta-controller": _lie("meta_vfo", "tune_li_lsq_p1.parquet"),
    "lie-meta-n": _lie("meta_n_wrong", "n = 99"),
    "lie-meta-not-json": _lie("meta_not_json", "not JSON"),
    "lie-meta-list": _lie("meta_list", "list"),
    "lie-meta-empty": _lie("meta_empty", "metadata key"),
    "lie-meta-p-string": _lie("meta_p_string", "'p'"),
    "lie-meta-config-list": _lie("meta_config_list", "'config'"),
    "lie-no-meta": _lie("no_meta", "metadata"),
    "lie-no-cost": _lie("no_cost", "cost"),
    "lie-no-status": _lie("no_status", "status"),
    "lie-no-root": _lie("no_root", "r2"),
    "lie-no-gain": _lie("no_gain", "K1"),
    "lie-string-cost": _lie("string_cost", "cost"),
    "lie-zero-rows": _lie("zero_rows", "0 rows"),
    "lie-extra-root": _lie("extra_root", "root columns"),
    "lie-garbage": _lie("garbage", "tune_li_lsq_p1.parquet"),
    "lie-empty-file": _lie("empty_file", "tune_li_lsq_p1.parquet"),
    "lie-truncated": _lie("truncated", "tune_li_lsq_p1.parquet"),
    "lie-text": _lie("text", "tune_li_lsq_p1.parquet"),
    "lie-directory": _lie("dir_named_parquet", "tune_li_lsq_p1.parquet"),
    # ---- experiment ----------------------------------------------------------------
    "exp-name": (["experiment", "nope", "--out", "{W}/exp"], "experiment NAME"),
    "exp-controllers-unknown": ([*E, "--controllers", "C9"], "--controllers"),
    "exp-controllers-empty": ([*E, "--controllers", ""], "--controllers"),
    "exp-controllers-commas": ([*E, "--controllers", ",,"], "--controllers"),
    "exp-results-missing": ([*E, "--results", "{W}/res/none"], "--results"),
    "exp-results-file": ([*E, "--results", "{W}/afile"], "--results"),
    "exp-runs-zero": ([*E, "--runs", "0"], "--runs"),
    "exp-runs-word": ([*E, "--runs", "x"], "--runs"),
    "exp-plant": ([*E, "--plant", "tank"], "tank"),
    "exp-config-missing": ([*E, "--config", "{W}/no.toml"], "no.toml"),
    "exp-config-invalid": ([*E, "--config", "{W}/configs/bad.toml"], "bad.toml"),
    "exp-out-file": (["experiment", "square", "--out", "{W}/afile"], "--out"),
    "exp-out-devnull": (["experiment", "square", "--out", "/dev/null"], "--out"),
    "exp-bad-set": ([*E, "--set", "rocket.fuel=1"], "rocket.fuel"),
    # ---- calibrate -----------------------------------------------------------------
    "cal-rates-nan": ([*CAL, "--rates", "nan"], "--rates"),
    "cal-rates-empty": ([*CAL, "--rates", ""], "--rates"),
    "cal-rates-negative": ([*CAL, "--rates", "-1"], "--rates"),
    "cal-rates-huge": ([*CAL, "--rates", "1e4"], "--rates"),
    "cal-duration-zero": ([*CAL, "--duration", "0"], "--duration"),
    "cal-duration-nan": ([*CAL, "--duration", "nan"], "--duration"),
    "cal-duration-huge": ([*CAL, "--duration", "1e9"], "--duration"),
    "cal-duration-word": ([*CAL, "--duration", "x"], "--duration"),
    "cal-not-mujoco": ([*CAL, *G], "plant.kind"),
    "cal-config-missing": ([*CAL, "--config", "{W}/no.toml"], "no.toml"),
    # ---- export -------------------------------------------------------------------
    "export-from-missing": ([*X, "--from", "{W}/res/none.parquet"], "none.parquet"),
    "export-from-garbage": (
        [*X, "--from", "{W}/res/garbage/tune_li_lsq_p1.parquet"],
        "tune_li_lsq_p1.parquet",
    ),
    "export-from-no-cost": ([*X, "--from", "{W}/res/no_cost/tune_li_lsq_p1.parquet"], "cost"),
    "export-lang": ([*X, "--from", "{W}/good/tune_li_lsq_p1.parquet", "--lang", "cobol"], "lang"),
    "export-sim": ([*X, "--from", "{W}/good/tune_li_lsq_p1.parquet", "--sim", "99"], "sim"),
    "export-precision": (
        [*X, "--from", "{W}/good/tune_li_lsq_p1.parquet", "--precision", "half"],
        "precision",
    ),
    "export-limits": (
        [*X, "--from", "{W}/good/tune_li_lsq_p1.parquet", "--limits", "x"],
        "--limits",
    ),
    "export-out-file": (
        ["export", "--from", "{W}/good/tune_li_lsq_p1.parquet", "--out", "{W}/afile"],
        "--out",
    ),
    # ---- validate -----------------------------------------------------------------
    "validate-gains-missing": ([*VG, "{W}/res/none.parquet"], "none.parquet"),
    "validate-gains-garbage": (
        [*VG, "{W}/res/garbage/tune_li_lsq_p1.parquet"],
        "tune_li_lsq_p1.parquet",
    ),  # fmt: skip
    "validate-gains-dir": ([*VG, "{W}/good"], "good"),
    "validate-gains-no-cost": ([*VG, "{W}/res/no_cost/tune_li_lsq_p1.parquet"], "cost"),
    "validate-gains-no-root": ([*VG, "{W}/res/no_root/tune_li_lsq_p1.parquet"], "r2"),
    "validate-gains-no-gain": ([*VG, "{W}/res/no_gain/tune_li_lsq_p1.parquet"], "K1"),
    "validate-gains-string-cost": ([*VG, "{W}/res/string_cost/tune_li_lsq_p1.parquet"], "cost"),
    "validate-gains-zero-rows": (
        [*VG, "{W}/res/zero_rows/tune_li_lsq_p1.parquet"],
        "tune_li_lsq_p1.parquet",
    ),  # fmt: skip
    "validate-gains-meta-empty": (
        [*VG, "{W}/res/meta_empty/tune_li_lsq_p1.parquet"],
        "tune_li_lsq_p1.parquet",
    ),  # fmt: skip
    "validate-sim-99": ([*V, "--sim", "99"], "--sim"),
    "validate-sim-negative": ([*V, "--sim", "-1"], "--sim"),
    "validate-sim-word": ([*V, "--sim", "first"], "--sim"),
    "validate-sim-and-best": ([*V, "--sim", "0", "--best"], "--sim"),
    "validate-set-unknown": ([*VG0, "--scenario-set", "bogus"], "bogus"),
    "validate-set-bad-toml": ([*VG0, "--scenario-set", "{W}/configs/bad.toml"], "bad.toml"),
    "validate-set-missing-file": ([*VG0, "--scenario-set", "{W}/no.toml"], "no.toml"),
    "validate-set-absent": (VG0, "--scenario-set"),
    "validate-n-zero": ([*V, "--n-scenarios", "0"], "--n-scenarios"),
    "validate-n-word": ([*V, "--n-scenarios", "many"], "--n-scenarios"),
    "validate-n-huge": ([*V, "--n-scenarios", "1000000000000"], "--n-scenarios"),
    "validate-seed-negative": ([*V, "--seed", "-1"], "--seed"),
    "validate-cost-unknown": ([*V, "--cost", "fastest"], "--cost"),
    "validate-reach-nan": ([*V, "--reach-distance", "nan"], "--reach-distance"),
    "validate-reach-negative": ([*V, "--reach-distance", "-0.05"], "--reach-distance"),
    "validate-threshold-nan": ([*V, "--threshold", "nan"], "--threshold"),
    "validate-threshold-word": ([*V, "--threshold", "low"], "--threshold"),
    "validate-confidence-1": ([*V, "--confidence", "1"], "--confidence"),
    "validate-confidence-word": ([*V, "--confidence", "sure"], "--confidence"),
    "validate-label-long": ([*V, "--label", LONG], "--label"),
    "robust-n-scenarios-huge": (
        [*R, *FAST, "--n-scenarios", "1000000000000"],
        "--n-scenarios",
    ),
    # ---- one command per workflow: an option of another workflow cannot be given -------
    "tune-antiwindup": (
        [*T, *FAST, "--antiwindup", "conditional", "--objective", "cvar:1.5"],
        "--antiwindup",
    ),
    "tune-objective": ([*T, *FAST, "--objective", "cvar:1.5"], "--objective"),
    "tune-reach-distance": ([*T, *FAST, "--reach-distance", "-3"], "--reach-distance"),
    "tune-scenario-set": ([*T, *FAST, "--scenario-set", "nominal"], "--scenario-set"),
    "tune-method": ([*T, *FAST, "--method", "cmaes"], "--method"),
    "tune-budget": ([*T, *FAST, "--budget", "4"], "--budget"),
    "tune-complex-pair": ([*T, *FAST, "--complex-pair"], "--complex-pair"),
    "search-resume": (["search", "--p", "1", *G, "--out", "{W}/new", "--resume"], "--resume"),
    "search-scenario-set": (
        ["search", "--p", "1", *G, "--out", "{W}/new", "--scenario-set", "nominal"],
        "--scenario-set",
    ),
    "search-dask": (
        ["search", "--p", "1", *G, "--out", "{W}/new", "--backend", "dask"],
        "--backend",
    ),
    "robust-set-missing": (["robust", "--p", "1", *G, "--out", "{W}/new"], "--scenario-set"),
    "robust-resume": ([*R, "--resume"], "--resume"),
    "robust-scheduler": ([*R, "--scheduler", "tcp://127.0.0.1:1"], "--scheduler"),
    "robust-reach-negative": ([*R, "--reach-distance", "-3"], "--reach-distance"),
    "robust-objective-bad": ([*R, "--objective", "cvar:1.5"], "--objective"),
    "validate-out-file": ([*VG0, "--scenario-set", "nominal", "--out", "{W}/afile"], "--out"),
    # ---- one reader for every kind of table (issue 21, item 1) -----------------------
    "kinds-export-renamed-no-gain": ([*X, "--from", f"{K}/no_K1.parquet"], "K1"),
    "kinds-export-renamed-no-cost": ([*X, "--from", f"{K}/no_cost.parquet"], "cost"),
    "kinds-export-renamed-no-sim": ([*X, "--from", f"{K}/no_sim.parquet"], "sim"),
    "kinds-compare-renamed-no-cost": (["compare", GOOD, f"{K}/no_cost.parquet"], "cost"),
    "kinds-simulate-renamed-no-cost": ([*SG, f"{K}/no_cost.parquet"], "cost"),
    "kinds-validate-renamed-no-cost": ([*VG1, f"{K}/no_cost.parquet"], "cost"),
    "kinds-compare-zero-rows": (["compare", GOOD, f"{K}/zero.parquet"], "0 rows"),
    "kinds-simulate-zero-rows": ([*SG, f"{K}/zero.parquet"], "0 rows"),
    "kinds-plot-zero-rows": (["plot", f"{K}/zero.parquet", "--out", "{W}/z.png"], "0 rows"),
    "kinds-export-matrix": ([*X, "--from", MATRIX], "cost matrix"),
    "kinds-compare-matrix": (["compare", GOOD, MATRIX], "cost matrix"),
    "kinds-simulate-matrix": ([*SG, MATRIX], "cost matrix"),
    "kinds-simulate-history": ([*SG, HISTORY], "search history"),
    "kinds-validate-matrix": ([*VG1, MATRIX], "cost matrix"),
    "kinds-export-config-empty": ([*X, "--from", f"{K}/config_empty.parquet"], "config"),
    "kinds-export-ts-fast": ([*X, "--from", f"{K}/ts_fast.parquet"], "simulation.Ts"),
    "kinds-simulate-draw-columns": ([*SG, f"{K}/draws_zz.parquet"], "draw_columns"),
    "kinds-compare-directory": (["compare", GOOD, "{W}/good"], "directory"),
    "kinds-simulate-directory": ([*SG, "{W}/good"], "directory"),
    "kinds-export-directory": ([*X, "--from", "{W}/good"], "directory"),
    "kinds-report-nan-cost": ([*RP, "{W}/res/k_nan_cost"], "NaN"),
    "kinds-report-negative-cost": ([*RP, "{W}/res/k_neg_cost"], "negative"),
    "kinds-report-nan-gain": ([*RP, "{W}/res/k_nan_gain"], "K1"),
    "kinds-report-duplicated-sims": ([*RP, "{W}/res/k_dup_sims"], "more than once"),
    "kinds-report-diverged-finite": ([*RP, "{W}/res/k_diverged_finite"], "diverged"),
    "kinds-compare-nan-cost": (["compare", GOOD, f"{K}/nan_cost.parquet"], "NaN"),
    "kinds-simulate-sim-not-a-row": ([*SG, f"{K}/sims_10.parquet", "--sim", "1"], "10..13"),
    "kinds-simulate-gains-and-p": ([*SG, GOOD, "--p", "2"], "--p"),
    "kinds-simulate-gains-and-roots": ([*SG, GOOD, "--roots", "0.9,0.9"], "--roots"),
    "kinds-report-robust-json-not-json": ([*RP, "{W}/res/robust_not_json"], "validate_x.json"),
    "kinds-report-robust-json-alone": ([*RP, "{W}/res/robust_no_parquet"], "validate_x.parquet"),
    "kinds-report-robust-no-mean": ([*RP, "{W}/res/robust_no_mean"], "mean"),
    # ---- export: wrong answers accepted with exit 0 (item 9), data lost (item 7) --------
    "export-nan-root": ([*X, "--from", f"{K}/nan_root.parquet", "--lang", "json"], "r1"),
    "export-negative-cost": ([*X, "--from", f"{K}/neg_cost.parquet", "--lang", "json"], "neg"),
    "export-duplicated-sims": ([*X, "--from", f"{K}/dup_sims.parquet"], "more than once"),
    "export-sim-nan-cost": ([*X, "--from", f"{K}/nan_cost.parquet", "--sim", "0"], "NaN"),
    "export-gains-not-of-roots": ([*X, "--from", f"{K}/gains_lie.parquet"], "roots give"),
    "simulate-gains-not-of-roots": ([*SG, f"{K}/gains_lie.parquet"], "roots give"),
    "export-precision-json": (
        [*X, "--from", GOOD, "--lang", "json", "--precision", "float"],
        "--precision",
    ),
    "export-node-name-bad": (
        [*X, "--from", GOOD, "--lang", "yaml", "--node-name", "/ns//node"],
        "--node-name",
    ),
    "export-node-name-not-yaml": ([*X, "--from", GOOD, "--node-name", "n"], "--node-name"),
    "export-lang-flag": ([*X, "--from", GOOD, "--lang", "rust"], "--lang"),
    "export-out-not-empty": (
        ["export", "--from", GOOD, "--out", "{W}/userdir", "--lang", "json"],
        "--overwrite",
    ),
    "robust-max-saturated-share-nan": (
        [*R, *FAST, "--max-saturated-share", "nan"],
        "--max-saturated-share",
    ),
    "robust-max-saturated-share-negative": (
        [*R, *FAST, "--max-saturated-share", "-1"],
        "--max-saturated-share",
    ),
    # ---- plot of a bad run (item 2) ----------------------------------------------------
    **{
        f"plot-{name.replace('.', '-')}": (
            ["plot", f"{{W}}/plot/{name}", "--out", "{W}/p.png"],
            frag,
        )
        for name, frag in [
            ("empty.csv", "empty.csv"),
            ("header.csv", "0 samples"),
            ("one.csv", "1 samples"),
            ("binary.csv", "binary.csv"),
            ("nul.csv", "nul.csv"),
            ("nan.csv", "'x'"),
            ("garbage.parquet", "garbage.parquet"),
            ("not_json.parquet", "not JSON"),
            ("list.parquet", "list"),
            ("soon.parquet", "diverged_at"),
        ]
    },
    "plot-overwrites-its-input": (["plot", "{W}/plot/run.png"], "the run itself"),
    "plot-directory": (["plot", "{W}/plot"], "is a directory"),
    # ---- refusals that leave files (item 5), seeds (item 4), names (items 3, 11) ------
    "exp-gains-robust-out-file": (
        [
            "experiment",
            "square",
            "--gains",
            "robust",
            "--results",
            "{W}/rres",
            "--out",
            "{W}/afile",
        ],
        "--out",
    ),
    "tune-seed-2-63": ([*T, *FAST, "--seed", str(2**63)], "--seed"),
    "robust-seed-2-63": ([*R, *FAST, "--seed", str(2**63)], "--seed"),
    "validate-label-control": ([*V, "--label", "a\x1b[31mb"], "--label"),
    "validate-set-name-slash": ([*VG0, "--scenario-set", "{W}/configs/set_slash.toml"], "set.name"),
    "validate-set-name-long": ([*VG0, "--scenario-set", "{W}/configs/set_long.toml"], "set.name"),
    "validate-set-name-control": (
        [*VG0, "--scenario-set", "{W}/configs/set_control.toml"],
        "set.name",
    ),
    "validate-set-binary": ([*VG0, "--scenario-set", "{W}/configs/set_binary.toml"], "UTF-8"),
    "validate-set-params-nested": (
        [*VG0, "--scenario-set", "{W}/configs/set_params_nested.toml"],
        "plant.parameters",
    ),
    "validate-set-speeds-bools": (
        [*VG0, "--scenario-set", "{W}/configs/set_speeds_bools.toml"],
        "initial.speeds",
    ),
    # a set's CSVs are read when the set loads: before --out exists, and never unbounded
    "validate-set-csv-dev-zero": (
        [*VG0, "--scenario-set", "{W}/configs/set_csv_zero.toml", "--out", "{W}/vz"],
        "not a regular file",
    ),
    "validate-set-csv-missing": (
        [*VG0, "--scenario-set", "{W}/configs/set_csv_missing.toml", "--out", "{W}/vm"],
        "does not exist",
    ),
    "robust-set-csv-dir": (
        [*R[:-1], "{W}/configs/set_csv_dir.toml", *FAST, "--n-scenarios", "2"],
        "is a directory",
    ),
    "robust-set-name-slash": (
        [*R[:-1], "{W}/configs/set_slash.toml", *FAST, "--n-scenarios", "2"],
        "set.name",
    ),
    # ---- benchmark ------------------------------------------------------------------
    "benchmark-budget-zero": ([*B, "--budget", "0"], "--budget"),
    "benchmark-controllers-unknown": ([*B, "--controllers", "foo"], "--controllers"),
    "benchmark-controllers-empty-item": ([*B, "--controllers", "vfo,,li-p1"], "--controllers"),
    "benchmark-li-p0-antiwindup": ([*B, "--controllers", "li-p0-conditional"], "--controllers"),
    "benchmark-li-bad-antiwindup": ([*B, "--controllers", "li-p1-sometimes"], "--antiwindup"),
    "benchmark-test-set-missing": ([*B[:4], "{W}/nope.toml", *B[5:]], "--test-set"),
    "benchmark-test-set-empty-item": ([*B[:4], "nominal,,offset", *B[5:]], "--test-set"),
    "benchmark-train-set-missing": ([*B[:2], "nosuch", *B[3:]], "--train-set"),
    "benchmark-physics": ([*B, "--physics", "gazebo"], "--physics"),
    "benchmark-physics-option-without-physics": (
        [*B, "--physics-option", "timestep=0.005"],
        "--physics-option",
    ),
    "benchmark-plugin-missing": ([*B, "--plugin", "{W}/nope.py"], "--plugin"),
    "benchmark-backend-dask": ([*B, "--backend", "dask"], "--backend"),
    "benchmark-out-is-a-file": ([*B[:-1], "{W}/configs/good.toml"], "--out"),
    "benchmark-out-not-a-benchmark": ([*B[:-1], "{W}/rob"], "holds no benchmark"),
    # ---- cluster-demo and the app --------------------------------------------------
    "cluster-workers-zero": (["cluster-demo", "--workers", "0"], "--workers"),
    "cluster-workers-word": (["cluster-demo", "--workers", "x"], "--workers"),
    "cluster-port-negative": (["cluster-demo", "--port", "-1"], "--port"),
    "cluster-port-big": (["cluster-demo", "--port", "70000"], "--port"),
    "unknown-command": (["frobnicate"], "frobnicate"),
}


def test_catalogue_is_large():
    assert len(CASES) >= 120


@pytest.mark.parametrize("name", sorted(CASES))
def test_hostile_input(world, name, monkeypatch):
    args, fragment = CASES[name]
    argv = [str(a).replace("{W}", str(world)) for a in args]
    monkeypatch.chdir(world / "cwd")  # default outputs (results/ …) would land here
    before = _tree_checksum(world)
    res = runner.invoke(app, argv)
    after = _tree_checksum(world)
    err = res.stderr.strip()
    assert res.exit_code == 2, (res.exit_code, err, res.exception)
    assert isinstance(res.exception, SystemExit) or res.exception is None, res.exception
    assert len(err.splitlines()) == 1 and err.startswith("error: "), err
    assert "Traceback" not in res.output
    assert fragment.replace("{W}", str(world)) in err, err
    assert before == after, "the output tree changed"
