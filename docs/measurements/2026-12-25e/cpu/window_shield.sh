#!/bin/bash
# --recovery-foresight-shield window (a shield held while the gate stays open) on PPO's lane +0.5 m pushed 40 N s from
# behind at phase 0 and on 25c's four PPO cells pushed from behind (8 seeds each, this CPU, batched engine).
cd "$(dirname "$0")"
python ../../../../scripts/evaluate.py --suite full --priors ppo --tasks lane_change_+0.50 \
  --pushes "forward 40 N s @ phase 0.00" --seeds 8 --batch-size 8 --recovery-foresight-shield window \
  --out lane+0.50_forward_40_p0.00_window > lane+0.50_forward_40_p0.00_window.log 2>&1
echo "ppo:lane_change_+0.50:0.00 window: $(grep '^| ppo' lane+0.50_forward_40_p0.00_window.log | cut -d'|' -f5-10)"
FLAGS="--recovery-foresight-shield window --engine batched --batch-size 8" bash ../../2026-12-25c/cpu/planner_cells.sh \
  window ppo:turn_-0.50:0.62 ppo:straight_walk:0.75 ppo:slow_walk:0.12 ppo:turn_+0.50:0.62
