# Fan-in: one sink task per point of the remaining axes gathers every source along `over`.
. "$GP_TEST_SRC/lib.sh"
cat > p.yaml <<'Y'
name: fan
sweep:
  a: [1, 2, 3]
  b: [10, 20]
stages:
  src:
    use: test.source
    with:
      value: ${a}
      tag: "b${b}"
  sum:
    use: test.sink
    needs: { items: src.item }
    over: [a]
Y
"$GP" run p.yaml >run.log 2>&1 || fail "run failed: $(cat run.log)"
[ "$(q "SELECT count(*) FROM tasks WHERE stage='test.sink'")" = 2 ] || fail "expected 2 sink tasks"
[ "$(q "SELECT group_concat(value, ' ') FROM (SELECT value FROM metrics WHERE name='sum' ORDER BY value)")" = "6.0 6.0" ] || fail "sums: $(q "SELECT label, name, value FROM metrics")"
[ "$(q "SELECT count(*) FROM lineage WHERE stage='test.sink'")" = 6 ] || fail "lineage edges"
ok "fan-in gathers 3 sources per sink"
"$GP" results p.yaml --csv > r.csv || fail "results failed"
head -1 r.csv | grep -q "sum.sum" || fail "results header: $(head -1 r.csv)"
[ "$(wc -l < r.csv)" = 7 ] || fail "results should have 6 rows: $(cat r.csv)"
ok "results: one row per sweep point with the fan-in metrics"
"$GP" lineage "$(q "SELECT key FROM tasks WHERE stage='test.sink' LIMIT 1")" --dot > g.dot || fail "lineage --dot"
grep -q "digraph" g.dot && grep -q -- "->" g.dot || fail "dot output: $(cat g.dot)"
ok "lineage --dot prints a graph"
sed -i 's/a: \[1, 2, 3\]/a: [1, 2, 3, 4]/' p.yaml
"$GP" run p.yaml >run2.log 2>&1 || fail "extended run failed"
[ "$(q "SELECT count(*) FROM events WHERE kind='task_started' AND task_key IN (SELECT key FROM tasks WHERE stage='test.source')")" = 8 ] || fail "extending a by one value should run 2 new sources"
ok "extending the sweep runs only the new sources (and the changed sinks)"
done_tests
