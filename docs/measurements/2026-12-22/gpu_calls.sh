# this session's GPU call: the main job (RGB only) with delay compensation (default), without it, and with one planner
run() { name=$1; shift; MAIN_ARGS="--controller rgb $*" bash scripts/device_session.sh main3 > /dev/null 2>&1; mv $OUT/main3 $OUT/main3_$name; mv $OUT/main3.log $OUT/main3_$name.log; echo "$name done $(date +%T)"; }
run comp
run nocomp --no-delay-compensation

for f in $OUT/main3_*.log; do echo "== $f"; grep -E "lateral RMSE \[|vx RMSE \[|height RMSE|update rate mean|staleness|plan delay|predicted ahead|fell |Error|error" $f; done
