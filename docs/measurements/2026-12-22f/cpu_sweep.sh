#!/bin/bash
# CPU (plain MuJoCo, batched engine): the walks that fall after a push from behind, at eight gait phases, 5 seeds,
# at the defaults, with the yaw-rate penalty after a push and (PPO) with it throughout; logs into $OUT (default cpu/).
OUT=${OUT:-cpu}; mkdir -p "$OUT"
GATED="--cost-param heading.max_rate=0.5 heading.rate_after_push=true"
ALWAYS="--cost-param heading.max_rate=0.5"
for prior_tasks in "ppo:lane_change_+0.30 lane_change_+0.50 slow_walk" "fastsac:slow_walk lane_change_-0.50"; do
  prior=${prior_tasks%%:*}
  variants=("default:" "rate_after_push:$GATED")
  [ "$prior" = ppo ] && variants+=("max_rate:$ALWAYS")
  for v in "${variants[@]}"; do
    name=${prior}_${v%%:*}
    # shellcheck disable=SC2086
    python ../../../scripts/evaluate.py --suite full --phases 8 --engine batched --priors "$prior" \
      --tasks ${prior_tasks#*:} --pushes "forward 40" ${v#*:} --out "$OUT/$name" < /dev/null > "$OUT/$name.log" 2>&1
    echo "$name: $(tail -2 "$OUT/$name.log" | head -1)"
  done
done
