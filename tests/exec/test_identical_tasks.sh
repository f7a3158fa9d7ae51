# Points with equal pre-images are one task: two equal nodes, a sweep point equal to a fixed
# node, and sweep values that round alike are planned once, run once (at any -j), and share their
# outputs; every label resolves to the task; `verify` flags a key that succeeded twice in a run.
. "$GP_TEST_SRC/lib.sh"
cat > twin.yaml <<'Y'
name: twin
stages:
  a: { use: test.source, with: { value: 7 } }
  b: { use: test.source, with: { value: 7 } }
  sa: { use: test.sink, needs: { items: a.item } }
  sb: { use: test.sink, needs: { items: b.item }, with: { scale: 2 } }
Y
"$GP" plan twin.yaml >plan.log 2>&1 || fail "plan failed: $(cat plan.log)"
grep -q "3 tasks in 4 nodes" plan.log || fail "plan: $(head -1 plan.log)"
for j in 1 2; do
  rm -rf .granpipe
  "$GP" run twin.yaml -j $j >run.log 2>&1 || fail "-j $j: run failed: $(cat run.log)"
  "$GP" run twin.yaml -j $j >run2.log 2>&1 || fail "-j $j: second run failed: $(cat run2.log)"
  [ "$(q "SELECT count(*) FROM events WHERE kind='task_started' AND task_key IN (SELECT key FROM labels WHERE label='a')")" = 1 ] ||
    fail "-j $j: the shared task started more than once"
  grep -q "0 ran, 3 cached" run2.log || fail "-j $j: the re-run was not all cached: $(tail -n 1 run2.log)"
  check_store "-j $j"
done
ok "two equal nodes: one task, run once at -j 1 and -j 2, the re-run cached"
[ "$(q "SELECT count(DISTINCT key) FROM labels WHERE label IN ('a', 'b')")" = 1 ] || fail "labels a and b name different keys"
"$GP" show b >show.log 2>&1 || fail "show b: $(cat show.log)"
"$GP" show a >/dev/null 2>&1 || fail "label a does not resolve"
[ "$(q "SELECT value FROM metrics WHERE label='sb' AND name='sum'")" = 14.0 ] || fail "sb did not read the shared output"
"$GP" results twin.yaml --csv >r.csv || fail "results failed"
grep -q "a.value" r.csv && grep -q "b.value" r.csv || fail "results lack a column of a node sharing the task: $(head -1 r.csv)"
ok "both labels resolve to it, and downstream and results see it through either node"

cat > point.yaml <<'Y'
name: point
sweep:
  a: [1, 2, 3]
stages:
  fixed: { use: test.source, with: { value: 2 } }
  swept: { use: test.source, with: { value: ${a} } }
  sum: { use: test.sink, needs: { items: [swept.item, fixed.item] }, over: [a] }
Y
"$GP" run point.yaml -j 2 >run.log 2>&1 || fail "sweep point equal to a fixed node: $(cat run.log)"
[ "$(q "SELECT value FROM metrics WHERE label='sum' AND name='count'")" = 4.0 ] || fail "the sink lost an entry"
[ "$(q "SELECT value FROM metrics WHERE label='sum' AND name='a_sum'")" = 6.0 ] ||
  fail "the entries' sweep values: a_sum $(q "SELECT value FROM metrics WHERE label='sum' AND name='a_sum'"), expected 1+2+3"
ok "a sweep point equal to a fixed node: one task, the fan-in reads the point's own sweep value"

cat > round.yaml <<'Y'
name: round
sweep:
  a: [1.0, 1.00000000000000001, 2]
stages:
  src: { use: test.source, with: { value: ${a} } }
Y
if "$GP" plan round.yaml >plan.log 2>&1; then
  "$GP" run round.yaml -j 2 >run.log 2>&1 || fail "values that round alike: $(cat run.log)"
  [ "$(q "SELECT count(*) FROM tasks WHERE stage='test.source' AND key IN (SELECT key FROM labels WHERE label LIKE 'src[%')")" = 2 ] ||
    fail "values that round alike: $(q "SELECT label FROM labels")"
  ok "sweep values that round to one number: one task"
else
  grep -q "round.yaml:3:" plan.log || fail "values that round alike: no positioned error: $(cat plan.log)"
  ok "sweep values that round to one number: refused with a position"
fi

key=$(q "SELECT key FROM labels WHERE label='fixed'")
sqlite3 .granpipe/store.db "INSERT INTO events(time, run_id, kind, task_key, payload) SELECT time, run_id, kind, task_key, payload FROM events WHERE kind='task_succeeded' AND task_key='$key'"
"$GP" verify >verify.log 2>&1 && fail "verify passed a key that succeeded twice in one run"
grep -q "succeeded 2 times" verify.log || fail "verify: $(cat verify.log)"
ok "verify flags a key that succeeded twice in one run"
done_tests
