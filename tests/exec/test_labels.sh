# Task arguments (show, lineage, export): a label that names no task lists the labels that match
# it; a label that two runs gave to different tasks is ambiguous and lists them (key, status,
# time) instead of silently taking the newest; a unique label and a key prefix resolve; a quote
# in the argument is an ordinary character.
. "$GP_TEST_SRC/lib.sh"
cat > p.yaml <<'Y'
name: labels
sweep:
  x: [1, 2, 3]
stages:
  heap:
    use: test.toy
    with: { x: "${x}" }
  tumbler:
    use: test.toy
    with: { x: 5, n: 2 }
Y
"$GP" run p.yaml >run.log 2>&1 || fail "run: $(cat run.log)"
"$GP" show heap >out.txt 2>err.txt; rc=$?
[ $rc = 2 ] || fail "show heap: exit $rc, expected 2"
grep -q "no task is labelled 'heap'; 3 labels match" err.txt || fail "show heap: $(cat err.txt)"
for x in 1 2 3; do grep -q "'heap\[x=$x\]'" err.txt || fail "heap[x=$x] not listed: $(cat err.txt)"; done
ok "show heap lists the three heap[...] labels"
"$GP" show tumbler >out.txt 2>err.txt || fail "show tumbler after one run: $(cat err.txt)"
grep -q "^task " out.txt || fail "show tumbler: $(head -3 out.txt)"
"$GP" show 'heap[x=2]' >/dev/null 2>err.txt || fail "show heap[x=2]: $(cat err.txt)"
ok "a label that names one task resolves"
old=$(q "SELECT key FROM tasks WHERE label = 'tumbler'")
"$GP" run p.yaml --set tumbler.n=7 >run2.log 2>&1 || fail "run --set: $(cat run2.log)"
new=$(q "SELECT key FROM tasks WHERE label = 'tumbler' AND key <> '$old'")
[ -n "$new" ] || fail "no second tumbler task"
for cmd in show lineage; do
  "$GP" $cmd tumbler >out.txt 2>err.txt; rc=$?
  [ $rc = 2 ] || fail "$cmd tumbler with two tasks: exit $rc, expected 2 ($(head -3 out.txt))"
  grep -q "label 'tumbler' is ambiguous: 2 tasks have it" err.txt || fail "$cmd: $(cat err.txt)"
  grep -q "give a key prefix" err.txt || fail "$cmd: no hint how to pick: $(cat err.txt)"
  grep -q "^  ${old:0:12}  succeeded" err.txt && grep -q "^  ${new:0:12}  succeeded" err.txt ||
    fail "$cmd: keys and status not listed: $(cat err.txt)"
  grep -q "[0-9]\{4\}-[0-9][0-9]-[0-9][0-9] [0-9:]\{8\}" err.txt || fail "$cmd: no time: $(cat err.txt)"
done
"$GP" export tumbler --xdmf -o t.xdmf >out.txt 2>err.txt && fail "export of an ambiguous label succeeded"
grep -q "ambiguous" err.txt || fail "export: $(cat err.txt)"
ok "show, lineage and export say the label is ambiguous and list the keys with status and time"
"$GP" show "${new:0:8}" >out.txt 2>err.txt || fail "show by prefix: $(cat err.txt)"
grep -q "^task $new" out.txt || fail "prefix resolved to another task: $(head -1 out.txt)"
ok "a key prefix picks one of them"
"$GP" show "x' OR '1'='1" >out.txt 2>err.txt; rc=$?
[ $rc = 2 ] || fail "a quote in a label: exit $rc"
grep -q "no task 'x' OR '1'='1' in the store" err.txt || fail "quoted label: $(cat err.txt)"
ok "a quote in the argument is matched literally"
done_tests
