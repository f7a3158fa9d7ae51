# A stage that crashes with SIGSEGV: the run reports the signal and the log; the store stays sound.
. "$GP_TEST_SRC/lib.sh"
printf 'name: crash\nstages:\n  boom:\n    use: test.segfault\n' > p.yaml
"$GP" run p.yaml >run.log 2>&1; rc=$?
[ $rc = 1 ] || fail "exit status $rc, expected 1: $(cat run.log)"
grep -q "SIGSEGV" run.log || fail "no SIGSEGV in the run output: $(cat run.log)"
ok "segfault fails the task with exit status 1"
[ "$(q "SELECT signal FROM tasks WHERE stage='test.segfault'")" = SIGSEGV ] || fail "tasks.signal is not SIGSEGV"
[ "$(q "SELECT status FROM tasks WHERE stage='test.segfault'")" = failed ] || fail "status is not failed"
q "SELECT log_tail FROM tasks" | grep -q "attempt 1" || fail "log tail does not hold the task log"
ok "task_failed records the signal and the log tail"
check_store "after a crash"
"$GP" run p.yaml >run2.log 2>&1
[ "$(q "SELECT attempts FROM tasks")" = 2 ] || fail "a failed task should run again on the next run"
ok "a failed task runs again"
done_tests
