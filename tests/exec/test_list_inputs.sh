# A `needs:` list on a MANY port: every entry reaches the stage, in order, and the key, the
# lineage view, `show` and `lineage --dot` agree on the same inputs.
. "$GP_TEST_SRC/lib.sh"
cat > p.yaml <<'Y'
name: lists
sweep:
  a: [1, 2, 3]
stages:
  many:
    use: test.source
    with: { value: ${a} }
  one:
    use: test.source
    with: { value: 100 }
  sum:
    use: test.sink
    needs: { items: [many.item, one.item] }
    over: [a]
Y
"$GP" run p.yaml >run.log 2>&1 || fail "run failed: $(cat run.log)"
[ "$(q "SELECT value FROM metrics WHERE label='sum' AND name='count'")" = 4.0 ] ||
  fail "the sink saw $(q "SELECT value FROM metrics WHERE label='sum' AND name='count'") inputs, expected 4"
[ "$(q "SELECT value FROM metrics WHERE label='sum' AND name='sum'")" = 106.0 ] ||
  fail "sum $(q "SELECT value FROM metrics WHERE label='sum' AND name='sum'"), expected 1+2+3+100"
ok "the stage receives every entry of the list (3 swept sources and the fixed one)"
order=$(q "SELECT group_concat(input_label, ' ') FROM (SELECT input_label FROM lineage WHERE label='sum' AND port='items' ORDER BY idx)")
[ "$order" = "many[a=1] many[a=2] many[a=3] one" ] || fail "lineage order: '$order'"
ok "lineage records all 4 inputs in the order written"
key=$(q "SELECT key FROM tasks WHERE label='sum'")
pre=$(q "SELECT json_extract(preimage, '\$.inputs.items') FROM tasks WHERE label='sum'" | tr -d '"[]' | tr ',' ' ')
lin=$(q "SELECT group_concat(input_key, ' ') FROM (SELECT input_key FROM lineage WHERE label='sum' ORDER BY idx)")
[ -n "$pre" ] && [ "$pre" = "$lin" ] || fail "the key hashes '$pre' but lineage has '$lin'"
ok "the key's pre-image and the lineage name the same 4 inputs"
"$GP" show sum >show.log 2>&1 || fail "show failed: $(cat show.log)"
[ "$(grep -c -E 'many\[a=[123]\]|  one ' show.log)" -ge 4 ] || fail "show lists fewer than 4 inputs: $(cat show.log)"
"$GP" lineage sum --dot >g.dot || fail "lineage --dot failed"
[ "$(grep -c -- '->' g.dot)" = 4 ] || fail "lineage --dot has $(grep -c -- '->' g.dot) edges, expected 4: $(cat g.dot)"
ok "show and lineage --dot show the 4 inputs"
done_tests
