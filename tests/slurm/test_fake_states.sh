# Every Slurm state through the fake sbatch/squeue/sacct: PENDING, RUNNING, COMPLETED, FAILED
# (squeue and sacct), TIMEOUT, OUT_OF_MEMORY, NODE_FAIL (resubmitted), CANCELLED (scancel), a
# vanished job without files (resubmitted) and one with files (the outcome file wins).
. "$GP_TEST_SRC/lib.sh"
printf 'name: s\nsweep:\n  i: [1, 2, 3, 4, 5, 6, 7, 8, 9]\nstages:\n  nap:\n    use: test.sleep\n    with: { seconds: 0.1, tag: ${i} }\n' > p.yaml
"$GP" run p.yaml --executor slurm --keep-going --resubmit 1 --throttle 4 --partition debug --mem 100M >run.log 2>&1 &
pid=$!
"$F" wait 9 || fail "the coordinator did not submit 9 jobs: $(cat run.log)"
grep -q -- "--array=0-8%4 " fake/sbatch.log || fail "no throttled array: $(cat fake/sbatch.log)"
grep -q -- "--no-requeue" fake/sbatch.log && grep -q -- "--partition=debug" fake/sbatch.log && grep -q -- "--mem=100M" fake/sbatch.log || fail "sbatch options: $(cat fake/sbatch.log)"
ok "one array per node with %N, --no-requeue, partition and memory"
sleep 1.5 # longer than the grace: PENDING jobs are left alone
[ "$(q "SELECT count(*) FROM tasks WHERE status = 'running'")" = 9 ] || fail "pending jobs were touched"
id() { "$F" find "nap[i=$1]"; }
"$F" run "$(id 1)"                        # COMPLETED
"$F" set "$(id 2)" RUNNING                # RUNNING for a while, then it runs
"$F" gone "$(id 3)" FAILED 0:11           # squeue forgot it; sacct says FAILED with signal 11
"$F" set "$(id 4)" TIMEOUT 0:15
"$F" set "$(id 5)" OUT_OF_MEMORY 0:125
old6=$(id 6); "$F" set "$old6" NODE_FAIL 0:0
scancel "$(id 7)"
old8=$(id 8); "$F" vanish "$old8"         # lost by the controller, never ran
id9=$(id 9); "$F" run "$id9"; "$F" vanish "$id9"  # ran, then lost: the outcome file wins
sleep 1.5
[ "$(st 'nap[i=2]')" = running ] || fail "a RUNNING job was not left alone"
"$F" run "$(id 2)"
wait_for bash -c "[ \"\$($F find 'nap[i=6]')\" != $old6 ] && [ \"\$($F find 'nap[i=8]')\" != $old8 ]" || fail "NODE_FAIL / vanished jobs were not resubmitted: $(cat run.log)"
"$F" run "$(id 6)"; "$F" run "$(id 8)"
wait $pid; rc=$?
[ $rc = 1 ] || fail "exit status $rc, expected 1 (some failed): $(cat run.log)"
for i in 1 2 6 8 9; do [ "$(st "nap[i=$i]")" = succeeded ] || fail "nap[i=$i] is $(st "nap[i=$i]"): $(cat run.log)"; done
ok "COMPLETED, RUNNING then COMPLETED, resubmitted and vanished-with-outcome tasks succeed"
[ "$(failed_field 'nap[i=3]' slurm_state)" = FAILED ] && [ "$(failed_field 'nap[i=3]' signal_name)" = SIGSEGV ] || fail "sacct FAILED 0:11: $(failed_field 'nap[i=3]' error)"
[ "$(failed_field 'nap[i=4]' slurm_state)" = TIMEOUT ] && [ "$(failed_field 'nap[i=4]' timeout)" = 1 ] || fail "TIMEOUT: $(failed_field 'nap[i=4]' error)"
[ "$(failed_field 'nap[i=5]' slurm_state)" = OUT_OF_MEMORY ] && [ "$(failed_field 'nap[i=5]' status)" = ENOMEM ] || fail "OUT_OF_MEMORY: $(failed_field 'nap[i=5]' error)"
[ "$(failed_field 'nap[i=7]' slurm_state)" = CANCELLED ] && [ "$(failed_field 'nap[i=7]' status)" = ECANCELED ] || fail "CANCELLED: $(failed_field 'nap[i=7]' error)"
ok "FAILED (sacct), TIMEOUT, OUT_OF_MEMORY and CANCELLED fail the task with the Slurm state"
[ "$(q "SELECT group_concat(json_extract(payload, '\$.slurm_state'), ' ') FROM (SELECT payload FROM events WHERE kind = 'task_interrupted' ORDER BY seq)")" = "NODE_FAIL VANISHED" ] || fail "resubmissions: $(q "SELECT payload FROM events WHERE kind = 'task_interrupted'")"
[ "$(q "SELECT attempts FROM tasks WHERE label = 'nap[i=6]'")" = 2 ] || fail "attempts after a resubmission"
ok "NODE_FAIL and a vanished job are resubmitted once (--resubmit), with task_interrupted"
"$GP" status > status.txt || fail "status"
grep -q "Slurm jobs" status.txt && grep -q "TIMEOUT" status.txt && grep -q "_3 " status.txt || fail "status shows no Slurm job ids: $(cat status.txt)"
ok "granpipe status shows the Slurm job ids and states"
check_store "after the fake-Slurm sweep"
[ -z "$(ls .granpipe/slurm | grep -v -e arrays -e out)" ] || fail "attempt directories left: $(ls .granpipe/slurm)"
ok "attempt directories are cleaned up"
done_tests
