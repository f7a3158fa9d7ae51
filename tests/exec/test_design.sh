# granpipe design over a stored contours table: a 5 x 5 (R_d, R_rho) sweep of test.fit points
# sampled from an analytic A, B surface (tests/stages/test_fit.c) fans in to a contours stage;
# the design queries (R_d for (R_rho, c), c_eq for (R_d, R_rho), the minimum-segregation R_d) are
# checked against the roots of the analytic surface itself, queries outside the data must fail
# with a message and exit status 2, and --from picks the table of the pipeline it names. Every
# answer names its method; with an iso_cubic table, R_d comes from the level's cubic through
# (1, 1); with no table at all, design names the pipeline to run.
. "$GP_TEST_SRC/lib.sh"
# The analytic surface of test.fit (same formula) and its reference roots, in POSIX awk.
AN='
function fA(d, r,  a, b) { a = log(d); b = log(r); return 0.3*a - 0.05*b + 0.04*a*a - 0.02*a*b }
function fB(d, r,  a, b) { a = log(d); b = log(r); return -0.05*a - 0.25*b + 0.03*b*b }
function ceq(d, r,  A, B) { A = fA(d, r); B = fB(d, r)
  if (A * (A + B) < 0) return 1 + A / B; return A > 0 ? 0 : 1 }
function p2(d, r,  A, B) { A = fA(d, r); B = fB(d, r); return A*A/30 + A*B/30 + B*B/105 }
function dp2(d, r,  h) { h = 1e-6; return (p2(d + h, r) - p2(d - h, r)) / (2 * h) }
function g(mode, d, r, c) { return mode == 1 ? ceq(d, r) - c : dp2(d, r) }
# first sign change of g in R_d on [lo, hi] (mode 1: c_eq = c; mode 0: dPhibar2/dR_d from - to +)
function root(mode, r, c, lo, hi,  k, x0, x1, f0, f1, m, fm, it) {
  x0 = lo; f0 = g(mode, x0, r, c)
  for (k = 1; k <= 400; k++) {
    x1 = lo + (hi - lo) * k / 400; f1 = g(mode, x1, r, c)
    if ((mode == 1 && (f0 < 0) != (f1 < 0)) || (mode == 0 && f0 < 0 && f1 >= 0)) {
      for (it = 0; it < 100; it++) { m = 0.5 * (x0 + x1); fm = g(mode, m, r, c)
        if ((fm < 0) == (f0 < 0)) { x0 = m; f0 = fm } else x1 = m }
      return 0.5 * (x0 + x1) }
    x0 = x1; f0 = f1 }
  return "none" }'
an() { awk "$AN BEGIN { printf \"%.9g\\n\", $1 }"; }
# within V REF TOL: |V - REF| <= TOL
within() { awk -v v="$1" -v r="$2" -v t="$3" 'BEGIN { d = v - r; if (d < 0) d = -d; exit !(d <= t) }'; }
# Tolerances: the interpolation error of the TPS surface through this 5 x 5 grid at the queried
# points is measured at <= 5e-4 in R_d, 7e-4 in c_eq and 4e-4 in the minimum-segregation R_d
# (answers are printed to 1e-4); the tolerances allow about ten times that. Separately, the stated
# uncertainty must cover the error (|error| <= 2 se; se ~ 0.02-0.08 from se_A = se_B = 0.01).
TOL_RD=0.005 TOL_C=0.005 TOL_MIN=0.005

# no table yet: the message names a pipeline that makes one
"$GP" design --R-rho 2.5 --c 0.2 >o.txt 2>e.txt; [ $? = 2 ] || fail "design without a table should exit 2"
grep -qF "granpipe run pipelines/phase-diagram-demo.yaml" e.txt || fail "no-table message names no pipeline: $(cat e.txt)"
[ -f "$GP_TEST_SRC/../../pipelines/phase-diagram-demo.yaml" ] || fail "the pipeline the message names does not exist"
ok "design without a contours table names pipelines/phase-diagram-demo.yaml"

cat > d.yaml <<'Y'
name: design-analytic
sweep:
  R_d: [1.0, 1.5, 2.0, 2.5, 3.0]
  R_rho: [1, 2, 3, 4, 5]
stages:
  fit:
    use: test.fit
    with: { R_d: ${R_d}, R_rho: ${R_rho}, se: 0.01 }
  map:
    use: contours
    needs: { fit: fit.fit }
    over: [R_d, R_rho]
Y
"$GP" run d.yaml -j 2 >run.log 2>&1 || fail "run failed: $(cat run.log)"
[ "$(q "SELECT count(*) FROM tasks WHERE stage='contours' AND status='succeeded'")" = 1 ] || fail "no contours task"
[ "$(q "SELECT value FROM metrics WHERE stage='contours' AND name='n_points'")" = 25.0 ] || fail "n_points: $(q "SELECT name, value FROM metrics WHERE stage='contours'")"
MAPKEY=$(q "SELECT key FROM tasks WHERE stage='contours'")
ok "25 analytic fits -> one stored contours table"

"$GP" design --help >h.txt 2>&1 || fail "design --help exited non-zero"
grep -q "^usage: granpipe design" h.txt && grep -q -- "--R-rho Y --c C" h.txt && grep -q -- "--R-d X --R-rho Y" h.txt \
  && grep -q -- "--min-seg --R-rho Y" h.txt && grep -q -- "--from PIPELINE" h.txt || fail "design --help: $(cat h.txt)"
ok "design --help lists the three queries and --from"

# R_d for (R_rho, c): three rows, against the analytic root
for rc in "3 0.5" "2.5 0.3" "4 0.4"; do
  set -- $rc
  "$GP" design --R-rho "$1" --c "$2" --from d.yaml >o.txt 2>e.txt || fail "design --R-rho $1 --c $2: $(cat e.txt)"
  grep -q "^model: tps over R_d 1..3, R_rho 1..5 (contours task ${MAPKEY:0:12})" o.txt || fail "model line: $(cat o.txt)"
  grep -q "^method: tps (c_eq = 1 + A/B of the tps surfaces" o.txt || fail "no method line: $(cat o.txt)"
  read -r Rd se <<<"$(sed -n 's/^R_d = \([0-9.]*\) +- \([0-9.]*\)  for c_eq = .*/\1 \2/p' o.txt)"
  [ -n "${se:-}" ] || fail "no R_d answer: $(cat o.txt)"
  ref=$(an "root(1, $1, $2, 1.0001, 3)")
  within "$Rd" "$ref" "$TOL_RD" || fail "R_rho $1, c $2: R_d $Rd, analytic $ref (tolerance $TOL_RD)"
  awk -v s="$se" 'BEGIN { exit !(s > 0 && s < 0.5) }' || fail "R_rho $1, c $2: se(R_d) = $se"
  within "$Rd" "$ref" "$(awk -v s="$se" 'BEGIN { print 2 * s }')" || fail "R_rho $1, c $2: R_d $Rd +- $se does not cover the analytic $ref"
  echo "     R_rho $1, c $2: R_d $Rd +- $se, analytic $ref"
  # the inverse query at that R_d gives c back (round trip on the interpolant)
  "$GP" design --R-d "$Rd" --R-rho "$1" --from d.yaml >o2.txt 2>e.txt || fail "design --R-d $Rd --R-rho $1: $(cat e.txt)"
  c=$(sed -n 's/^c_eq = \([0-9.]*\) +- .* (interior)$/\1/p' o2.txt)
  within "${c:-x}" "$2" 0.0006 || fail "round trip R_rho $1: c $2 -> R_d $Rd -> c_eq '$c': $(cat o2.txt)"
done
ok "R_d for (R_rho, c) matches the analytic surface within $TOL_RD and 2 se; the inverse returns c"

# the same fits with iso_cubic as the primary method: R_d from the level's cubic through (1, 1)
# fitted to the tps c_eq contour. The fitted line differs from the tps contour by its residuals:
# measured within 5e-4 of the analytic root; the tolerance is 0.01.
sed -e 's/design-analytic/design-iso/' -e 's/over: \[R_d, R_rho\]/over: [R_d, R_rho]\n    with: { method: iso_cubic }/' d.yaml > iso.yaml
"$GP" run iso.yaml -j 2 >run3.log 2>&1 || fail "iso_cubic run failed: $(cat run3.log)"
for rc in "3 0.5" "2.5 0.3"; do
  set -- $rc
  "$GP" design --R-rho "$1" --c "$2" --from iso.yaml >o.txt 2>e.txt || fail "iso_cubic design --R-rho $1 --c $2: $(cat e.txt)"
  grep -q "^model: iso_cubic over R_d 1..3, R_rho 1..5" o.txt || fail "iso_cubic model line: $(cat o.txt)"
  grep -q "^method: iso_cubic (R_rho - 1 cubic in R_d - 1 through (1, 1), fitted to [0-9]* contour points" o.txt \
    || fail "iso_cubic method line: $(cat o.txt)"
  Rd=$(sed -n 's/^R_d = \([0-9.]*\) +- .*/\1/p' o.txt)
  ref=$(an "root(1, $1, $2, 1.0001, 3)")
  within "${Rd:-x}" "$ref" 0.01 || fail "iso_cubic R_rho $1, c $2: R_d '$Rd', analytic $ref (tolerance 0.01)"
  echo "     iso_cubic R_rho $1, c $2: R_d $Rd, analytic $ref"
done
"$GP" design --R-d 2 --R-rho 3 --from iso.yaml >o.txt 2>e.txt || fail "iso_cubic --R-d: $(cat e.txt)"
grep -q "^method: tps (c_eq = 1 + A/B of the tps surfaces of A and B, the surface the iso_cubic" o.txt || fail "iso_cubic --R-d method: $(cat o.txt)"
ok "iso_cubic tables: R_d from the fitted cubic within 0.01 of the analytic root; answers name their method"

# c_eq for (R_d, R_rho) at points off the grid
for p in "2 3" "1.7 4.2" "2.3 2.6"; do
  set -- $p
  "$GP" design --R-d "$1" --R-rho "$2" --from d.yaml >o.txt 2>e.txt || fail "design --R-d $1 --R-rho $2: $(cat e.txt)"
  read -r c se <<<"$(sed -n 's/^c_eq = \([0-9.]*\) +- \([0-9.]*\) at R_d = .* (interior)$/\1 \2/p' o.txt)"
  [ -n "${se:-}" ] || fail "no interior c_eq answer: $(cat o.txt)"
  ref=$(an "ceq($1, $2)")
  within "$c" "$ref" "$TOL_C" || fail "c_eq($1, $2) = $c, analytic $ref (tolerance $TOL_C)"
  awk -v s="$se" -v c="$c" -v r="$ref" 'BEGIN { d = c - r; if (d < 0) d = -d; exit !(s > 0 && s < 0.2 && d <= 2 * s) }' \
    || fail "c_eq($1, $2) = $c +- $se does not cover the analytic $ref"
  echo "     R_d $1, R_rho $2: c_eq $c +- $se, analytic $ref"
done
ok "c_eq for (R_d, R_rho) matches the analytic surface within $TOL_C and 2 se"

# minimum-segregation R_d on three rows
for r in 2 3 4; do
  "$GP" design --min-seg --R-rho "$r" --from d.yaml >o.txt 2>e.txt || fail "design --min-seg --R-rho $r: $(cat e.txt)"
  read -r Rd p <<<"$(sed -n 's/^minimum segregation at R_d = \([0-9.]*\) (Phibar^2 = \([0-9.e+-]*\)) for R_rho = .*/\1 \2/p' o.txt)"
  [ -n "${p:-}" ] || fail "no minimum-segregation answer: $(cat o.txt)"
  ref=$(an "root(0, $r, 0, 1.0001, 3)")
  pref=$(an "p2(root(0, $r, 0, 1.0001, 3), $r)")
  within "$Rd" "$ref" "$TOL_MIN" || fail "min-seg R_rho $r: R_d $Rd, analytic $ref (tolerance $TOL_MIN)"
  within "$p" "$pref" "$(awk -v r="$pref" 'BEGIN { print 0.01 * r }')" \
    || fail "min-seg R_rho $r: Phibar^2 $p, analytic $pref (tolerance 1%)"
  echo "     R_rho $r: minimum segregation R_d $Rd (Phibar^2 $p), analytic $ref ($pref)"
done
ok "minimum-segregation R_d (and its Phibar^2) match the analytic dPhibar^2/dR_d = 0 within $TOL_MIN (1%)"

# outside the data: a message naming the data's range, exit status 2, no answer
expect_fail() { # expect_fail "MESSAGE" ARGS...
  local msg=$1; shift
  "$GP" design "$@" --from d.yaml >o.txt 2>e.txt; local st=$?
  [ "$st" = 2 ] || fail "design $*: exit status $st, expected 2 ($(cat o.txt e.txt))"
  grep -qF -- "$msg" e.txt || fail "design $*: message '$(cat e.txt)' lacks '$msg'"
  grep -q "^R_d = \|^c_eq = \|^minimum segregation" o.txt && fail "design $* printed an answer: $(cat o.txt)"
  return 0
}
expect_fail "R_rho = 7 is outside the data (R_d 1..3, R_rho 1..5)" --R-rho 7 --c 0.5
# analytic c_eq >= 0.257 on the whole row R_rho = 4.5 inside R_d <= 3
expect_fail "c_eq = 0.1 is not reached at R_rho = 4.5 inside the data (R_d 1..3, R_rho 1..5)" --R-rho 4.5 --c 0.1
expect_fail "(R_d, R_rho) = (4, 3) is outside the data (R_d 1..3, R_rho 1..5)" --R-d 4 --R-rho 3
expect_fail "(R_d, R_rho) = (2, 0.5) is outside the data" --R-d 2 --R-rho 0.5
expect_fail "R_rho = 6 is outside the data (1..5)" --min-seg --R-rho 6
expect_fail "--c must be in (0, 1)" --R-rho 3 --c 1.5
"$GP" design --R-rho 3 --c 0.5 --min-seg >o.txt 2>e.txt; [ $? = 2 ] || fail "two queries at once should exit 2"
grep -q "^usage: granpipe design" e.txt || fail "two queries at once: no usage ($(cat e.txt))"
ok "queries outside the data fail with the data's range and exit status 2"

# --from: another contours table, stored later, is the default; --from still picks d.yaml's
cat > small.yaml <<'Y'
name: design-small
sweep:
  R_d: [1.0, 1.5, 2.0]
  R_rho: [1, 2, 3]
stages:
  fit:
    use: test.fit
    with: { R_d: ${R_d}, R_rho: ${R_rho} }
  small_map:
    use: contours
    needs: { fit: fit.fit }
    over: [R_d, R_rho]
Y
"$GP" run small.yaml >run2.log 2>&1 || fail "second run failed: $(cat run2.log)"
"$GP" design --R-d 2.5 --R-rho 3 >o.txt 2>e.txt; [ $? = 2 ] || fail "the latest table (R_d 1..2) should not cover R_d 2.5: $(cat o.txt)"
grep -qF "(R_d 1..2, R_rho 1..3)" e.txt || fail "latest table: $(cat e.txt)"
"$GP" design --R-d 2.5 --R-rho 3 --from d.yaml >o.txt 2>e.txt || fail "--from d.yaml: $(cat e.txt)"
grep -q "(contours task ${MAPKEY:0:12})" o.txt || fail "--from d.yaml used another table: $(cat o.txt)"
"$GP" design --R-d 1.5 --R-rho 2.5 --from small.yaml >o.txt 2>e.txt || fail "--from small.yaml: $(cat e.txt)"
grep -q "^model: tps over R_d 1..2, R_rho 1..3" o.txt || fail "--from small.yaml: $(cat o.txt)"
printf 'name: nomap\nstages:\n  f:\n    use: test.fit\n' > nomap.yaml
"$GP" design --R-rho 3 --c 0.5 --from nomap.yaml >o.txt 2>e.txt; [ $? = 2 ] || fail "--from a pipeline without contours"
grep -qF "pipeline 'nomap.yaml' has no contours stage" e.txt || fail "no-contours message: $(cat e.txt)"
sed -e 's/design-analytic/design-later/' -e 's/2.5, 3.0]/2.5, 3.0, 3.5]/' d.yaml > later.yaml
"$GP" design --R-rho 3 --c 0.5 --from later.yaml >o.txt 2>e.txt; [ $? = 2 ] || fail "--from a pipeline not run yet"
grep -qF "has no contours result in the store yet; run it first (granpipe run later.yaml)" e.txt || fail "not-run message: $(cat e.txt)"
ok "--from picks the named pipeline's table; the latest is the default; clear errors otherwise"
check_store "after the design queries"
# a contours table behind a link in the store is not read (tests/exec/test_links.sh for the rest)
P=$(q "SELECT a.path FROM artifacts a WHERE a.stage = 'contours' AND a.key = '$MAPKEY'")
XX=$(dirname "$P"); mv ".granpipe/$XX" outside-xx && ln -s "$PWD/outside-xx" ".granpipe/$XX"
"$GP" design --R-d 2.5 --R-rho 3 --from d.yaml >o.txt 2>e.txt; [ $? = 2 ] || fail "design read a table through a link: $(cat o.txt)"
grep -qF "$XX is a symbolic link; a store never follows links out of itself" e.txt || fail "link message: $(cat e.txt)"
rm ".granpipe/$XX" && mv outside-xx ".granpipe/$XX"
ok "design refuses a contours table behind a link in the store"
done_tests
