# Ctrl-C (SIGINT to the coordinator) stops children, records them as interrupted, and the next
# run completes what is left; the summary names the tasks left unrun and how to resume.
. "$GP_TEST_SRC/lib.sh"
cat > p.yaml <<'Y'
name: s
sweep:
  i: [1, 2, 3, 4, 5, 6, 7, 8, 9]
stages:
  nap:
    use: test.sleep
    with:
      seconds: 1.5
      tag: ${i}
Y
"$GP" run p.yaml -j 2 >run1.log 2>&1 &
pid=$!
sleep 2
kill -INT $pid
wait $pid; rc=$?
[ $rc = 130 ] || fail "exit status $rc after SIGINT, expected 130: $(cat run1.log)"
[ "$(q "SELECT status FROM runs ORDER BY first_seq DESC LIMIT 1")" = interrupted ] || fail "run not recorded as interrupted"
[ "$(q "SELECT count(*) FROM events WHERE kind='task_interrupted'")" -ge 1 ] || fail "no task_interrupted event"
pgrep -f "test.sleep" >/dev/null && fail "children survived"
ok "SIGINT stops the run with status 130 and records interrupted tasks"
unrun=$(q "SELECT count(*) FROM tasks WHERE status <> 'succeeded'")
line=$(grep "^granpipe: interrupted; $unrun tasks left unrun: nap\[i=[0-9]\], nap\[i=[0-9]\], nap\[i=[0-9]\], nap\[i=[0-9]\], nap\[i=[0-9]\] and $((unrun - 5)) more$" run1.log) ||
  fail "no summary of the $unrun unrun tasks: $(tail -5 run1.log)"
grep -q "^run the same command again to resume" run1.log || fail "no hint to resume: $(tail -5 run1.log)"
ok "the summary names the tasks left unrun ($line) and says how to resume"
check_store "after SIGINT"
"$GP" run p.yaml -j 2 >run2.log 2>&1 || fail "resume failed: $(cat run2.log)"
[ "$(q "SELECT count(*) FROM tasks WHERE status='succeeded'")" = 9 ] || fail "not all tasks done after resume"
check_store "after resume"
ok "the next run completes the rest without rerunning finished tasks"
done_tests
