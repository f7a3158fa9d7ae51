# A stage that loops forever is stopped at resources.timeout (SIGTERM, then SIGKILL after the grace).
. "$GP_TEST_SRC/lib.sh"
printf 'name: t\nstages:\n  spin:\n    use: test.endless\n    resources: { timeout: 1 }\n' > p.yaml
SECONDS=0
"$GP" run p.yaml >run.log 2>&1; rc=$?
[ $rc = 1 ] || fail "exit status $rc: $(cat run.log)"
[ $SECONDS -le 10 ] || fail "took $SECONDS s for a 1 s timeout"
grep -q "timed out" run.log || fail "no 'timed out' message: $(cat run.log)"
[ "$(q "SELECT timeout FROM tasks")" = 1 ] || fail "tasks.timeout is not set"
ok "endless stage killed after its timeout in $SECONDS s"
check_store "after a timeout"
printf 'name: t\nstages:\n  nap:\n    use: test.sleep\n    with: { seconds: 30 }\n    resources: { timeout: 1 }\n' > s.yaml
SECONDS=0
"$GP" run s.yaml >run2.log 2>&1
[ $SECONDS -le 5 ] || fail "a stage polling should_stop took $SECONDS s to stop"
ok "a polite stage stops on SIGTERM"
done_tests
