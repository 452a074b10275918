#!/usr/bin/env bash
# make lint's repeated-code check: runs the workplace tool `duplicates` over
# the tree and fails on a pair of identical runs of lines (a row that is not
# "shape", i.e. the same to the letter) with a side in the product code
# (engine/, render/, server/, cli/), unless scripts/duplicates-allow.txt
# lists it. Pairs alike only in shape (other names and values: straight
# sequences of fields, table heads) are printed as notes, not failures.
# Without `duplicates` on PATH (it is not a Debian package) the check is
# skipped with a message.
set -uo pipefail
cd "$(dirname "$0")/.."
if ! command -v duplicates >/dev/null 2>&1; then
  echo "check-duplicates: 'duplicates' is not on PATH; repeated-code check skipped"
  exit 0
fi
allow=scripts/duplicates-allow.txt
out=$(duplicates --most 200 --seconds 120)
rows=$(printf '%s\n' "$out" | grep -E '^D[0-9]+ ' | grep -E ' (engine|render|server|cli)/' || true)
# the file pair of a row, "a ~ b" without line numbers
pair() { sed -E 's/^D[0-9]+ ([^:]+):[0-9-]+ ~ ([^:]+):[0-9-]+.*/\1 ~ \2/'; }
allowed() { # row: listed as "a ~ b" (either order) or as a single file
  local p a b
  p=$(printf '%s\n' "$1" | pair)
  a=${p%% ~ *}; b=${p##* ~ }
  grep -v '^#' "$allow" | sed 's/[[:space:]]*#.*//' | grep -qxF -e "$a ~ $b" -e "$b ~ $a" -e "$a" -e "$b"
}
fail=0 notes=0
while IFS= read -r row; do
  [ -n "$row" ] || continue
  if allowed "$row"; then continue; fi
  case "$row" in
    *" shape"*) notes=$((notes + 1)) ;;
    *) echo "check-duplicates: repeated code: $row"; fail=$((fail + 1)) ;;
  esac
done <<< "$rows"
printf '%s\n' "$out" | grep -E '^(incomplete|left out):' || true
echo "check-duplicates: $fail identical pairs in the product code, $notes alike in shape only (duplicates --most 200 lists them)"
[ "$fail" = 0 ]
