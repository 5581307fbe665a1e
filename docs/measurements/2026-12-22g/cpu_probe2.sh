#!/bin/bash
# CPU (run from this folder): rate_after_push with the penalty saturated (rate_saturation_probe.py), the cells of
# cpu_probe.sh.
RAP="--cost-param heading.max_rate=0.5 heading.rate_after_push=true"
for sat in ${SATS:-0.25}; do
  for cell in "fs_mid|fastsac|straight_walk lane_change_-0.30|forward 40 N s @ phase 0.50" \
              "ppo_l03|ppo|lane_change_+0.30|forward 40 N s @ phase 0.25"; do
    IFS='|' read -r name prior tasks push <<< "$cell"
    # shellcheck disable=SC2086
    RATE_SAT=$sat python rate_saturation_probe.py ../../../scripts/evaluate.py --suite full --phases 8 --engine batched \
      --workers 1 --priors "$prior" --tasks $tasks --pushes "$push" $RAP --out "cpu/${name}_rap_sat$sat" \
      > "cpu/${name}_rap_sat$sat.log" 2>&1
    echo "$name rap sat $sat: $(tail -2 "cpu/${name}_rap_sat$sat.log" | head -1)"
  done
done
