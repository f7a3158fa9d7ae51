# A second run on the same store refuses with a message naming the holder (or, with --wait, says
# whom it waits for and waits);
# status, log and query work while a run is going.
. "$GP_TEST_SRC/lib.sh"
printf 'name: l\nstages:\n  nap:\n    use: test.sleep\n    with: { seconds: 3 }\n' > p.yaml
"$GP" run p.yaml >run1.log 2>&1 &
pid=$!
for _ in $(seq 50); do [ -e .granpipe/lock ] && grep -q . .granpipe/lock 2>/dev/null && break; sleep 0.1; done
sleep 0.5
"$GP" run p.yaml >run2.log 2>&1; rc=$?
[ $rc != 0 ] || fail "a second run on a locked store succeeded"
grep -q "$pid" run2.log || fail "the refusal does not name the holder's pid: $(cat run2.log)"
grep -qi "wait" run2.log || fail "the refusal does not say what to do: $(cat run2.log)"
ok "second run refused with the holder's pid"
"$GP" status >status.log 2>&1 || fail "status failed during a run: $(cat status.log)"
"$GP" log -n 5 >log.log 2>&1 || fail "log failed during a run"
[ "$(q "SELECT count(*) FROM runs")" -ge 1 ] || fail "query failed during a run"
ok "status, log and query work during a run"
alive=0; kill -0 $pid 2>/dev/null && alive=1
"$GP" run p.yaml --wait >run3.log 2>&1 || fail "--wait run failed: $(cat run3.log)"
grep -q "1 cached" run3.log || fail "--wait run did not reuse the result: $(cat run3.log)"
if [ $alive = 1 ] && ! { grep -q "waiting for it" run3.log && grep -q "$pid" run3.log; }; then
  fail "--wait behind a running holder did not say whom it waits for: $(cat run3.log)"
fi
ok "--wait says whom it waits for, waits for the lock, then reuses the result"
wait $pid || fail "first run failed"
done_tests
