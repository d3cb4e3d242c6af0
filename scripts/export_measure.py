"""Measure the exported C step (docs/export.md): ns per call, object sizes, the <math.h>
calls of one regular step and a Cortex-M4 cross-compile of the float build.

    PYTHONPATH=src python scripts/export_measure.py [--runs 5] [--out export_measure.json]

Exports the committed results/tune_li_lsq_p2.parquet (and the VFO / Kanayama tables of
`make baselines`) to a
temporary directory, builds each with the Makefile's flags, runs bench.c ``--runs``
times (each run is itself the median of 9 timings of ~2e6 calls) and reports the
median over runs. The calls are counted on row 5 of golden.csv (a regular step): the
step is compiled at -O0 without builtins, with GNU ld wrapping every <math.h> function it
may call. The arm-none-eabi-gcc part is skipped when that compiler is absent.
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
from linterp.export.c import COPIED, build_flags
from linterp.export.native import C_FLAGS, find_compiler

ROOT = Path(__file__).resolve().parents[1]
TABLES = {
    "li p=2 lsq": ROOT / "results" / "tune_li_lsq_p2.parquet",
    "li p=2 paper": ROOT / "results" / "tune_li_paper_p2.parquet",
    "vfo": ROOT / "results" / "tune_vfo_p0.parquet",
    "kanayama": ROOT / "results" / "tune_kanayama_p0.parquet",
}
M4 = ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16", "-O2"]
MATH = ("sin", "cos", "atan2", "hypot", "sqrt", "rint", "fabs")
# one step of golden.csv's row ROW from its recorded state, with test_golden.c's glue
COUNTER = """\
#define main golden_main
#include "test_golden.c"
#undef main

static long calls[{n}];
{wrappers}
int main(void)
{{
    FILE *f = fopen("golden.csv", "r");
    char line[4096];
    int pos[NCOL], i;
    double v[NCOL];
    ctrl_state s;
    lt_real V, W;
    if (f == NULL || fgets(line, sizeof line, f) == NULL || find_columns(line, pos) != 0)
        return 2;
    for (i = 0; i <= {row}; ++i)
        if (fgets(line, sizeof line, f) == NULL || read_row(line, pos, v) != 0)
            return 2;
    fclose(f);
    ctrl_set(&s, v);
    for (i = 0; i < {n}; ++i)
        calls[i] = 0;
    ctrl_step(&s, v, &V, &W);
    printf("{fmt}\\n", {args});
    return 0;
}}
"""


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


def _wrapper(i: int, name: str, precision: str) -> str:
    real = "double" if precision == "double" else "float"
    fn = name if precision == "double" else name + "f"
    params = f"{real} a, {real} b" if name in ("atan2", "hypot") else f"{real} a"
    args = "a, b" if name in ("atan2", "hypot") else "a"
    return (
        f"{real} __real_{fn}({params});\n{real} __wrap_{fn}({params});\n"
        f"{real} __wrap_{fn}({params}) {{ ++calls[{i}]; return __real_{fn}({args}); }}\n"
    )


def _calls(d: Path, spec, precision: str, row: int = 5) -> dict:
    """<math.h> calls of one regular step (golden row ``row``), counted by the linker."""
    src = COUNTER.format(
        n=len(MATH), row=row, fmt=" ".join(f"{f}=%ld" for f in MATH),
        wrappers="".join(_wrapper(i, f, precision) for i, f in enumerate(MATH)),
        args=", ".join(f"calls[{i}]" for i in range(len(MATH))),
    )  # fmt: skip
    (d / "count.c").write_text(src)
    suffix = "" if precision == "double" else "f"
    wrap = ",".join(f"--wrap={f}{suffix}" for f in MATH)
    cmd = [find_compiler(), "-std=c99", "-O0", "-fno-builtin", *build_flags(spec, precision),
           "-o", str(d / "count"), str(d / "count.c"), str(d / COPIED[spec.kind][-1]), "-lm",
           f"-Wl,{wrap}"]  # fmt: skip
    subprocess.run(cmd, cwd=d, check=True, capture_output=True)
    out = subprocess.run(["./count"], cwd=d, capture_output=True, text=True, check=True).stdout
    return {k: int(v) for k, v in re.findall(r"(\w+)=(\d+)", out)}


def _m4(d: Path, spec, precision: str) -> dict | None:
    cc = shutil.which("arm-none-eabi-gcc")
    if cc is None:
        return None
    source = COPIED[spec.kind][-1]
    obj = d / f"{source[:-2]}.m4.o"
    flags = [*M4, *[f for f in C_FLAGS if f != "-O2"], *build_flags(spec, precision)]
    subprocess.run([cc, *flags, "-c", "-o", str(obj), str(d / source)], check=True,
                   capture_output=True)  # fmt: skip
    nm = subprocess.run(["arm-none-eabi-nm", "-u", str(obj)], capture_output=True, text=True)
    undefined = sorted(line.split()[-1] for line in nm.stdout.splitlines() if line.strip())
    return {"size": _size("arm-none-eabi-size", obj), "undefined": undefined}


def measure(name: str, table: Path, precision: str, runs: int, tmp: Path) -> dict:
    d = tmp / f"{name.replace(' ', '_').replace('=', '')}_{precision}"
    res = export_controller(table, out_dir=d, precision=precision)
    obj = COPIED[res.spec.kind][-1][:-2] + ".o"
    subprocess.run(["make", "-s", obj], cwd=d, check=True, capture_output=True)
    out = {
        "table": str(table.relative_to(ROOT)),
        "sim": res.spec.sim,
        "precision": precision,
        "calls": _calls(d, res.spec, precision),
        "size": _size("size", d / obj),
        **_bench(d, runs),
    }
    m4 = _m4(d, res.spec, precision)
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
                    f"data {m4.get('data')}  calls {r['calls']}"
                )
                if "cortex_m4" in r:
                    print(f"{'':21s}M4 undefined symbols: {', '.join(r['cortex_m4']['undefined'])}")
    if args.out:
        args.out.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
