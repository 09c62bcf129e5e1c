#!/usr/bin/env bash
# The man pages that the build made from the --help texts (tools/make_man.sh)
# are complete and clean: a page for httrack and for every command that
# `httrack --help` lists; groff formats each without a warning; and every
# option and the usage line of each live --help text are in its page.
#   test_man.sh HTTRACK MAN_DIR
set -euo pipefail
httrack=$1
man=$2
fail() { echo "FAIL: $*" >&2; exit 1; }
command -v groff >/dev/null || fail "groff is missing (apt-get install groff-base)"

commands=$("$httrack" --help |
           awk '/^Commands:/ { on = 1; next } on && /^  [a-z]/ { print $1 } on && /^$/ { exit }')
[ -n "$commands" ] || fail "httrack --help lists no command"
pages=0
for page in httrack $(printf 'httrack-%s ' $commands); do
    f="$man/$page.1"
    [ -s "$f" ] || fail "no man page $f"
    if [ "$page" = httrack ]; then args=(--help); else args=("${page#httrack-}" --help); fi
    # no warning at all (-ww), and the text as a reader sees it, unwrapped
    warn=$(groff -man -Tascii -ww -z "$f" 2>&1) || fail "groff failed on $f: $warn"
    [ -z "$warn" ] || fail "groff warns on $f: $warn"
    text=$(groff -man -Tascii -rLL=400n -rHY=0 "$f" 2>/dev/null | col -bx | tr -s ' ')
    grep -q "^NAME" <<<"$text" || fail "$f has no NAME section"
    help=$("$httrack" "${args[@]}")
    usage=$(head -1 <<<"$help" | tr -s ' ')
    grep -qF -- "$usage" <<<"$text" || fail "$f lacks the usage line '$usage'"
    for opt in $(grep -oE -- '--[a-z][a-z0-9-]+' <<<"$help" | sort -u); do
        grep -qF -- "$opt" <<<"$text" || fail "$f lacks $opt of '$httrack ${args[*]}'"
    done
    pages=$((pages + 1))
done
echo "ok: $pages man pages, each with every option of its --help"
