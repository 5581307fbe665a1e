#!/bin/bash
# CPU (run from this folder): the heading term's yaw-rate penalty after a push, on the cells it helped (PPO's lane
# +0.3 m pushed from behind at phase 0.25) and hurt (FastSAC's walks pushed from behind at mid-stride), 5 seeds:
# the defaults, rate_after_push, and rate_after_push acting only once the gate closed (after_gate_probe.py).
RAP="--cost-param heading.max_rate=0.5 heading.rate_after_push=true"
mkdir -p cpu
for cell in "fs_mid|fastsac|straight_walk lane_change_-0.30|forward 40 N s @ phase 0.50" \
            "ppo_l03|ppo|lane_change_+0.30|forward 40 N s @ phase 0.25"; do
  IFS='|' read -r name prior tasks push <<< "$cell"
  for v in "default|0|" "rap|0|$RAP" "rap_after_gate|1|$RAP"; do
    IFS='|' read -r vname gate args <<< "$v"
    # shellcheck disable=SC2086
    AFTER_GATE=$gate python after_gate_probe.py ../../../scripts/evaluate.py --suite full --phases 8 --engine batched \
      --workers 1 --priors "$prior" --tasks $tasks --pushes "$push" $args --out "cpu/${name}_$vname" \
      > "cpu/${name}_$vname.log" 2>&1
    echo "$name $vname: $(tail -2 "cpu/${name}_$vname.log" | head -1)"
  done
done
