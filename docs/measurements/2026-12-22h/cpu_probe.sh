#!/bin/bash
# CPU (run from this folder), 5 seeds: the cells where --guidance-gain 3 --guidance-max-speed 1.0 lost survival on
# the GPU grids (40 N s lateral pushes) and the one it mended (PPO lane +0.3 m pushed from behind at phase 0.25),
# for the variants in VARIANTS: guide3; g3m05 (gain 3, max 0.5 m/s); g3cap (guide3 with the max speed 0.5 m/s while
# pushed, pushed_cap_probe.py); g3p05 (guide3 with --guidance-pushed-max-speed 0.5, the option made of the probe);
# default. CELLS picks cells by name.
G3="--guidance-gain 3 --guidance-max-speed 1.0"
mkdir -p cpu
for cell in "fs_lat40|fastsac|lane_change_-0.30 lane_change_+0.30|left 40 N s @ phase 0.50|right 40 N s @ phase 0.00|2" \
            "ppo_right40|ppo|straight_walk lane_change_+0.30|right 40 N s @ phase 0.00||2" \
            "ppo_l03f25|ppo|lane_change_+0.30|forward 40 N s @ phase 0.25||8"; do
  IFS='|' read -r name prior tasks push1 push2 phases <<< "$cell"
  [[ " ${CELLS:-$name} " == *" $name "* ]] || continue
  pushes=("$push1"); [ -n "$push2" ] && pushes+=("$push2")
  for v in ${VARIANTS:-guide3 g3cap g3m05 default}; do
    case "$v" in
      guide3) runner=""; env="X=0"; args=$G3 ;;
      g3m05) runner=""; env="X=0"; args="--guidance-gain 3 --guidance-max-speed 0.5" ;;
      g3cap) runner=pushed_cap_probe.py; env="PUSHED_CAP=0.5"; args=$G3 ;;
      g3p05) runner=""; env="X=0"; args="$G3 --guidance-pushed-max-speed 0.5" ;;
      default) runner=""; env="X=0"; args="" ;;
    esac
    # shellcheck disable=SC2086
    env $env python $runner ../../../scripts/evaluate.py --suite full --phases "$phases" --engine batched \
      --workers 1 --priors "$prior" --tasks $tasks --pushes "${pushes[@]}" $args --out "cpu/${name}_$v" \
      > "cpu/${name}_$v.log" 2>&1
    echo "$name $v: $(tail -2 "cpu/${name}_$v.log" | head -1)"
  done
done
