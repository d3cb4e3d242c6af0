"""Measure the exported C step (docs/export.md): ns per call, object sizes, operation
counts and a Cortex-M4 cross-compile of the float build.

    PYTHONPATH=src python scripts/export_measure.py [--runs 5] [--out export_measure.json]

Exports the committed results/tune_li_lsq_p2.parquet (and the VFO / Kanayama tables of
`make baselines`) to a
temporary directory, builds each with the Makefile's flags, runs bench.c ``--runs``
times (each run is itself the median of 9 timings of ~2e6 calls) and reports the
median over runs. The arm-none-eabi-gcc part is skipped when that compiler is absent.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import statistics
import subprocess
import tempfile
from pathlib import Path

from linterp.export import export_controller
from linterp.export.native import C_FLAGS, find_compiler
from linterp.export.opcount import operation_count

ROOT = Path(__file__).resolve().parents[1]
TABLES = {
    "li p=2 lsq": ROOT / "results" / "tune_li_lsq_p2.parquet",
    "li p=2 paper": ROOT / "results" / "tune_li_paper_p2.parquet",
    "vfo": ROOT / "results" / "tune_vfo_p0.parquet",
    "kanayama": ROOT / "results" / "tune_kanayama_p0.parquet",
}
M4 = ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16", "-O2"]


def _size(tool: str, obj: Path) -> dict:
    out = subprocess.run([tool, str(obj)], capture_output=True, text=True, check=True).stdout
    text, data, bss = (int(v) for v in out.splitlines()[1].split()[:3])
    return {"text": text, "data": data, "bss": bss}


def _bench(d: Path, runs: int) -> dict:
    subprocess.run(["make", "-s", "bench"], cwd=d, check=True, capture_output=True)
    ns = []
    for _ in range(runs):
        out = subprocess.run(["./bench"], cwd=d, capture_output=True, text=True, check=True).stdout
        ns.append(float(re.search(r"([0-9.]+) ns per step", out).group(1)))
    return {"ns_median": statistics.median(ns), "ns_runs": ns}


def _m4(d: Path, stem: str) -> dict | None:
    cc = shutil.which("arm-none-eabi-gcc")
    if cc is None:
        return None
    obj = d / f"{stem}.m4.o"
    cmd = [cc, *M4, *[f for f in C_FLAGS if f != "-O2"], "-c", "-o", str(obj), str(d / f"{stem}.c")]
    subprocess.run(cmd, check=True, capture_output=True)
    nm = subprocess.run(["arm-none-eabi-nm", "-u", str(obj)], capture_output=True, text=True)
    undefined = sorted(line.split()[-1] for line in nm.stdout.splitlines() if line.strip())
    return {"size": _size("arm-none-eabi-size", obj), "undefined": undefined}


def measure(name: str, table: Path, precision: str, runs: int, tmp: Path) -> dict:
    d = tmp / f"{name.replace(' ', '_').replace('=', '')}_{precision}"
    res = export_controller(table, out_dir=d, precision=precision)
    stem = res.spec.stem
    subprocess.run(["make", "-s", f"{stem}.o"], cwd=d, check=True, capture_output=True)
    out = {
        "table": str(table.relative_to(ROOT)),
        "sim": res.spec.sim,
        "precision": precision,
        "ops": operation_count((d / f"{stem}.c").read_text(), f"{res.spec.prefix}_step"),
        "size": _size("size", d / f"{stem}.o"),
        **_bench(d, runs),
    }
    m4 = _m4(d, stem)
    if m4 is not None:
        out["cortex_m4"] = m4
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    if find_compiler() is None:
        raise SystemExit("no C compiler")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, table in TABLES.items():
            for precision in ("double", "float"):
                r = measure(name, table, precision, args.runs, Path(tmp))
                rows.append({"name": name, **r})
                m4 = r.get("cortex_m4", {}).get("size", {})
                print(
                    f"{name:13s} {precision:6s} {r['ns_median']:6.1f} ns  x86-64 text "
                    f"{r['size']['text']} data {r['size']['data']}  M4 text {m4.get('text')} "
                    f"data {m4.get('data')}  ops {r['ops']}"
                )
                if "cortex_m4" in r:
                    print(f"{'':21s}M4 undefined symbols: {', '.join(r['cortex_m4']['undefined'])}")
    if args.out:
        args.out.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
