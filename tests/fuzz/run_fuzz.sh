#!/usr/bin/env bash
# run_fuzz.sh BINARY SEED_CORPUS WORK_DIR SECONDS [RUNS]: one bounded libFuzzer run (ctest and
# bench/reliability). With RUNS (ctest) the run is reproducible: a fixed seed (GP_FUZZ_SEED,
# default 1) and at most RUNS inputs, so CI does not turn red on a finding another seed happened
# upon (bench/reliability fuzzes without a bound on inputs). SECONDS 0: replay the corpus only. New inputs go to WORK_DIR/corpus (the seed corpus in the repository is only
# read), findings to WORK_DIR/crash-*, the statistics to WORK_DIR/stats. Exit status non-zero on
# any crash, leak, timeout (hang > 10 s on one input) or out-of-memory (> 2 GiB).
set -u
bin=$1 seeds=$2 work=$3 secs=${4:-20} runs=${5:-}
mkdir -p "$work/corpus"
rm -f "$work"/crash-* "$work"/leak-* "$work"/timeout-* "$work"/oom-*
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$(cd "$(dirname "$0")" && pwd)/lsan.supp:print_suppressions=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export TMPDIR=$work
bound=(-max_total_time="$secs")
[ -n "$runs" ] && bound+=(-runs="$runs" -seed="${GP_FUZZ_SEED:-1}")
[ "$secs" = 0 ] && bound=(-runs=0)
"$bin" "${bound[@]}" -timeout=10 -rss_limit_mb=2048 -max_len=16384 -print_final_stats=1 \
  -artifact_prefix="$work/" "$work/corpus" "$seeds" >"$work/log" 2>&1
rc=$?
execs=$(grep -Eo 'stat::number_of_executed_units: *[0-9]+' "$work/log" | grep -Eo '[0-9]+$' | tail -1)
findings=$(ls "$work" | grep -Ec '^(crash|leak|timeout|oom)-' || true)
corpus=$(ls "$work/corpus" | wc -l)
echo "target=$(basename "$bin") seconds=$secs execs=${execs:-0} findings=$findings corpus=$corpus rc=$rc" | tee "$work/stats"
rm -rf "$work"/gp-fuzz-* 2>/dev/null
if [ "$rc" != 0 ] || [ "$findings" != 0 ]; then
  tail -60 "$work/log"
  exit 1
fi
