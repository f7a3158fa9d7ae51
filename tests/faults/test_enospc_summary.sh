# The run summary counts what the store holds: ENOSPC (sticky: a full disk stays full) at points
# spread over every write, fsync and rename a run makes under the store (gp_iofail.so), and after
# each faulty run the "N tasks: R ran, C cached, F failed, S skipped" line must equal the outcomes
# of that run in the run_tasks view; when outcomes were lost a note says how many. A commit that
# fails in an fsync may count after all (its data was written): then the summary gives the
# confirmed outcomes, a note says how many are unconfirmed, and the store holds no fewer than the
# confirmed ones and no more than both.
# Env: SUMMARY_TRIALS (default 16).
. "$GP_TEST_SRC/lib.sh"
: "${GP_IOFAIL_SO:?}"
export ASAN_OPTIONS=${ASAN_OPTIONS:-}${ASAN_OPTIONS:+:}verify_asan_link_order=0
TRIALS=${SUMMARY_TRIALS:-16}
pipeline() { # FILE N: N test.source tasks and a fan-in sink
  { echo "name: io"; echo "sweep:"; printf "  i: [1"; for k in $(seq 2 "$2"); do printf ", %d" "$k"; done; echo "]"
    echo "stages:"; echo "  src:"; echo "    use: test.source"; echo '    with: { value: ${i} }'
    echo "  sink:"; echo "    use: test.sink"; echo "    over: [i]"; echo "    needs: { items: src.item }"; } > "$1"
}
pipeline base.yaml 3
pipeline full.yaml 8
"$GP" run base.yaml >base.log 2>&1 || fail "base run: $(tail -3 base.log)"
base_runs=$(q "SELECT group_concat(quote(run_id), ' ') FROM runs" | tr ' ' ',')
mkdir template && cp -a .granpipe template/
GP_IOFAIL_REPORT=$PWD/count.txt GP_IOFAIL_PATH=/.granpipe/ LD_PRELOAD=$GP_IOFAIL_SO "$GP" run full.yaml >count.log 2>&1 || fail "counting run failed: $(tail -3 count.log)"
total=$(sed -n 's/^calls=\([0-9]*\).*/\1/p' count.txt)
[ "${total:-0}" -gt 5 ] || fail "the shim saw only ${total:-0} calls"
recorded() { q "SELECT count(*) FROM run_tasks WHERE run_id NOT IN ($base_runs) AND outcome = '$1'"; }
compared=0 short=0
for t in $(seq 1 "$TRIALS"); do
  n=$(( (t - 1) * total / TRIALS + 1 ))
  rm -rf .granpipe && cp -a template/.granpipe .
  GP_IOFAIL_PATH=/.granpipe/ GP_IOFAIL_AT=$n GP_IOFAIL_STICKY=1 LD_PRELOAD=$GP_IOFAIL_SO "$GP" run full.yaml >"t$t.log" 2>&1
  rc=$?
  [ "$rc" -lt 128 ] || fail "trial $t (ENOSPC from call $n of $total): crashed (exit $rc)"
  line=$(grep -E '^[0-9]+ tasks: [0-9]+ ran, [0-9]+ cached, [0-9]+ failed, [0-9]+ skipped' "t$t.log" | tail -1)
  [ -n "$line" ] || continue # the store could not even be opened or the run begun: no summary
  said=$(echo "$line" | sed -E 's/^[0-9]+ tasks: ([0-9]+) ran, ([0-9]+) cached, ([0-9]+) failed, ([0-9]+) skipped.*/\1 \2 \3 \4/')
  held="$(recorded ran) $(recorded cached) $(recorded failed) $(recorded skipped)"
  unsure=$(sed -n 's/.*granpipe: \([0-9]*\) task outcomes* could not be confirmed.*/\1/p' "t$t.log" | tail -1)
  if [ -n "$unsure" ]; then
    # the commit failed in an fsync after its data was written: the store holds the confirmed
    # outcomes and at most the unconfirmed ones besides
    echo "$said $held $unsure" | awk '{ for (i = 1; i <= 4; i++) { d = $(i + 4) - $i; if (d < 0) exit 1; s += d }
                                        exit s > $9 }' ||
      fail "trial $t (ENOSPC from call $n of $total): the summary says '$line' with $unsure unconfirmed, the store holds ran/cached/failed/skipped = $held"
    unsure_trials=$((${unsure_trials:-0} + 1))
  else
    [ "$said" = "$held" ] || fail "trial $t (ENOSPC from call $n of $total): the summary says '$line', the store holds ran/cached/failed/skipped = $held"
  fi
  compared=$((compared + 1))
  if [ "$(echo "$held" | awk '{ print $1 + $2 + $3 + $4 }')" -lt 9 ]; then
    short=$((short + 1))
    grep -Eq "[0-9]+ task outcomes? could not be (recorded in the store; the counts below are what it holds|confirmed)" "t$t.log" ||
      fail "trial $t: outcomes were lost but no note says so: $(tail -4 "t$t.log")"
  fi
done
echo "  $TRIALS trials over $total calls: $compared summaries compared, $short with outcomes lost, ${unsure_trials:-0} with a commit that failed while syncing"
[ "$compared" -ge 4 ] || fail "only $compared trials printed a summary"
[ "$short" -ge 2 ] || fail "only $short trials lost outcomes: the faults came too late to test the counts"
ok "ENOSPC at $TRIALS points: every summary equals the run's outcomes in run_tasks; lost outcomes are noted"
done_tests
