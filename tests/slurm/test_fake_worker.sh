# The worker under the fake Slurm (jobs run at once): a segfault, resources.timeout enforced by
# the worker, a downstream stage reading upstream artifacts and sweep values, the exit file,
# `granpipe worker TASK`, and sbatch failing.
. "$GP_TEST_SRC/lib.sh"
export FAKE_SLURM_AUTO=1
cat > p.yaml <<'Y'
name: w
sweep:
  v: [1.5, 2.5]
stages:
  src:
    use: test.source
    with: { value: "${v}" }
  sink:
    use: test.sink
    needs: { items: src.item }
  boom:
    use: test.segfault
  nap:
    use: test.sleep
    with: { seconds: 30 }
    resources: { timeout: 1 }
Y
"$GP" run p.yaml --executor slurm --keep-going >run.log 2>&1; rc=$?
[ $rc = 1 ] || fail "exit status $rc: $(cat run.log)"
is "sink[v=1.5]" succeeded && is "sink[v=2.5]" succeeded || fail "inputs over Slurm: $(cat run.log)"
[ "$(q "SELECT signal FROM tasks WHERE stage = 'test.segfault'")" = SIGSEGV ] || fail "segfault: $(cat run.log)"
q "SELECT log_tail FROM tasks WHERE stage = 'test.segfault'" | grep -q "attempt 1" || fail "no log tail"
ok "a segfault in a Slurm job fails its task with SIGSEGV and the log tail"
[ "$(q "SELECT timeout FROM tasks WHERE stage = 'test.sleep'")" = 1 ] || fail "timeout: $(q "SELECT error FROM tasks WHERE stage='test.sleep'")"
grep -q -- "--time=0:01:01" fake/sbatch.log || fail "--time from resources.timeout: $(cat fake/sbatch.log)"
ok "resources.timeout is enforced by the worker and gives sbatch --time"
grep -q -- "--cpus-per-task=1" fake/sbatch.log || fail "cpus"
key=$(q "SELECT key FROM tasks WHERE stage = 'test.segfault'")
"$GP" worker --help | grep -q "usage: granpipe worker" || fail "worker --help"
"$GP" worker 0123456789abcdef >e.txt 2>&1; [ $? = 2 ] || fail "worker with an unknown key"
grep -q "no task spec" e.txt || fail "worker message: $(cat e.txt)"
ok "granpipe worker TASK resolves specs under the store and explains a missing one"
touch fake/sbatch_fail
"$GP" run p.yaml --executor slurm >run2.log 2>&1; [ $? = 1 ] || fail "sbatch failure exit status"
grep -q "sbatch failed" run2.log || fail "sbatch failure message: $(cat run2.log)"
ok "an sbatch failure fails the tasks with its message"
check_store "after the worker tests"
done_tests
