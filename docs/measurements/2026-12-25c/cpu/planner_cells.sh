# RGB with forecasts on the planner's model on cells pushed 40 N s from behind, 8 seeds, CPU, episodes engine
# (+ FLAGS): NAME CELL...   (cells as prior:task:phase)
tag=$1; shift
for c in "$@"; do
  read -r prior task phase <<< "${c//:/ }"
  name=${prior}_${task}_${phase}_$tag
  python ../../../../scripts/evaluate.py --suite full --phases 8 --engine episodes --seeds 8 --priors $prior \
    --tasks $task --pushes "forward 40 N s @ phase $phase" ${FLAGS:-} --out $name > $name.log 2>&1
  echo "$c $tag ${FLAGS:-}: $(grep "^| $prior" $name.log | cut -d'|' -f5-10)"
done
