# `granpipe query` limits: a query that never ends stops at --timeout with a clear message; sorts
# and temporary tables stay in memory (nothing is written to the temporary directory, watched with
# the gp_iofail.so shim counting writes under TMPDIR) and one that needs more than --temp-max MB
# fails with a clear message instead of spilling.
. "$GP_TEST_SRC/lib.sh"
: "${GP_IOFAIL_SO:?}"
export ASAN_OPTIONS=${ASAN_OPTIONS:-}${ASAN_OPTIONS:+:}verify_asan_link_order=0
printf 'name: t\nstages:\n  a:\n    use: test.toy\n' > toy.yaml
"$GP" run toy.yaml >run.log 2>&1 || fail "setup run: $(tail -3 run.log)"
mkdir tmpd
watched() { # run granpipe with TMPDIR=tmpd, counting its writes there into writes.txt
  rm -f writes.txt
  TMPDIR=$PWD/tmpd SQLITE_TMPDIR=$PWD/tmpd GP_IOFAIL_OPS=write,pwrite GP_IOFAIL_PATH=$PWD/tmpd \
    GP_IOFAIL_REPORT=$PWD/writes.txt LD_PRELOAD=$GP_IOFAIL_SO "$GP" "$@"
}
writes() { sed -n 's/^calls=\([0-9]*\).*/\1/p' writes.txt; }

"$GP" query --help | grep -q -- "--timeout SECONDS" || fail "--timeout is not in query --help"
"$GP" query --help | grep -q -- "--temp-max MB" || fail "--temp-max is not in query --help"
forever="WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c) SELECT count(*) FROM c"
t0=$(date +%s.%N)
"$GP" query --timeout 1 "$forever" >q.out 2>q.err; rc=$?
t=$(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.2f", b - a }')
[ "$rc" = 1 ] || fail "an endless recursive query ended with exit $rc: $(cat q.err)"
grep -q "query stopped after 1 s (--timeout SECONDS to allow longer)" q.err || fail "unclear message: $(cat q.err)"
awk -v t="$t" 'BEGIN { exit !(t >= 0.9 && t < 5) }' || fail "the 1 s timeout stopped the query after $t s"
ok "an endless recursive CTE stops after --timeout 1 ($t s) with 'query stopped after 1 s'"
"$GP" query --timeout 0.5 "SELECT count(*) FROM tasks" --csv >q.out 2>q.err || fail "a quick query failed: $(cat q.err)"
[ "$(tail -1 q.out)" = 1 ] || fail "a quick query under a timeout: $(cat q.out)"
"$GP" query --timeout x "SELECT 1" >/dev/null 2>q.err && fail "--timeout x was accepted"
grep -q "takes a number" q.err || fail "unclear --timeout error: $(cat q.err)"
ok "a quick query runs under --timeout 0.5; --timeout x is refused"

big="WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c LIMIT 2000000) SELECT x, printf('%050d', x) FROM c ORDER BY random() LIMIT 1 OFFSET 1999999"
watched query --temp-max 16 "$big" >q.out 2>q.err; rc=$?
[ "$rc" = 1 ] || fail "a 2e6-row sort under --temp-max 16 ended with exit $rc: $(tail -2 q.out) $(cat q.err)"
grep -q "query needs more than 16 MB of temporary space (--temp-max MB to allow more)" q.err || fail "unclear message: $(cat q.err)"
[ "$(writes)" = 0 ] || fail "the query wrote $(writes) times to TMPDIR before failing"
ok "a sort needing more than --temp-max 16 fails with 'query needs more than 16 MB of temporary space', nothing written to TMPDIR"
mid="WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c LIMIT 200000) SELECT x, printf('%050d', x) FROM c ORDER BY random() LIMIT 1 OFFSET 199999"
watched query "$mid" --csv >q.out 2>q.err || fail "a 2e5-row sort failed under the default limits: $(cat q.err)"
[ "$(tail -n +2 q.out | wc -l)" = 1 ] || fail "the 2e5-row sort gave: $(cat q.out)"
[ "$(writes)" = 0 ] || fail "a 2e5-row sort (about 15 MB) wrote $(writes) times to TMPDIR: spilled to disk"
ok "a 2e5-row sort (about 15 MB) succeeds in memory under the default limits, nothing written to TMPDIR"
done_tests
