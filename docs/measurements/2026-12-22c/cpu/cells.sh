# usage: cells.sh NAME [flags...]: the two probe cells (FastSAC lane +0.3 pushed left; slow walk forward 40 mid-stride)
name=$1; shift
python scripts/evaluate.py --suite robust --engine batched --priors fastsac --tasks lane_change_+0.30 --pushes "left 30 N s @ 2 s" "$@" --out results/lane_$name > results/lane_$name.log 2>&1
echo "-- lane $name $*: $(grep -E '^\| (fastsac|ppo)' results/lane_$name.log | cut -d'|' -f5-11)"
python scripts/evaluate.py --suite full --engine batched --priors fastsac --tasks slow_walk --pushes "forward 40 N s @ phase 0.50 after 3 s" "$@" --out results/f40_$name > results/f40_$name.log 2>&1
echo "-- f40 $name $*: $(grep -E '^\| (fastsac|ppo)' results/f40_$name.log | cut -d'|' -f5-11)"
