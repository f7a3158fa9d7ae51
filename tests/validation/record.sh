#!/usr/bin/env bash
# scripts/validation-record end to end on tests/validation/mini.yaml (pipelines/validation.yaml
# with quick presets and short runs): a pending record before the run, then a full one whose
# CSV rows name stored tasks, whose doc block carries the same numbers, whose tumbler series
# has one row per bin frame, and whose figures (each report node's, as PNG) the doc shows.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
: "${GP:?GP must name the granpipe binary}"
WS=$(mktemp -d -t gp-vrec.XXXXXX)
trap 'rm -rf "$WS"' EXIT
cd "$WS"
export GRANPIPE_NO_TTY=1
fail() { echo "FAIL: $*" >&2; exit 1; }
printf '# record\n\n<!-- BEGIN record -->\nold\n<!-- END record -->\n\ntail text\n' >doc.md
rec() { GP=$GP "$ROOT/scripts/validation-record" --store "$WS/.granpipe" --pipeline "$ROOT/tests/validation/mini.yaml" --out "$WS/out" --figures "$WS/fig" --doc "$@"; }

# Before any run: a clear refusal, nothing written.
if rec doc.md 2>err.txt; then fail "a record from an empty store"; fi
grep -q "no result" err.txt || fail "no message for an empty store: $(cat err.txt)"
[ ! -e out/values.csv ] || fail "values.csv written from an empty store"

"$GP" run "$ROOT/tests/validation/mini.yaml" -j 2 >run.log 2>&1 || { tail -20 run.log; fail "the mini pipeline failed"; }
rec doc.md >rec.log || fail "the record failed: $(cat rec.log)"
v=out/values.csv
head -n 1 $v | grep -qx "R_d,R_rho,c_bar,node,preset,quantity,value,se,lo,hi,task" || fail "header: $(head -n 1 $v)"
# Every task column is a stored, succeeded key.
for k in $(tail -n +2 $v | cut -d, -f11 | sort -u); do
  s=$("$GP" query "SELECT status FROM tasks WHERE key = '$k'" --csv | tail -n 1)
  [ "$s" = succeeded ] || fail "task $k of values.csv is '$s'"
done
# Both fits with c_eq, its standard error and interval; the fits' values equal `granpipe results`.
for f in fit qfit; do
  row=$(awk -F, -v f=$f '$4 == f && $6 == "c_eq"' $v)
  [ -n "$row" ] || fail "no c_eq row for $f"
  IFS=, read -r rd rr cb node pre q val se lo hi key <<<"$row"
  [ "$rd" = 2 ] && [ "$rr" = 4 ] && [ "$pre" = quick ] || fail "c_eq row labels: $row"
  awk -v a="$lo" -v b="$hi" -v s="$se" 'BEGIN { exit !(a <= b && s > 0) }' || fail "interval/se: $row"
  want=$("$GP" results "$ROOT/tests/validation/mini.yaml" --csv --columns "$f.c_eq" | awk -F, 'NR == 2 { print $NF }')
  awk -v a="$val" -v b="$want" 'BEGIN { d = a - b; exit !(d * d < 1e-24) }' || fail "$f c_eq $val, results $want"
  grep -q "$(printf '%.3f' "$val") | $(printf '%.3f' "$se")" doc.md || fail "doc lacks $f's c_eq $val"
done
# One heap row set per heap task (2 nodes x 2 feeds), with the repose angle in a physical range.
[ "$(awk -F, '$6 == "heap.repose_angle_deg"' $v | wc -l)" = 4 ] || fail "heap rows"
awk -F, '$6 == "heap.repose_angle_deg" && ($7 < 15 || $7 > 45) { exit 1 }' $v || fail "repose angle out of range"
# and its cost: CPU time, peak memory and frame log bytes, positive, also in the doc's table
for q in cpu_s peak_rss_bytes frame_log_bytes; do
  [ "$(awk -F, -v q="heap.$q" '$6 == q && $7 > 0' $v | wc -l)" = 4 ] || fail "heap.$q rows"
done
grep -q "| CPU (min) | peak RSS (MB) | frame log (MB) |" doc.md || fail "no cost columns in the doc"
# The tumbler: c_core in (0, 1), its parameters read from the store, one series row per frame.
row=$(awk -F, '$6 == "c_core"' $v)
IFS=, read -r rd rr cb node pre q val rest <<<"$row"
[ "$rd,$rr,$cb,$pre" = "1.5,4,0.3,quick" ] || fail "tumbler labels: $row"
awk -v c="$val" 'BEGIN { exit !(c > 0 && c < 1) }' || fail "c_core $val"
nf=$("$GP" results "$ROOT/tests/validation/mini.yaml" --csv --columns tbin.nframes | awk -F, 'NR == 2 { print $NF }')
[ "$(($(wc -l <out/tumbler-core.csv) - 1))" -ge "$nf" ] || fail "series rows vs $nf frames"
grep -q "mixed start" doc.md || fail "tumbler init not in the doc"
# The block replaced in place, the text around it kept, nothing left pending.
grep -q "^old$" doc.md && fail "old block kept"
grep -q "^tail text$" doc.md || fail "text after the block lost"
grep -q "not yet in the store: 0\." doc.md || fail "pending count: $(grep 'not yet' doc.md)"
# The figures: both fits, the deposit profiles and sigma-hat of each heap node, the core series;
# every one a PNG that the doc shows by its path relative to the doc.
for f in report-flux-fit-1 report-deposit report-sigma-hat qreport-flux-fit-1 qreport-deposit \
         qreport-sigma-hat treport-tumbler-core; do
  png=fig/validation-$f.png
  [ "$(head -c 8 "$png" | od -An -tx1 | tr -d ' ')" = 89504e470d0a1a0a ] || fail "$png is not a PNG"
  grep -q "^!\[[^]]*\](fig/validation-$f.png)$" doc.md || fail "the doc does not show $png"
done
grep -q "flux fit R_d 2 R_rho 4: c_eq" doc.md || fail "no alt text with the fit: $(grep '^!' doc.md)"
# A report node that is not one, or absent: refused with the report nodes named.
if "$GP" report "$ROOT/tests/validation/mini.yaml" --node fit 2>err.txt; then fail "--node fit"; fi
grep -q "no report node 'fit'; its report nodes: report qreport treport" err.txt ||
  fail "--node fit: $(cat err.txt)"
echo "validation-record: ok"
