# The GPU call this session could not make (run as call 2 of ../../../scripts/device_session.sh's staging, from the
# repository root): the main job with delay compensation (the default), without it, and with one planner thread.
run() { name=$1; shift; MAIN_ARGS="$*" bash scripts/device_session.sh main3 > /dev/null 2>&1; mv $OUT/main3 $OUT/main3_$name; mv $OUT/main3.log $OUT/main3_$name.log; echo "$name done $(date +%T)"; }
run comp
run nocomp --no-delay-compensation
run comp_t1 --controller rgb --planner-threads 1
for f in $OUT/main3_*.log; do echo "== $f"; grep -E "lateral RMSE \[|vx RMSE \[|height RMSE|update rate mean|staleness|plan delay|predicted ahead|fell |Error|error" $f; done
