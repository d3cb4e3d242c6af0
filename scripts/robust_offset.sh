#!/bin/bash
# robust tuning on the 'offset' set (n = 1000 x S = 32 per controller) and held-out
# validation of those gains on 1000 fresh 'offset' scenarios
cd "$(dirname "$0")/.."
export PYTHONPATH=$PWD/src
PY=${PYTHON:-python}  # the interpreter of the venv in the README
OUT=results/robust/offset
t() { $PY -m linterp robust --scenario-set offset --n 1000 --n-scenarios 32 --objective cvar:0.9 --out $OUT --jobs 2 --overwrite "$@"; }
t --p 0,1,2
t --p 0 --controller vfo
t --p 0 --controller kanayama
t --p 1,2 --antiwindup conditional
v() { $PY -m linterp validate --scenario-set offset --n-scenarios 1000 --seed 0 --out $OUT "$@"; }
for s in li_p0 li_p1 li_p2 vfo_p0 kanayama_p0 li_p1_conditional li_p2_conditional; do
  v --gains $OUT/tune_offset_${s}_candidates.parquet --label offset_$s
done
