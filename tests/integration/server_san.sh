#!/usr/bin/env bash
# The server integration suites again, against the ASan+UBSan build
# (build/san/crane-server, made by `make test`): any sanitizer report or
# leak makes the server exit non-zero, which the suites count as a failure.
cd "$(dirname "$0")/../.."
BIN=build/san/crane-server
if [ ! -x "$BIN" ]; then echo "$BIN is missing"; echo "0 passed, 1 failed"; exit 1; fi
export CD_SANITIZED=1 CD_SERVER_BIN=$BIN ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1} UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1}
p=0; f=0
for s in server_api server_load server_hostile server_studies server_faults server_security server_guard server_store server_store_pg; do
  out=$(/usr/bin/python3 tests/integration/$s.py 2>&1)
  echo "$out" | grep -E "^FAIL|passed, .* failed"
  last=$(echo "$out" | grep -E '^[0-9]+ passed, [0-9]+ failed' | tail -1)
  if [ -z "$last" ]; then f=$((f + 1)); continue; fi
  p=$((p + ${last%% passed*})); f=$((f + $(echo "$last" | sed -E 's/.* ([0-9]+) failed/\1/')))
done
echo "$p passed, $f failed"
[ "$f" = 0 ]
