#!/bin/bash
# PPO's lane +0.5 m pushed 40 N s from behind at phase 0 (RGB 5/8 against RL's 8/8 on this CPU at the defaults), 8 seeds,
# with the recovery blend after a push from behind at 0 (the prior alone) and 1 (the planner's whole correction).
cd "$(dirname "$0")"
for blend in 0 1; do
  python ../../../../scripts/evaluate.py --suite full --priors ppo --tasks lane_change_+0.50 \
    --pushes "forward 40 N s @ phase 0.00" --seeds 8 --batch-size 8 --recovery-blend $blend \
    --out lane+0.50_forward_40_p0.00_blend$blend > lane+0.50_forward_40_p0.00_blend$blend.log 2>&1
  tail -n 1 lane+0.50_forward_40_p0.00_blend$blend.log
done
