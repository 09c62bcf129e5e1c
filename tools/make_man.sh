#!/usr/bin/env bash
# The httrack man pages, made from the --help texts by help2man at build
# time, so that they cannot drift from the tool: httrack.1 from `httrack
# --help`, and httrack-CMD.1 from `httrack CMD --help` for each command.
#   make_man.sh HTTRACK OUT_DIR CMD...
# The CMDs (meson.build's list, which names the outputs) must be the
# commands that `httrack --help` lists, in its order: a new command fails
# the build until it has a page.
set -euo pipefail
httrack=$1
out=$2
shift 2
help=$("$httrack" --help)
listed=$(awk '/^Commands:/ { on = 1; next } on && /^  [a-z]/ { print $1 } on && /^$/ { exit }' \
         <<<"$help")
if [ "$listed" != "$(printf '%s\n' "$@")" ]; then
    echo "make_man.sh: 'httrack --help' lists the commands: $(echo $listed);" \
         "tools/meson.build makes pages for: $*" >&2
    exit 1
fi
# reproducible pages: the date of the last commit, else of this script
if [ -z "${SOURCE_DATE_EPOCH:-}" ]; then
    SOURCE_DATE_EPOCH=$(git -C "$(dirname "$0")" log -1 --format=%ct 2>/dev/null ||
                        stat -c %Y "$0")
    export SOURCE_DATE_EPOCH
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
see_also=".BR httrack (1)"
for c in "$@"; do
    see_also="$see_also,
.BR httrack\\-$c (1)"
done
{
    echo "[SEE ALSO]"
    echo "$see_also"
    echo ".PP"
    echo "The README of handtrack: the sequence format, the library's C API"
    echo "(handtrack.h) and the Python binding; its docs/reference.md: every"
    echo "file format and what httrack track promises about its results."
} > "$tmp/see_also.h2m"

page() { # NAME DESCRIPTION HELP_OPTION
    help2man --no-info --no-discard-stderr --include "$tmp/see_also.h2m" \
        --name "$2" --help-option "$3" --version-option --version \
        --output "$tmp/page" "$httrack"
    # help2man names the page after the binary: httrack-CMD for a command
    PAGE=$1 awk '
        BEGIN { name = ENVIRON["PAGE"]; gsub(/-/, "\\-", name); up = toupper(name) }
        /^\.TH HTTRACK / { sub(/^\.TH HTTRACK /, ".TH " up " ") }
        named == 1 { sub(/^httrack \\- /, name " \\- "); named = 2 }
        /^\.SH NAME/ { named = 1 }
        { print }' "$tmp/page" > "$out/$1.1"
}
page httrack "$(sed -n 3p <<<"$help" | sed 's/ (libhandtrack.*//; s/^Track/track/')" --help
for c in "$@"; do
    desc=$(awk -v c="$c" '$1 == c { $1 = ""; sub(/^ +/, ""); print; exit }' <<<"$help")
    page "httrack-$c" "$desc" "$c --help"
done
