
T="straight_walk slow_walk lane_change_-0.50 lane_change_-0.30 lane_change_-0.10 lane_change_+0.10 lane_change_+0.30 lane_change_+0.50 turn_+0.50 turn_-0.50"
for v in "defaults:" "wls:--walk-leg-sigma 0.1"; do name=${v%%:*}
python scripts/evaluate.py --suite full --engine batched --priors fastsac --tasks $T --pushes "forward 40 N s @ phase 0.50 after 3 s" ${v#*:} --out results/f40slice_$name > results/f40slice_$name.log 2>&1
echo "-- $v"; tail -14 results/f40slice_$name.log | grep -E "^\| fastsac|RGB"; done
