# Without --keep-going the run stops launching after a failure; with it, independent tasks go on and
# dependents of the failed task are skipped and reported.
. "$GP_TEST_SRC/lib.sh"
cat > p.yaml <<'Y'
name: kg
stages:
  bad:
    use: test.create_fails
  after:
    use: test.toy
    needs: { table_in: bad.out }
  good:
    use: test.sleep
    with: { seconds: 0.1 }
Y
"$GP" run p.yaml -j 1 >run1.log 2>&1; rc=$?
[ $rc = 1 ] || fail "exit status $rc: $(cat run1.log)"
grep -q "refusing to create on purpose" run1.log || fail "the stage's error message is not shown"
ok "create() failure reported with the stage's message"
[ "$(q "SELECT count(*) FROM tasks WHERE stage='test.sleep' AND status='succeeded'")" = 0 ] || fail "without --keep-going an independent task still ran: $(cat run1.log)"
grep -q "keep-going" run1.log || fail "no hint about --keep-going"
ok "without --keep-going nothing new starts after the failure"
"$GP" run p.yaml -j 1 --keep-going >run2.log 2>&1; rc=$?
[ $rc = 1 ] || fail "exit status $rc with a failed task"
[ "$(q "SELECT status FROM tasks WHERE stage='test.sleep'")" = succeeded ] || fail "independent task did not run with --keep-going"
[ "$(q "SELECT status FROM tasks WHERE stage='test.toy'")" = skipped ] || fail "dependent task not skipped"
grep -q "skipped" run2.log || fail "skip not reported: $(cat run2.log)"
ok "--keep-going runs independent tasks and skips dependents"
check_store "after keep-going"
done_tests
