# docs/python.md's recipes: every fenced ```python block runs, each in a fresh interpreter, in a
# workspace whose store holds a tiny run of the quickstart's shape (a tumbler and a two-point
# heap sweep over c_bar, written as pipelines/quickstart.yaml with tiny parameters), with
# granpipe on PATH; a block passes when it exits 0 (the blocks assert what they read). Needs a
# python3 with h5py and pandas (Debian: python3-h5py, python3-pandas); skips with a message
# without them.
. "$GP_TEST_SRC/lib.sh"
DOC="$GP_TEST_SRC/../../docs/python.md"
[ -f "$DOC" ] || fail "no $DOC"
# Debian's packages live in the system python3, which a python3 earlier on PATH may shadow
PY=
for py in python3 /usr/bin/python3; do
  "$py" -c 'import h5py, pandas, numpy' 2>/dev/null && { PY=$py; break; }
done
if [ -z "$PY" ]; then
  echo "skipped: no python3 with h5py and pandas (Debian: apt-get install python3-h5py python3-pandas)"
  done_tests
  exit 0
fi
export PATH="$(dirname "$GP"):$PATH"
mkdir -p pipelines
cat > pipelines/quickstart.yaml <<'Y'
name: quickstart
sweep:
  c_bar: [0.25, 0.5]
stages:
  tmix:
    use: mixture
    with: { d_l: 3.0e-3, R_d: 1.5, R_rho: 4, c_l: 0.3 }
  tumbler:
    use: dem.tumbler
    needs: { species: tmix.species }
    with: { r0: 0.015, L_y: 0.012, rpm: 20, rotations: 0.02, settle: 0.05, frame_dt: 0.02 }
    resources: { threads: 1 }
  mix:
    use: mixture
    with: { d_l: 3.0e-3, R_d: 1.5, R_rho: 4, c_l: ${c_bar} }
  heap:
    use: dem.heap
    needs: { species: mix.species }
    with: { W: 0.04, W_f: 0.01, T: 0.0075, q: 2.4e-4, duration: 0.3, freeze_depth: 0.012,
            feed_gap: 0.008, frame_dt: 0.05 }
    resources: { threads: 1 }
Y
granpipe run pipelines/quickstart.yaml -j 2 >run.log 2>&1 || fail "tiny quickstart: $(cat run.log)"
ok "a tiny quickstart-shaped store ($(tail -1 run.log))"
"$PY" - "$DOC" <<'PY' || fail "extracting the python blocks of $DOC"
import re, sys
text = open(sys.argv[1]).read()
blocks = re.findall(r"^```python\n(.*?)^```$", text, re.S | re.M)
for i, b in enumerate(blocks):
    open("recipe_%d.py" % i, "w").write(b)
print("     %d python blocks in docs/python.md" % len(blocks))
PY
n=$(ls recipe_*.py 2>/dev/null | wc -l)
[ "$n" -ge 3 ] || fail "docs/python.md has $n python blocks, expected the h5py, pandas and sqlite3 recipes"
for ((i = 0; i < n; i++)); do
  "$PY" "recipe_$i.py" >out.txt 2>&1 || fail "docs/python.md python block $((i + 1)) of $n:
$(cat -n "recipe_$i.py")
--- output:
$(cat out.txt)"
  sed 's/^/     /' out.txt | head -20
  ok "docs/python.md block $((i + 1)) of $n runs ($(grep -m1 -o 'h5py\|pandas\|sqlite3' "recipe_$i.py" | head -1))"
done
done_tests
