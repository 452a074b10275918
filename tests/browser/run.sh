#!/usr/bin/env bash
# Browser tests of the page (static/) in Debian's headless Chromium, driven
# by playwright-core (never a downloaded browser), against the real server
# on a loopback port. Prints "N passed, N failed" last; non-zero on failure.
set -uo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
cd "$root"
fail() { echo "$1"; echo "0 passed, 1 failed"; exit 1; }
[ -x build/crane-server ] || make -s build/crane-server >/dev/null || fail "cannot build build/crane-server"
[ -x /usr/bin/chromium ] || fail "no /usr/bin/chromium (scripts/deps.txt: chromium)"
command -v node >/dev/null || fail "no node (scripts/deps.txt: nodejs)"
if [ ! -d "$here/node_modules/playwright-core" ]; then
  (cd "$here" && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund >/dev/null 2>&1) || fail "npm ci failed in tests/browser"
fi
mkdir -p build/test-out/browser
# the DOM-free modules in node, then the page in Chromium; one total
total_p=0; total_f=0; rc=0
for t in modules page views; do
  out=$(node "$here/$t.test.mjs" "$@" 2>&1) || rc=1
  echo "$out" | grep -vE '^[0-9]+ passed, [0-9]+ failed$'
  last=$(echo "$out" | grep -E '^[0-9]+ passed, [0-9]+ failed$' | tail -1)
  if [ -z "$last" ]; then total_f=$((total_f + 1)); rc=1; echo "$t.test.mjs: no result line"; continue; fi
  total_p=$((total_p + ${last%% passed*}))
  f=${last#*passed, }; total_f=$((total_f + ${f%% failed*}))
done
[ "$total_f" -gt 0 ] && rc=1
echo "$total_p passed, $total_f failed"
exit $rc
