# kill -9 of the coordinator at 20 random moments: after each, the store (once the first run has
# created it) is consistent and verify passes; no succeeded task ever runs again; the final run
# completes every task and leaves tmp/ empty.
. "$GP_TEST_SRC/lib.sh"
{
  echo "name: k"
  echo "sweep:"
  printf "  i: ["; for i in $(seq 1 40); do printf "%s%d" "$([ $i = 1 ] || echo ', ')" $i; done; echo "]"
  echo "stages:"
  echo "  nap:"
  echo "    use: test.sleep"
  echo '    with:'
  echo '      seconds: 0.05'
  echo '      tag: ${i}'
  echo "  post:"
  echo "    use: test.toy"
  echo "    needs: { table_in: nap.out }"
} > p.yaml
RANDOM=42
for trial in $(seq 1 20); do
  "$GP" run p.yaml -j 2 >"run$trial.log" 2>&1 &
  pid=$!
  delay=$(awk -v r=$RANDOM 'BEGIN{printf "%.3f", 0.05 + (r % 1000) / 1000.0}')
  sleep "$delay"
  kill -9 $pid 2>/dev/null
  wait $pid 2>/dev/null
  # A kill before the first run created its store leaves no store at all (nothing to be
  # inconsistent; a slow machine, e.g. under ASan, gets there later than 0.05 s); once one exists,
  # every later kill must leave it consistent.
  if [ -e .granpipe/store.db ]; then
    check_store "trial $trial (killed after $delay s)"
    had_store=1
  elif [ "${had_store:-0}" = 1 ]; then
    fail "trial $trial (killed after $delay s): the store disappeared"
  fi
done
[ "${had_store:-0}" = 1 ] || fail "no kill came after the store was created: the delays are too short"
ok "20 kills at random moments: store consistent, verify clean, no result recorded twice"
"$GP" run p.yaml -j 2 >final.log 2>&1 || fail "final run failed: $(tail -5 final.log)"
[ "$(q "SELECT count(*) FROM tasks WHERE status='succeeded'")" = 80 ] || fail "not every task succeeded"
[ -z "$(ls .granpipe/tmp)" ] || fail "tmp/ not empty after a clean run: $(ls .granpipe/tmp)"
check_store "final"
"$GP" run p.yaml >noop.log 2>&1
grep -q "0 ran, 80 cached" noop.log || fail "a re-run did work: $(tail -1 noop.log)"
ok "the final run completes; a re-run reuses everything"
"$GP" store rebuild >rebuild.log 2>&1 || fail "store rebuild failed"
grep -q identical rebuild.log || fail "rebuilt projections differ: $(cat rebuild.log)"
ok "store rebuild gives identical projections after the kills"
done_tests
