# A run whose coordinator is killed with kill -9 stays `running` in the store only until the next
# run takes the store's lock: that run records run_interrupted for it (status `interrupted`, with
# the counts the store has of it), its unfinished tasks become `interrupted`, `granpipe status`
# shows it so, and a rebuild of the projections from the events gives the same tables.
. "$GP_TEST_SRC/lib.sh"
{
  echo "name: k"
  echo "sweep:"
  echo "  i: [1, 2, 3, 4, 5, 6]"
  echo "stages:"
  echo "  nap:"
  echo "    use: test.sleep"
  echo '    with: { seconds: 0.4, tag: ${i} }'
} > p.yaml
"$GP" run p.yaml -j 1 >run1.log 2>&1 &
pid=$!
for _ in $(seq 1 100); do # until at least one task has succeeded and another is running
  [ -e .granpipe/store.db ] && [ "$(q "SELECT count(*) FROM tasks WHERE status = 'succeeded'")" -ge 1 ] 2>/dev/null &&
    [ "$(q "SELECT count(*) FROM tasks WHERE status = 'running'")" -ge 1 ] 2>/dev/null && break
  sleep 0.1
done
kill -9 $pid; wait $pid 2>/dev/null
sleep 0.5 # the spawner and the task notice their coordinator is gone
dead=$(q "SELECT run_id FROM runs ORDER BY first_seq DESC LIMIT 1")
[ -n "$dead" ] || fail "the killed run left no run row"
[ "$(q "SELECT status FROM runs WHERE run_id = '$dead'")" = running ] || fail "the killed run is not 'running' before the next run"
ran=$(q "SELECT count(*) FROM run_tasks WHERE run_id = '$dead' AND outcome = 'ran'")
"$GP" status >status1.out 2>&1 || fail "status: $(cat status1.out)"
ok "kill -9: the run is recorded as running ($ran tasks ran)"

"$GP" run p.yaml -j 2 >run2.log 2>&1 || fail "the next run failed: $(tail -5 run2.log)"
grep -q "1 earlier run ended without finishing (killed?); recorded as interrupted" run2.log ||
  fail "the next run does not say it found the killed run: $(cat run2.log)"
[ "$(q "SELECT status FROM runs WHERE run_id = '$dead'")" = interrupted ] ||
  fail "the killed run is '$(q "SELECT status FROM runs WHERE run_id = '$dead'")' after the next run, not interrupted"
[ "$(q "SELECT count(*) FROM events WHERE kind = 'run_interrupted' AND run_id = '$dead'")" = 1 ] ||
  fail "no run_interrupted event for the killed run"
[ "$(q "SELECT ran FROM runs WHERE run_id = '$dead'")" = "$ran" ] ||
  fail "the interrupted run's ran count ($(q "SELECT ran FROM runs WHERE run_id = '$dead'")) is not what the store has ($ran)"
[ -n "$(q "SELECT finished_at FROM runs WHERE run_id = '$dead'")" ] || fail "the interrupted run has no end time"
by=$(q "SELECT json_extract(payload, '\$.by_run') FROM events WHERE kind = 'run_interrupted'")
[ "$by" = "$(q "SELECT run_id FROM runs ORDER BY first_seq DESC LIMIT 1")" ] || fail "run_interrupted names '$by' as the run that found it"
[ "$(q "SELECT count(*) FROM tasks WHERE status = 'running'")" = 0 ] || fail "tasks left running"
[ "$(q "SELECT count(*) FROM events WHERE kind = 'task_interrupted'")" -ge 1 ] || fail "the killed run's running task was not interrupted"
[ "$(q "SELECT count(*) FROM runs WHERE status = 'running'")" = 0 ] || fail "a run is still running"
"$GP" status >status2.out 2>&1 || fail "status: $(cat status2.out)"
grep "$dead" status2.out | grep -q interrupted || fail "status does not show the killed run as interrupted: $(cat status2.out)"
ok "the next run records run_interrupted for it: status interrupted, its counts, an end time; its task interrupted"

"$GP" run p.yaml >run3.log 2>&1 || fail "a third run failed"
[ "$(q "SELECT count(*) FROM events WHERE kind = 'run_interrupted'")" = 1 ] || fail "a finished store got another run_interrupted"
"$GP" store rebuild >rebuild.log 2>&1 || fail "store rebuild failed: $(cat rebuild.log)"
grep -q identical rebuild.log || fail "rebuilt projections differ: $(cat rebuild.log)"
[ "$(q "SELECT status FROM runs WHERE run_id = '$dead'")" = interrupted ] || fail "the rebuild lost the interrupted status"
check_store "after the interrupted run"
ok "finished runs are left alone; a rebuild gives identical projections"
done_tests
