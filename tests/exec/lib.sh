# lib.sh: shared helpers of the executor tests. Each test runs in a fresh workspace and stops at
# the first failed check with a message; the last line is the "N passed, N failed" summary.
set -u
WS=$(mktemp -d -t gp-exec.XXXXXX)
cd "$WS" || exit 1
export GRANPIPE_NO_TTY=1 GRANPIPE_KILL_GRACE=${GRANPIPE_KILL_GRACE:-1}
PASSED=0
trap 'rm -rf "$WS"' EXIT
fail() { echo "FAIL: $*"; echo "--- workspace $WS"; ls -la "$WS" .granpipe 2>/dev/null | head -20; echo "$PASSED passed, 1 failed"; trap - EXIT; exit 1; }
ok() { echo "ok   $*"; PASSED=$((PASSED + 1)); }
done_tests() { echo "$PASSED passed, 0 failed"; }
q() { "$GP" query "$1" --csv | tail -n +2 | tr -d '\r'; }
# check_store: the invariants that must hold after any run, however it ended
check_store() {
  [ "$(sqlite3 .granpipe/store.db 'PRAGMA integrity_check')" = ok ] || fail "integrity_check: $1"
  "$GP" verify >verify.log 2>&1 || fail "verify ($1): $(cat verify.log)"
  local dup; dup=$(q "SELECT count(*) FROM (SELECT task_key FROM events WHERE kind='task_succeeded' GROUP BY task_key HAVING count(*) > 1)")
  [ "$dup" = 0 ] || fail "a succeeded task ran again ($1): $dup keys with several task_succeeded"
}
