# Stage library trust, the holes of issue 20 item 6: a symlinked library is judged by the file it
# resolves to (its directory and mode), not by the link's directory; relative GRANPIPE_STAGE_PATH
# entries are refused; an unknown-stage error says why the library that would provide it was
# refused, without GRANPIPE_VERBOSE; the library is loaded from the descriptor that was checked,
# and messages name its resolved path.
. "$GP_TEST_SRC/lib.sh"
LIB=$GP_TEST_STAGE_DIR/test_basic.so
[ -f "$LIB" ] || fail "no $LIB"
unset GRANPIPE_VERBOSE
stages_with() { GRANPIPE_STAGE_PATH=$1 "$GP" stages >stages.out 2>&1; grep -q "test\.toy" stages.out; }
mkdir -p lib ww safe && chmod 755 lib safe && chmod 777 ww
cp "$LIB" ww/test_basic.so && cp "$LIB" safe/test_basic.so && chmod 644 ww/test_basic.so safe/test_basic.so

# --- a link in a safe directory to a library in a world-writable one
ln -s "$PWD/ww/test_basic.so" lib/test_basic.so
stages_with "$PWD/lib" && fail "a symlinked library whose target is in a world-writable directory was loaded: $(cat stages.out)"
grep -q "$PWD/ww/test_basic.so is in a world-writable directory" stages.out ||
  fail "no warning naming the link's target and its directory: $(cat stages.out)"
chmod 1777 ww
stages_with "$PWD/lib" && fail "a target in a sticky world-writable directory was loaded"
chmod 777 ww
ok "a link to a library in a world-writable directory (sticky or not) is refused, naming the target"

printf 'name: t\nstages:\n  a:\n    use: test.toy\n' > toy.yaml
GRANPIPE_STAGE_PATH=$PWD/lib "$GP" plan toy.yaml >plan.out 2>&1 && fail "a pipeline planned a stage from a refused library"
grep -q "unknown stage 'test.toy' (refused: $PWD/ww/test_basic.so is in a world-writable directory)" plan.out ||
  fail "the unknown-stage error does not say why the library was refused: $(cat plan.out)"
chmod 755 ww
chmod 666 ww/test_basic.so
GRANPIPE_STAGE_PATH=$PWD/lib "$GP" run toy.yaml >run.out 2>&1 && fail "a pipeline ran a world-writable library"
grep -q "unknown stage 'test.toy' (refused: $PWD/ww/test_basic.so is world-writable)" run.out ||
  fail "the unknown-stage error does not say the target is world-writable: $(cat run.out)"
chmod 644 ww/test_basic.so
ok "unknown stage 'test.toy' (refused: <target> is in a world-writable directory / is world-writable), no GRANPIPE_VERBOSE"

# --- a link to a trusted library loads, and is listed by the file loaded
rm lib/test_basic.so && ln -s "$PWD/safe/test_basic.so" lib/test_basic.so
stages_with "$PWD/lib" || fail "a link to a library in a safe directory is not loaded: $(cat stages.out)"
grep "test\.toy" stages.out | grep -q "($PWD/safe/test_basic.so)" ||
  fail "the stage list does not name the resolved library: $(grep test.toy stages.out)"
grep -q "/proc/self/fd" stages.out && fail "the stage list names the descriptor path: $(cat stages.out)"
GRANPIPE_STAGE_PATH=$PWD/lib "$GP" run toy.yaml >run.out 2>&1 || fail "a link to a safe library does not run: $(cat run.out)"
ok "a link to a trusted library loads and runs; the stage list names the resolved file"

# --- relative entries
rm -rf lib && mkdir lib && chmod 755 lib && cp safe/test_basic.so lib/
stages_with lib && fail "a relative GRANPIPE_STAGE_PATH entry was searched: $(cat stages.out)"
grep -q "GRANPIPE_STAGE_PATH entry 'lib' is relative (use an absolute path)" stages.out ||
  fail "no warning for the relative entry: $(cat stages.out)"
stages_with "./lib:/nonexistent" && fail "a ./ entry was searched"
stages_with "$PWD/lib" || fail "the same directory, absolute, is not loaded: $(cat stages.out)"
GRANPIPE_STAGE_PATH=lib "$GP" plan toy.yaml >plan.out 2>&1 && fail "a pipeline planned with a relative stage path"
grep -q "refused: GRANPIPE_STAGE_PATH entry 'lib' is relative" plan.out ||
  fail "the unknown-stage error does not name the relative entry: $(cat plan.out)"
ok "relative GRANPIPE_STAGE_PATH entries (lib, ./lib) are refused, with a reason in the unknown-stage error"
done_tests
