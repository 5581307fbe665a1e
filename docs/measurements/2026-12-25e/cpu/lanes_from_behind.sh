#!/bin/bash
# The three cells of PPO's full grid where RGB survived less often than RL on the GPU (all lanes pushed from behind),
# 8 seeds each on this CPU (plain MuJoCo, batched engine, the defaults).
cd "$(dirname "$0")"
for cell in "lane_change_+0.30:forward 40 N s @ phase 0.50" "lane_change_+0.50:forward 40 N s @ phase 0.00" \
            "lane_change_+0.10:forward 20 N s @ phase 0.50"; do
  task=${cell%%:*}; push=${cell#*:}; name=${task#lane_change_}_$(echo "${push%% N s*}" | tr ' ' '_')_p${push##* phase }
  name=${name%% after*}
  python ../../../../scripts/evaluate.py --suite full --priors ppo --tasks "$task" --pushes "$push" --seeds 8 \
    --batch-size 8 --out "lane$name" > "lane$name.log" 2>&1
  tail -1 "lane$name.log"
done
