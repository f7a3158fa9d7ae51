# Stop and restart: a coordinator killed (kill -9) or stopped (Ctrl-C) mid-sweep leaves its
# jobs queued; the next run adopts them instead of submitting them twice, also after jobs
# finished while no coordinator ran, and while squeue fails for a while. No accounting (sacct
# disabled), as on a cluster without slurmdbd.
. "$GP_TEST_SRC/lib.sh"
touch fake/sacct_disabled
printf 'name: a\nsweep:\n  i: [1, 2, 3, 4, 5]\nstages:\n  nap:\n    use: test.sleep\n    with: { seconds: 0.1, tag: ${i} }\n  post:\n    use: test.toy\n    needs: { table_in: nap.out }\n' > p.yaml
id() { "$F" find "$1"; }
"$GP" run p.yaml --executor slurm >run1.log 2>&1 &
pid=$!
"$F" wait 5 || fail "no submission: $(cat run1.log)"
"$F" run "$(id 'nap[i=1]')"
wait_for is 'nap[i=1]' succeeded || fail "nap[i=1] not ingested: $(cat run1.log)"
kill -9 $pid; wait $pid 2>/dev/null
check_store "after kill -9"
"$F" run "$(id 'nap[i=2]')"   # finishes while no coordinator runs
"$F" set "$(id 'nap[i=3]')" RUNNING
"$GP" run p.yaml --executor slurm >run2.log 2>&1 &
pid=$!
wait_for grep -q "adopted 5 Slurm jobs" run2.log || fail "no adoption: $(cat run2.log)"
[ "$(grep -c 'gp-nap' fake/sbatch.log)" = 1 ] || fail "nap was submitted again: $(cat fake/sbatch.log)"
wait_for is 'nap[i=2]' succeeded || fail "a job that finished meanwhile was not ingested"
ok "a restarted run adopts queued, running and finished jobs instead of resubmitting"
touch fake/squeue_fail; sleep 1.5    # longer than the grace: must not count as vanished
kill -INT $pid; wait $pid; rc=$?
[ $rc = 130 ] || fail "Ctrl-C exit status $rc: $(cat run2.log)"
grep -q "still queued or running" run2.log || fail "no hint about the jobs left: $(cat run2.log)"
ok "Ctrl-C stops the coordinator only (130) and says the jobs go on"
rm fake/squeue_fail
"$GP" run p.yaml --executor slurm >run3.log 2>&1 &
pid=$!
wait_for grep -q "adopted" run3.log || fail "no adoption after Ctrl-C: $(cat run3.log)"
for i in 3 4 5; do "$F" run "$(id "nap[i=$i]")"; done
wait_for grep -q gp-post fake/sbatch.log || fail "post was not submitted"
"$F" wait 5 && "$F" runall
wait $pid; rc=$?
[ $rc = 0 ] || fail "final run exit status $rc: $(cat run3.log)"
[ "$(grep -c 'gp-nap' fake/sbatch.log)" = 1 ] || fail "nap was submitted more than once: $(cat fake/sbatch.log)"
[ "$(q "SELECT count(*) FROM tasks WHERE status = 'succeeded' AND attempts = 1")" = 10 ] || fail "attempts: $(q "SELECT label, status, attempts FROM tasks")"
[ "$(q "SELECT count(*) FROM events WHERE kind = 'task_adopted'")" -ge 7 ] || fail "task_adopted events"
check_store "after the final run"
ok "every task ran exactly once over three coordinators"
n=$(grep -c . fake/sbatch.log)
"$GP" run p.yaml --executor slurm >run4.log 2>&1 || fail "cached rerun: $(cat run4.log)"
[ "$(grep -c . fake/sbatch.log)" = "$n" ] || fail "a cached rerun submitted jobs"
ok "a rerun is all cached and submits nothing"
done_tests
