# A same-size damaged object (bytes overwritten in place) is never reused or kept, however its
# file was made to look untouched afterwards: chmod, mtime restored with touch -d, or replaced by
# a `cp -p` copy. The next run recomputes its task, downstream reads good bytes, and `run
# --verify-cache` (of that pipeline or of another) or `verify --repair` leave a store that verify
# finds clean.
. "$GP_TEST_SRC/lib.sh"
cat > src.yaml <<'Y'
name: dmg
stages:
  src: { use: test.source, with: { value: 3, tag: t } }
Y
# the source and a sink with scale $1 (a new sink task each time: it reads the source's object)
with_sink() {
  cp src.yaml sink.yaml
  printf '  sum: { use: test.sink, needs: { items: src.item }, with: { scale: %s } }\n' "$1" >>sink.yaml
}
obj() { echo ".granpipe/$(q "SELECT path FROM artifacts WHERE stage='test.source'")"; }
src_runs() { q "SELECT count(*) FROM events WHERE kind='task_started' AND task_key IN (SELECT key FROM tasks WHERE stage='test.source')"; }
# overwrite the value digit in place: same size, same inode
flip() { chmod u+w "$1"; python3 - "$1" <<'P'
import sys
p = sys.argv[1]
with open(p, 'r+b') as f:
    b = f.read(); i = b.index(b'3'); f.seek(i); f.write(b'4')
P
}
good=$(printf '{"value": 3, "tag": "t"}\n')
"$GP" run src.yaml >run.log 2>&1 || fail "first run: $(cat run.log)"
o=$(obj)
[ "$(cat "$o")" = "$good" ] || fail "unexpected source output: $(cat "$o")"
mt=$(stat -c %y "$o")

# expect_repaired NAME SCALE: the next run recomputes the source, the new sink sums good bytes
expect_repaired() {
  local before; before=$(src_runs)
  with_sink "$2"
  "$GP" run sink.yaml >run.log 2>&1 || fail "$1: run failed: $(cat run.log)"
  [ "$(src_runs)" = $((before + 1)) ] || fail "$1: the damaged source was reused, not recomputed"
  local sum; sum=$(q "SELECT value FROM metrics WHERE name='sum' AND key=(SELECT key FROM tasks WHERE stage='test.sink' ORDER BY last_seq DESC LIMIT 1)")
  [ "$sum" = "$((3 * $2)).0" ] || fail "$1: downstream read bad bytes: sum $sum, want $((3 * $2)).0"
  [ "$(cat "$o")" = "$good" ] || fail "$1: the object still holds damaged bytes"
  "$GP" verify >verify.log 2>&1 || fail "$1: verify: $(cat verify.log)"
}

flip "$o"; chmod 444 "$o"
expect_repaired "chmod" 1
ok "damaged in place then chmod 444: recomputed, downstream reads good bytes, verify clean"

flip "$o"; chmod 444 "$o"; touch -d "$mt" "$o"
expect_repaired "touch -d" 2
ok "damaged in place, mtime restored with touch -d: recomputed, downstream good, verify clean"

cp -p "$o" bad; flip bad; chmod 444 bad; touch -d "$mt" bad
rm -f "$o"; cp -p bad "$o"
expect_repaired "cp -p" 3
ok "replaced by a cp -p copy of damaged bytes: recomputed, downstream good, verify clean"

# --verify-cache, then a plain run: the store ends clean (results-trust case 2)
flip "$o"; chmod 444 "$o"; touch -d 2020-01-01 "$o"
"$GP" run src.yaml --verify-cache >run.log 2>&1 || fail "--verify-cache run: $(cat run.log)"
"$GP" run src.yaml >run.log 2>&1 || fail "run after --verify-cache: $(cat run.log)"
"$GP" verify >verify.log 2>&1 || fail "verify after --verify-cache: $(cat verify.log)"
[ "$(cat "$o")" = "$good" ] || fail "--verify-cache left damaged bytes"
ok "run --verify-cache repairs a same-size damaged object; verify clean"


# verify --repair: removes it, marks its task to run again, says so; then run and verify clean
flip "$o"; chmod 444 "$o"; touch -d "$mt" "$o"
"$GP" verify >verify.log 2>&1 && fail "verify missed the damage: $(cat verify.log)"
"$GP" verify --repair >repair.log 2>&1 || fail "verify --repair: $(cat repair.log)"
grep -q "^repaired: .*corrupt.*removed; 1 task will run again" repair.log || fail "repair output: $(cat repair.log)"
grep -q "1 problem, 1 repaired" repair.log || fail "repair summary: $(cat repair.log)"
[ ! -e "$o" ] || fail "verify --repair left the damaged object"
[ "$(q "SELECT reusable FROM tasks WHERE stage='test.source'")" = 0 ] || fail "the repaired task is still a cache hit"
"$GP" verify >verify.log 2>&1 || fail "verify right after --repair: $(cat verify.log)"
expect_repaired "verify --repair" 4
ok "verify --repair removes the damaged object and its task runs again; verify clean"

# --verify-cache of another pipeline: the damaged object is not this run's, yet it is removed
# (its task runs again when its own pipeline runs) and verify finds the store clean
printf 'name: other\nstages:\n  o: { use: test.source, with: { value: 5, tag: u } }\n' >other.yaml
flip "$o"; chmod 444 "$o"; touch -d 2020-01-01 "$o"
"$GP" run other.yaml --verify-cache >run.log 2>&1 || fail "--verify-cache of another pipeline: $(cat run.log)"
grep -q "verify-cache: .*corrupt.*removed" run.log || fail "--verify-cache said nothing of the damage: $(cat run.log)"
[ ! -e "$o" ] || fail "--verify-cache of another pipeline left the damaged object"
"$GP" verify >verify.log 2>&1 || fail "verify after --verify-cache of another pipeline: $(cat verify.log)"
"$GP" run src.yaml >run.log 2>&1 && [ "$(cat "$o")" = "$good" ] || fail "src.yaml after the repair: $(cat run.log)"
ok "run --verify-cache removes a damaged object of another pipeline's task; verify clean; it reruns"
done_tests
