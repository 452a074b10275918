#!/usr/bin/env bash
# Runs every test suite and prints the total as the last line:
# "N passed, N failed". Each suite prints its own "N passed, N failed".
# --unit: only the unit suites of the normal build, run side by side; with
# T=NAME in the environment only the tests whose name contains NAME.
set -uo pipefail
cd "$(dirname "$0")/.."
mkdir -p build/test-out
total_p=0; total_f=0; broken=()

run_suite() { # name, command...
  local name=$1; shift
  local log="build/test-out/$name.log"
  "$@" > "$log" 2>&1
  collect "$name" $?
}

collect() { # name, exit status: the suite's lines and its count
  local name=$1 rc=$2
  local log="build/test-out/$name.log"
  echo "== $name"
  grep -E '^(FAIL|    )' "$log" | head -40
  local last
  last=$(grep -E '^[0-9]+ passed, [0-9]+ failed' "$log" | tail -1)
  if [ -z "$last" ]; then
    echo "   $name: no result line (exit $rc); see $log"; tail -5 "$log"
    broken+=("$name"); total_f=$((total_f + 1)); return
  fi
  echo "   $last"
  local p f
  p=$(echo "$last" | sed -E 's/^([0-9]+) passed.*/\1/')
  f=$(echo "$last" | sed -E 's/.* ([0-9]+) failed.*/\1/')
  total_p=$((total_p + p)); total_f=$((total_f + f))
  if [ "$rc" != 0 ] && [ "$f" = 0 ]; then broken+=("$name"); total_f=$((total_f + 1)); fi
}

# the unit suites at once (they are independent), then their counts
pids=(); names=()
for t in build/tests/test_*; do
  [ -x "$t" ] || continue
  names+=("$(basename "$t")")
  "$t" ${T:+"$T"} > "build/test-out/$(basename "$t").log" 2>&1 &
  pids+=($!)
done
for i in "${!pids[@]}"; do
  wait "${pids[$i]}"
  collect "${names[$i]}" $?
done
if [ "${1:-}" != --unit ]; then
  export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1
  for t in build/san/tests/test_*; do
    [ -x "$t" ] && CD_SANITIZED=1 run_suite "san-$(basename "$t")" "$t"
  done
  for t in tests/integration/*.sh; do
    [ -f "$t" ] && run_suite "$(basename "$t" .sh)" bash "$t"
  done
  if [ -f tests/browser/run.sh ]; then
    run_suite browser bash tests/browser/run.sh
  fi
fi
[ ${#broken[@]} -gt 0 ] && echo "suites that broke: ${broken[*]}"
echo "$total_p passed, $total_f failed"
[ "$total_f" = 0 ]
