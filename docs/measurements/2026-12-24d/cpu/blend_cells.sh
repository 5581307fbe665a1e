# the recovery blend after a push from behind, 0.5 (the default) vs 1 (the whole correction): six cells pushed 40 N s
# from behind, 8 seeds, CPU, batched engine (run here; logs blend_<cell>_<blend>.log)
cells=("ppo turn_+0.50 0.62" "ppo lane_change_+0.50 0.00" "ppo lane_change_+0.30 0.25" "fastsac slow_walk 0.50"
       "fastsac lane_change_-0.50 0.50" "ppo slow_walk 0.12")
for c in "${cells[@]}"; do
  read -r prior task phase <<< "$c"
  for b in 0.5 1; do
    python /work/main/scripts/evaluate.py --suite full --phases 8 --engine batched --seeds 8 --priors $prior \
      --tasks $task --pushes "forward 40 N s @ phase $phase" --recovery-blend $b --out blend_${prior}_${task}_${phase}_$b \
      > blend_${prior}_${task}_${phase}_$b.log 2>&1
    echo "$c blend $b: $(grep "^| $prior" blend_${prior}_${task}_${phase}_$b.log | cut -d'|' -f5-10)"
  done
done
