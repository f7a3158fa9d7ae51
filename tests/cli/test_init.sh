# `granpipe init`: the starter pipeline is commented, plans as written (10 tasks: 3 mixtures, 3
# heaps, 3 bins, 1 fit), is never overwritten without --force, and '-' prints it.
. "$GP_TEST_SRC/../exec/lib.sh"
"$GP" init > o.txt 2>&1 || fail "init: $(cat o.txt)"
[ -f pipeline.yaml ] || fail "init wrote no pipeline.yaml"
[ "$(grep -c '^ *#' pipeline.yaml)" -ge 20 ] || fail "the starter has few comments"
for s in mixture dem.heap bin fitflux; do grep -q "use: $s$" pipeline.yaml || fail "no $s node"; done
"$GP" plan pipeline.yaml > plan.txt 2>&1 || fail "plan of the starter: $(cat plan.txt)"
grep -q "^10 to run, 0 cached" plan.txt || fail "plan says: $(tail -n 3 plan.txt)"
ok "init writes a commented pipeline that plans as written (10 tasks)"
echo "# mine" > mine.yaml
"$GP" init mine.yaml > o.txt 2>&1 && fail "init overwrote an existing file"
grep -q "exists; not overwritten (--force replaces it)" o.txt || fail "message: $(cat o.txt)"
[ "$(cat mine.yaml)" = "# mine" ] || fail "mine.yaml changed"
"$GP" init mine.yaml --force > o.txt 2>&1 || fail "init --force: $(cat o.txt)"
cmp -s mine.yaml pipeline.yaml || fail "--force did not write the starter"
ok "an existing file is kept without --force and replaced with it"
ln -s /nonexistent/target link.yaml
"$GP" init link.yaml > o.txt 2>&1 && fail "init wrote through a symbolic link"
"$GP" init - | cmp -s - pipeline.yaml || fail "init - differs from the file"
ok "init refuses a link and '-' prints the same text"
done_tests
