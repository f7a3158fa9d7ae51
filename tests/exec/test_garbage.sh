# An output that does not match its declared format is refused, never stored as a result.
. "$GP_TEST_SRC/lib.sh"
printf 'name: g\nstages:\n  junk:\n    use: test.garbage\n' > p.yaml
"$GP" run p.yaml >run.log 2>&1; rc=$?
[ $rc = 1 ] || fail "exit status $rc: $(cat run.log)"
[ "$(q "SELECT status FROM tasks")" = failed ] || fail "garbage output accepted"
[ "$(q "SELECT error_status FROM tasks")" = EFORMAT ] || fail "error status is not EFORMAT: $(q "SELECT error_status, error FROM tasks")"
[ "$(q "SELECT count(*) FROM artifacts")" = 0 ] || fail "an artifact was recorded"
ok "non-JSON output in a json port fails the task with EFORMAT"
[ -z "$(ls .granpipe/tmp)" ] || fail "temporary files left in tmp/"
ok "no temporary files left"
check_store "after garbage"
done_tests
