#!/bin/sh
# check_symbols.sh DIR...: every stage library (*.so) in DIRs exports gp_stage_descriptor and
# nothing else (undefined symbols, e.g. libc's, are fine). test_no_descriptor.so exports nothing.
status=0
count=0
for dir in "$@"; do
  [ -d "$dir" ] || continue
  for so in "$dir"/*.so; do
    [ -f "$so" ] || continue
    count=$((count + 1))
    extra=$(nm -D --defined-only "$so" | awk '{print $NF}' | grep -v '^gp_stage_descriptor$' \
            | grep -v '^_init$' | grep -v '^_fini$' | grep -v '^_edata$' | grep -v '^_end$' \
            | grep -v '^__bss_start$' | grep -v '^__st[a-z]*___sancov_')
    # (__start/__stop___sancov_*: section bounds the linker emits in coverage-instrumented
    # fuzzing builds, not symbols of ours)
    if [ -n "$extra" ]; then
      echo "$so exports more than gp_stage_descriptor:" $extra
      status=1
    fi
    case "$so" in
      *test_no_descriptor.so) ;;
      *) nm -D --defined-only "$so" | grep -q ' gp_stage_descriptor$' \
           || { echo "$so does not export gp_stage_descriptor"; status=1; } ;;
    esac
  done
done
echo "checked $count stage libraries"
[ "$count" -gt 0 ] || status=1
exit $status
