# The command line: --help everywhere, golden outputs, exit statuses, messages that say what to do.
. "$GP_TEST_SRC/lib.sh"
for cmd in run plan dag status log show lineage results query stages describe verify gc store; do
  "$GP" "$cmd" --help >h.txt 2>&1 || fail "granpipe $cmd --help exited non-zero"
  grep -q "^usage: granpipe $cmd" h.txt || fail "granpipe $cmd --help: $(head -2 h.txt)"
done
ok "every command has --help"
"$GP" --help | grep -q "^  run " || fail "granpipe --help lists no commands"
"$GP" rnu 2>e.txt; [ $? = 2 ] || fail "unknown command exit status"
grep -q "did you mean 'run'" e.txt || fail "no suggestion for 'rnu': $(cat e.txt)"
ok "unknown command gets a suggestion"
"$GP" describe mixture > d.yaml || fail "describe mixture"
sed -e '/^library:/d' -e '/^build_id:/d' d.yaml > d.norm
diff -u "$GP_TEST_SRC/golden/describe_mixture.yaml" d.norm > d.diff || fail "describe mixture differs from the golden file: $(cat d.diff)"
ok "describe mixture matches its golden output"
"$GP" query "SELECT 1" 2>e.txt; [ $? = 2 ] || fail "query without a store should exit 2"
grep -q "run a pipeline first" e.txt || fail "no hint without a store: $(cat e.txt)"
ok "query without a store says what to do"
printf 'name: m\nsweep:\n  c: [0.2, 0.4]\nstages:\n  mix:\n    use: mixture\n    with:\n      R_d: 2\n      R_rho: 3\n      c_l: ${c}\n' > m.yaml
"$GP" run m.yaml >/dev/null 2>&1 || fail "mixture run"
"$GP" results m.yaml --csv | tr -d '\r' > r.csv
diff -u "$GP_TEST_SRC/golden/results_mixture.csv" r.csv > r.diff || fail "results differ from the golden file: $(cat r.diff)"
ok "results --csv matches its golden output"
key=$(q "SELECT key FROM tasks LIMIT 1")
"$GP" show "${key:0:8}" > s.txt || fail "show by prefix"
grep -q "key pre-image" s.txt && grep -q "R_rho" s.txt || fail "show output: $(head -20 s.txt)"
"$GP" show 'mix[c=0.4]' > s2.txt || fail "show by label"
grep -q "closest other result" s2.txt || fail "show does not explain the difference: $(cat s2.txt)"
ok "show by key prefix and by label, with the differing field"
for sql in "INSERT INTO events(kind) VALUES('x')" "DROP TABLE events" "ATTACH DATABASE 'x.db' AS x" "PRAGMA writable_schema=ON" "SELECT load_extension('x')" "CREATE TABLE t(a)" "VACUUM"; do
  "$GP" query "$sql" >/dev/null 2>&1 && fail "query accepted: $sql"
done
[ -e x.db ] && fail "ATTACH created a file"
ok "query refuses every kind of write"
done_tests
