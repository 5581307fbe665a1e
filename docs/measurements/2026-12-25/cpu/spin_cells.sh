# spin_probe.py over cells pushed 40 N s from behind, 8 seeds, CPU, batched engine: SPIN MODE CELL...
spin=$1; mode=$2; shift 2
for c in "$@"; do
  read -r prior task phase <<< "${c//:/ }"
  name=spin_${prior}_${task}_${phase}_${spin}_${mode}${WINDOW:+_w$WINDOW}
  python spin_probe.py $spin $mode -- --suite full --phases 8 --engine batched --seeds 8 --priors $prior \
    --tasks $task --pushes "forward 40 N s @ phase $phase" --out $name > $name.log 2>&1
  echo "$c spin $spin $mode ${WINDOW:+window $WINDOW}: $(grep "^| $prior" $name.log | cut -d'|' -f5-10)"
done
