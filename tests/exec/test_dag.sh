# `granpipe dag FILE`: the planned DAG per node (stage, task count, sweep variables, cached
# count) and per task (--tasks), as text or Graphviz DOT that `dot -Tsvg` renders (where
# graphviz is installed); `granpipe plan` ends with the tasks per stage and an estimate from the
# stored wall time of the nearest task of the same stage (over all its attempts, for a task that
# resumed), or "no estimate".
. "$GP_TEST_SRC/lib.sh"
cat > p.yaml <<'Y'
name: fan
sweep:
  a: [1, 2, 3]
stages:
  src:
    use: test.source
    with: { value: "${a}", tag: 'say "hi"' }
  sum:
    use: test.sink
    needs: { items: src.item }
    over: [a]
  nap:
    use: test.sleep
    with: { seconds: 0.4 }
Y
"$GP" dag p.yaml >dag.txt 2>err.txt || fail "dag: $(cat err.txt)"
grep -q "^  src (test.source): 3 tasks over a$" dag.txt || fail "dag text: $(cat dag.txt)"
grep -q "^      needs src -> items (gathers 3)$" dag.txt || fail "dag edge: $(cat dag.txt)"
ok "dag lists nodes with stage, task count and sweep variables, and the needs edges"
"$GP" plan p.yaml >plan.txt 2>&1 || fail "plan: $(cat plan.txt)"
grep -q "^            test.source *3 *3 *0  no estimate$" plan.txt || fail "plan per stage: $(cat plan.txt)"
grep -q "^estimated cost: no estimate" plan.txt || fail "plan estimate without a store: $(cat plan.txt)"
ok "plan without a store: counts per stage, no estimate"
"$GP" run p.yaml --set 'a=[1, 2]' >run.log 2>&1 || fail "run: $(cat run.log)"
"$GP" dag p.yaml --dot >dag.dot 2>err.txt || fail "dag --dot: $(cat err.txt)"
grep -q '^  n0 \[label="src\\ntest.source\\n3 tasks over a\\n2 cached, 1 to run", fillcolor="#fff3b0"\];$' dag.dot ||
  fail "partly cached node: $(cat dag.dot)"
grep -q '^  n2 \[label="nap\\ntest.sleep\\n1 task\\n1 cached, 0 to run", fillcolor="#c7e9c0"\];$' dag.dot ||
  fail "cached node: $(cat dag.dot)"
grep -q '^  n1 \[.*fillcolor="white"\];$' dag.dot || fail "node to run: $(cat dag.dot)"
grep -q '^  n0 -> n1 \[label="items (gathers 3)", style=bold\];$' dag.dot || fail "edge: $(cat dag.dot)"
"$GP" dag p.yaml --dot --tasks >tasks.dot 2>err.txt || fail "dag --tasks: $(cat err.txt)"
[ "$(grep -c '^    t[0-9]* \[label=' tasks.dot)" = 5 ] || fail "--tasks: $(cat tasks.dot)"
[ "$(grep -c '^  t[0-9]* -> t[0-9]* ' tasks.dot)" = 3 ] || fail "--tasks edges: $(cat tasks.dot)"
grep -q 'label="src\[a=3\]\\n[0-9a-f]\{12\}", fillcolor="white"' tasks.dot || fail "--tasks uncached: $(cat tasks.dot)"
ok "dag --dot colours cached, partly cached and new nodes; --tasks draws every task"
if command -v dot >/dev/null; then
  dot -Tsvg dag.dot >dag.svg 2>err.txt && grep -q "<svg" dag.svg || fail "dot -Tsvg: $(cat err.txt)"
  dot -Tsvg tasks.dot >tasks.svg 2>err.txt && grep -q "<svg" tasks.svg || fail "dot -Tsvg --tasks: $(cat err.txt)"
  [ "$(grep -c 'class="node"' tasks.svg)" = 5 ] || fail "the SVG has not 5 task nodes"
  ok "dot -Tsvg renders both graphs"
else
  echo "skip dot -Tsvg: graphviz is not installed (Debian package graphviz)"
fi
"$GP" plan p.yaml --set nap.seconds=0.5 >plan.txt 2>&1 || fail "plan: $(cat plan.txt)"
wall=$(q "SELECT printf('%.1f', wall_s) FROM tasks WHERE stage = 'test.sleep'")
grep -q "^            test.sleep *1 *1 *0  $wall s (nearest stored task of the stage)$" plan.txt ||
  fail "estimate of the sleep is not the stored wall time $wall s: $(cat plan.txt)"
grep -q "^            test.source *3 *1 *2  " plan.txt || fail "source counts: $(cat plan.txt)"
grep -q "^estimated cost: [0-9.]* s of task time, about [0-9.]* s on [0-9]* cores\?$" plan.txt ||
  fail "estimated cost: $(cat plan.txt)"
ok "plan estimates from the stored wall time of the nearest task ($wall s)"
"$GP" plan p.yaml --set nap.seconds=50 --set nap.tag=7 >plan.txt 2>&1 || fail "plan: $(cat plan.txt)"
grep -q "^            test.sleep *1 *1 *0  no estimate$" plan.txt ||
  fail "a task far in parameters from every stored one was estimated: $(cat plan.txt)"
ok "no estimate from a stored task far in parameters (seconds 50 and tag 7 against 0.4 and 0)"
# A task that resumed: the store's wall time is its last attempt's; the estimate is the time over
# all its attempts, which the stage reports as wall_s.
mkdir resume && cd resume || fail "mkdir"
printf 'name: r\nstages:\n  long:\n    use: test.resume\n    with: { seconds: 2 }\n' >r.yaml
"$GP" run r.yaml >run1.log 2>&1 &
pid=$!
sleep 1.5
kill -INT $pid
wait $pid
"$GP" run r.yaml >run2.log 2>&1 || fail "resume: $(cat run2.log)"
last=$(q "SELECT wall_s FROM tasks WHERE stage = 'test.resume'")
all=$(q "SELECT value FROM metrics WHERE name = 'wall_s'")
awk -v l="$last" -v a="$all" 'BEGIN { exit !(l < 1.5 && a >= 2) }' ||
  fail "last attempt $last s, all attempts $all s"
"$GP" plan r.yaml --set long.seconds=2.1 >plan.txt 2>&1 || fail "plan: $(cat plan.txt)"
grep -q "^            test.resume *1 *1 *0  $(printf '%.1f' "$all") s (nearest stored task of the stage)$" plan.txt ||
  fail "estimate of the resumed task is not its $all s over all attempts: $(cat plan.txt)"
ok "plan estimates a resumed task by its time over all attempts ($all s, the last $last s)"
done_tests
