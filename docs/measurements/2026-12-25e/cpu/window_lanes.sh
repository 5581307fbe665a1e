#!/bin/bash
# --recovery-foresight-shield window on the other two lanes where the GPU grid had RGB below RL (8 seeds, this CPU).
cd "$(dirname "$0")"
for cell in "lane_change_+0.30:forward 40 N s @ phase 0.50" "lane_change_+0.10:forward 20 N s @ phase 0.50"; do
  task=${cell%%:*}; push=${cell#*:}; name=lane${task#lane_change_}_$(echo "${push%% N s*}" | tr ' ' '_')_p${push##* phase }
  name=${name%% after*}_window
  python ../../../../scripts/evaluate.py --suite full --priors ppo --tasks "$task" --pushes "$push" --seeds 8 \
    --batch-size 8 --recovery-foresight-shield window --out "$name" > "$name.log" 2>&1
  echo "$task $push window: $(grep '^| ppo' "$name.log" | cut -d'|' -f5-10)"
done
