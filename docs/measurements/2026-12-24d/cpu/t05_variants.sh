# PPO's turn -0.5 rad/s pushed 40 N s from behind at phase 0.625, 8 seeds, CPU: variants of the recovery (run here)
C='--suite full --phases 8 --engine batched --seeds 8 --priors ppo --tasks turn_-0.50 --pushes "forward 40 N s @ phase 0.62"'
for v in "blend0:--recovery-blend 0" "blend1:--recovery-blend 1" "maxrate:--cost-param heading.max_rate=0.5" "hold15:--recovery-hold 1.5"; do
  name=${v%%:*}; eval "python /work/main/scripts/evaluate.py $C ${v#*:} --out t05_$name" > t05_$name.log 2>&1
  echo "-- $v"; grep -A3 "^| prior" t05_$name.log | tail -1
done
