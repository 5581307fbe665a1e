
P="forward 40 N s @ phase 0.50 after 3 s"
for v in "$@"; do name=${v%%:*}; python scripts/evaluate.py --suite full --engine batched --priors fastsac --tasks slow_walk --pushes "$P" ${v#*:} --out results/f40_$name > results/f40_$name.log 2>&1; echo "-- $v: $(grep -E '^\| (fastsac|ppo)' results/f40_$name.log | cut -d'|' -f5-11)"; python -c "
import json; d=json.load(open('results/f40_$name/suite.json'))
print([(r['seed'], r['fall_time'] and round(r['fall_time'],2), round(r['final_yaw_deg'],1)) for r in d['runs'] if r['controller']=='rgb'])"; done
