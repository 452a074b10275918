#!/usr/bin/env bash
# valgrind memcheck of the CLI and of a server serving 100 requests (valgrind.py).
# The server is the memcheck build without libav (tests/memcheck/video_none.c).
cd "$(dirname "$0")/../.." || exit 1
[ -x build/tests/crane-server-memcheck ] || make -s build/tests/crane-server-memcheck >/dev/null || {
  echo "cannot build build/tests/crane-server-memcheck"; echo "0 passed, 1 failed"; exit 1; }
cd tests/integration && CD_SERVER_BIN=build/tests/crane-server-memcheck exec /usr/bin/python3 valgrind.py
