# `granpipe results`: --set selects a variant as plan and run do; an unknown --columns name is an
# error with a suggestion; units in --json and, with --units, as a second CSV header line; whole
# numbers print as integers (a column with a fraction keeps its digits); a pipeline that never
# ran says so with a nonzero exit.
. "$GP_TEST_SRC/lib.sh"
cat > p.yaml <<'Y'
name: res
sweep:
  x: [1, 2.5]
stages:
  toy:
    use: test.toy
    with: { x: "${x}", n: 4 }
Y
cat > other.yaml <<'Y'
name: other
stages:
  o:
    use: test.toy
    with: { x: 9 }
Y
"$GP" run other.yaml >run.log 2>&1 || fail "run other: $(cat run.log)"
"$GP" results p.yaml --csv >out.txt 2>err.txt; rc=$?
[ $rc = 1 ] || fail "results of a pipeline that never ran: exit $rc, expected 1: $(cat out.txt)"
grep -q "pipeline 'res' has no results in the store: none of its 2 tasks has succeeded" err.txt ||
  fail "never ran: $(cat err.txt)"
ok "a pipeline that never ran says so (exit 1)"
"$GP" run p.yaml >run.log 2>&1 || fail "run: $(cat run.log)"
"$GP" results p.yaml --csv >r.csv 2>err.txt || fail "results: $(cat err.txt)"
head -1 r.csv | grep -q "^x,toy.n,toy.sum,toy.x$" || fail "header: $(head -1 r.csv)"
sed -n 2p r.csv | grep -q "^1,4,3,1.0$" || fail "integers: $(cat r.csv)"
sed -n 3p r.csv | grep -q "^2.5,4,3,2.5$" || fail "integers: $(cat r.csv)"
ok "whole-number columns print as integers, a column with a fraction keeps 1.0"
"$GP" results p.yaml --csv --units >u.csv || fail "--units"
sed -n 2p u.csv | grep -q "^,1,1,m$" || fail "units row: $(cat u.csv)"
[ "$(wc -l <u.csv)" = 4 ] || fail "--units: $(cat u.csv)"
"$GP" results p.yaml --json >r.json || fail "--json"
python3 - r.json <<'PY' || fail "json: $(cat r.json)"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["pipeline"] == "res", d
assert d["units"] == {"toy.x": "m", "toy.n": "1", "toy.sum": "1"}, d["units"]
assert d["columns"] == ["x", "toy.n", "toy.sum", "toy.x"], d["columns"]
assert [r["toy.n"] for r in d["rows"]] == [4, 4] and isinstance(d["rows"][0]["toy.n"], int)
assert [r["toy.x"] for r in d["rows"]] == [1.0, 2.5]
PY
ok "units in --json and as a second CSV header with --units"
"$GP" results p.yaml --columns toy.nn >out.txt 2>err.txt; rc=$?
[ $rc = 2 ] || fail "unknown column: exit $rc: $(cat out.txt)"
grep -q "no column 'toy.nn'; did you mean 'toy.n'?" err.txt || fail "no suggestion: $(cat err.txt)"
"$GP" results p.yaml --columns sum 2>err.txt >/dev/null; [ $? = 2 ] || fail "bare metric name accepted"
grep -q "did you mean 'toy.sum'" err.txt || fail "bare name: $(cat err.txt)"
"$GP" results p.yaml --columns 'toy.s*' --csv | head -1 | grep -q "^x,toy.sum$" || fail "glob"
ok "an unknown --columns name is an error with the nearest column"
"$GP" run p.yaml --set toy.n=6 >run.log 2>&1 || fail "run --set: $(cat run.log)"
"$GP" results p.yaml --set toy.n=6 --csv --columns toy.n >s.csv 2>err.txt || fail "--set: $(cat err.txt)"
[ "$(tail -n +2 s.csv | tr '\n' ' ')" = "1,6 2.5,6 " ] || fail "--set results: $(cat s.csv)"
"$GP" results p.yaml --csv --columns toy.n | tail -n +2 | grep -q ",4$" || fail "without --set"
"$GP" results p.yaml --set toy.n=7 >/dev/null 2>err.txt; [ $? = 1 ] || fail "--set variant never ran"
grep -q "with the same --set options" err.txt || fail "--set never ran: $(cat err.txt)"
ok "--set selects the variant's results"
done_tests
