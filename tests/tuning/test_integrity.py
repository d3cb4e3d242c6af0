"""Checkpoint integrity: a part whose values were altered is caught by its checksum."""

from __future__ import annotations

import pyarrow as pa
import pyarrow.parquet as pq
from helpers import TABLE1
from typer.testing import CliRunner

from linterp.cli import app
from linterp.io.checkpoints import Checkpoint, CheckpointRequest, content_hash
from linterp.scenario.config import load_config
from linterp.tuning.montecarlo import run_tune
from linterp.tuning.spec import resolve_run

runner = CliRunner()
ARGS = ["--p", "1", "--n", "4", "--chunk-size", "2", "--quiet", "--config", str(TABLE1)]
ARGS += ["--set", "simulation.n_steps=20"]


def _interrupted_run(out):
    """An interrupted run's checkpoint: both parts written, no table yet."""
    spec = resolve_run(
        load_config(TABLE1, ["simulation.n_steps=20"]), 1, n=4, chunk_size=2, backend="sequential"
    )
    run_tune(spec, checkpoint=CheckpointRequest(out / "tune_li_lsq_p1"))
    return out / "tune_li_lsq_p1"


def _alter_cost(part):
    """Change one cost value, keeping the metadata (config hash, bounds, roots) intact."""
    tab = pq.read_table(part)
    i = tab.column_names.index("cost")
    cost = tab.column("cost").to_numpy().copy()
    cost[0] *= 1.0000001
    pq.write_table(
        tab.set_column(i, "cost", pa.array(cost)).replace_schema_metadata(tab.schema.metadata), part
    )


def test_the_checksum_covers_every_value():
    tab = pa.table({"sim": [0, 1], "cost": [1.0, 2.0]})
    assert content_hash(tab) == content_hash(pa.table({"sim": [0, 1], "cost": [1.0, 2.0]}))
    assert content_hash(tab) != content_hash(pa.table({"sim": [0, 1], "cost": [1.0, 2.5]}))
    assert content_hash(tab) != content_hash(pa.table({"sim": [0, 1], "iae": [1.0, 2.0]}))


def test_an_altered_part_is_rejected_and_recomputed(tmp_path):
    whole = runner.invoke(app, ["tune", *ARGS, "--out", str(tmp_path / "whole")])
    assert whole.exit_code == 0, whole.output
    out = tmp_path / "o"
    ck_dir = _interrupted_run(out)
    ck = Checkpoint(ck_dir, __import__("json").loads((ck_dir / "manifest.json").read_text()))
    assert ck.verify_part(1) is None  # whole, as written
    _alter_cost(ck_dir / "part-00001.parquet")
    assert "checksum" in ck.verify_part(1)
    res = runner.invoke(app, ["tune", *ARGS, "--out", str(out), "--resume"])
    assert res.exit_code == 0, res.output
    assert "chunk 1 in" in res.stderr and "content checksum differs" in res.stderr
    assert "1 of 2 chunks verified and kept" in res.stderr
    a = pq.read_table(out / "tune_li_lsq_p1.parquet")
    b = pq.read_table(tmp_path / "whole" / "tune_li_lsq_p1.parquet")
    assert a.drop(["sim"]).equals(b.drop(["sim"])) and a.column("sim").equals(b.column("sim"))


def test_a_part_without_a_checksum_is_recomputed(tmp_path):
    import json

    ck_dir = _interrupted_run(tmp_path / "o")
    part = ck_dir / "part-00000.parquet"
    tab = pq.read_table(part)
    meta = dict(tab.schema.metadata)
    inner = json.loads(meta[b"linterp_checkpoint"])
    del inner["sha256"]
    meta[b"linterp_checkpoint"] = json.dumps(inner).encode()
    pq.write_table(tab.replace_schema_metadata(meta), part)
    ck = Checkpoint(ck_dir, json.loads((ck_dir / "manifest.json").read_text()))
    assert "checksum" in ck.verify_part(0)
