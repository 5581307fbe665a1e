#!/bin/bash
# The five cells the lateral term's saturation rescued (../2026-12-17b/), run with and without a cost parameter:
#   [EVAL=gated_sat.py CALM=none] bash sat_cells.sh OUTDIR [TERM.PARAM=VALUE]
out=$1; cp=$2; eval_py=${EVAL:-../../../scripts/evaluate.py}  # EVAL=gated_sat.py: the probe
run() {  # prior, tasks, pushes
  python "$eval_py" --suite full --priors "$1" --tasks $2 --pushes "$3" ${cp:+--cost-param $cp} \
    --out "$out/$1_${2// /_}_${3// /_}" 2>&1 | grep "^| $1\|wall"
}
run fastsac lane_change_+0.30 "left 40 N s @ phase 0.50"
run fastsac lane_change_-0.30 "forward 40 N s @ phase 0.50"
run ppo "lane_change_-0.50 lane_change_-0.30" "forward 40 N s @ phase 0.00"
run ppo lane_change_+0.50 "forward 40 N s @ phase 0.50"
