#!/bin/bash
# robust tuning on the robust set: n = 1000 candidates x S = 32 scenarios per p
cd "$(dirname "$0")/.."
export PYTHONPATH=$PWD/src
PY=${PYTHON:-python}  # the interpreter of the venv in the README
run() { /usr/bin/time -f "TIME $* :: wall %e s, peak RSS %M KB" $PY -m linterp robust --scenario-set robust --n 1000 --n-scenarios 32 --objective cvar:0.9 --out results/robust --jobs 2 --overwrite "$@"; }
for p in 0 1 2; do run --p $p; done
run --p 0 --controller vfo
run --p 0 --controller kanayama
for aw in conditional backcalc:0.3; do for p in 1 2; do run --p $p --antiwindup $aw; done; done
echo DONE
