# The bash completion (share/bash-completion/granpipe): it loads in bash, completes `granpipe ru`
# to `run`, options from the command's --help, stage names for describe, and task labels from
# the store for show.
. "$GP_TEST_SRC/../exec/lib.sh"
COMP="$GP_SOURCE_DIR/share/bash-completion/granpipe"
complete_line() { # complete_line WORD...: the completions of the last word
  bash --norc --noprofile -c '
    source "$1" || exit 3
    shift
    COMP_WORDS=("$@"); COMP_CWORD=$(( $# - 1 ))
    _granpipe
    printf "%s\n" "${COMPREPLY[@]}"' _ "$COMP" "$GP" "$@"
}
bash --norc --noprofile -c "source '$COMP' && complete -p granpipe" > c.txt 2>&1 || fail "the script does not load: $(cat c.txt)"
grep -q "_granpipe granpipe" c.txt || fail "no completion registered: $(cat c.txt)"
ok "the completion script loads and registers _granpipe"
[ "$(complete_line ru)" = run ] || fail "granpipe ru completes to: $(complete_line ru)"
complete_line ar | grep -qx archive || fail "granpipe ar: $(complete_line ar)"
ok "granpipe ru -> run, ar -> archive"
complete_line run --keep | grep -qx -- --keep-going || fail "run --keep: $(complete_line run --keep)"
complete_line archive export x.tar --with | grep -qx -- --without-large || fail "archive --with: $(complete_line archive export x.tar --with)"
ok "options come from the command's --help"
complete_line describe dem. | sort | tr '\n' ' ' | grep -q "^dem.heap dem.tumbler $" || fail "describe dem.: $(complete_line describe dem.)"
ok "describe completes stage names"
printf 'name: m\nsweep:\n  c: [0.2, 0.4]\nstages:\n  mix:\n    use: mixture\n    with:\n      R_d: 2\n      R_rho: 3\n      c_l: ${c}\n' > m.yaml
"$GP" run m.yaml >/dev/null 2>&1 || fail "mixture run"
[ "$(complete_line show 'mix[' | sort | tr '\n' ' ')" = "mix[c=0.2] mix[c=0.4] " ] || fail "show mix[: $(complete_line show 'mix[')"
complete_line archive ex | grep -qx export || fail "archive ex"
complete_line run m. | grep -qx m.yaml || fail "run m.: $(complete_line run m.)"
ok "show completes task labels from the store; run completes pipeline files"
done_tests
