#!/bin/bash
# CPU (run from this folder): the heading term's yaw-rate penalty after a push, on the cells it helped (PPO's lane
# +0.3 m pushed from behind at phase 0.25) and hurt (FastSAC's walks pushed from behind at mid-stride), 5 seeds:
# the defaults, rate_after_push (rap), rap acting only once the gate closed (after_gate_probe.py) and rap saturated
# beyond 0.25 rad/s (rate_saturation_probe.py). VARIANTS picks some.
RAP="--cost-param heading.max_rate=0.5 heading.rate_after_push=true"
mkdir -p cpu
for cell in "fs_mid|fastsac|straight_walk lane_change_-0.30|forward 40 N s @ phase 0.50" \
            "ppo_l03|ppo|lane_change_+0.30|forward 40 N s @ phase 0.25"; do
  IFS='|' read -r name prior tasks push <<< "$cell"
  for v in ${VARIANTS:-default rap rap_after_gate rap_sat0.25}; do
    case "$v" in
      default) env="AFTER_GATE=0"; runner=after_gate_probe.py; args="" ;;
      rap) env="AFTER_GATE=0"; runner=after_gate_probe.py; args=$RAP ;;
      rap_after_gate) env="AFTER_GATE=1"; runner=after_gate_probe.py; args=$RAP ;;
      rap_sat0.25) env="RATE_SAT=0.25"; runner=rate_saturation_probe.py; args=$RAP ;;
    esac
    # shellcheck disable=SC2086
    env $env python $runner ../../../scripts/evaluate.py --suite full --phases 8 --engine batched --workers 1 \
      --priors "$prior" --tasks $tasks --pushes "$push" $args --out "cpu/${name}_$v" > "cpu/${name}_$v.log" 2>&1
    echo "$name $v: $(tail -2 "cpu/${name}_$v.log" | head -1)"
  done
done
