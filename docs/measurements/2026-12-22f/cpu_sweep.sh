#!/bin/bash
# CPU (plain MuJoCo, batched engine), run from this folder: PPO's walks that fall after a push from behind, at
# eight gait phases, 5 seeds: the defaults (lanes +0.3/+0.5 m and the slow walk), then the lanes with the heading
# term's yaw-rate penalty after a push. (The session's time ran short for FastSAC's walks and for the penalty
# throughout.)
python ../../../scripts/evaluate.py --suite full --phases 8 --engine batched --priors ppo \
  --tasks lane_change_+0.30 lane_change_+0.50 slow_walk --pushes "forward 40" --out cpu/ppo_default \
  < /dev/null > cpu/ppo_default.log 2>&1
python ../../../scripts/evaluate.py --suite full --phases 8 --engine batched --priors ppo \
  --tasks lane_change_+0.30 lane_change_+0.50 --pushes "forward 40" \
  --cost-param heading.max_rate=0.5 heading.rate_after_push=true --out cpu/ppo_lanes_rate_after_push \
  < /dev/null > cpu/ppo_lanes_rate_after_push.log 2>&1
