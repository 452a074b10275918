#!/usr/bin/env bash
# Instructions of the service per light request (POST /api/v1/simulations of
# the reference crane, no images, ?fresh=1: a new run each time), split by
# where they go: the engine (cd_simulate), the result writer
# (cd_result_json; cd_result_csv where a run still writes its CSV), the durable store (cd_persist_*: SQL and the commit),
# and the rest (HTTP, spec reading, answering). Callgrind counts the
# server's own instructions, whatever the load of the machine (the
# PostgreSQL server's, in another process, are not counted; nor is the
# time an fsync waits). The server is the build without libav
# (valgrind cannot run libhwy's start-up). Usage:
# bench/server_callgrind.sh [memory|sqlite] [requests, default 10]
# [server binary, default build/tests/crane-server-memcheck]
set -euo pipefail
cd "$(dirname "$0")/.."
backend=${1:-memory}
n=${2:-10}
bin=${3:-build/tests/crane-server-memcheck}
spec=data/paper-crane.json
out=$(mktemp -d)
pid=
trap '[ -n "$pid" ] && kill "$pid" 2>/dev/null; [ -n "${CG_KEEP:-}" ] && cp "$out"/cg.* "$CG_KEEP"/ ; rm -rf "$out"' EXIT
args=(--port 0 --bind 127.0.0.1 --workers 1)
[ "$backend" = sqlite ] && args+=(--data "$out/data")
valgrind --tool=callgrind --callgrind-out-file="$out/cg.%p" "$bin" "${args[@]}" \
  >"$out/port" 2>"$out/stderr" &
pid=$!
for _ in $(seq 600); do [ -s "$out/port" ] && break; sleep 0.1; done
port=$(head -1 "$out/port")
post() {
  curl -sf -o /dev/null -H 'Content-Type: application/json' --data-binary @"$spec" \
    "http://127.0.0.1:$port/api/v1/simulations?fresh=1"
}
post && post # warm-up: first allocations, the store's first pages
callgrind_control -z "$pid" >/dev/null 2>&1
for _ in $(seq "$n"); do post; done
callgrind_control -d "$pid" >/dev/null 2>&1
kill -TERM "$pid"
wait "$pid" 2>/dev/null || true
pid=
# the dump after the zeroing (the highest part number)
cg=$(ls "$out"/cg.* | sort -t. -k3 -n | tail -1)
callgrind_annotate --inclusive=yes "$cg" 2>/dev/null | awk -v n="$n" -v b="$backend" '
  function add(k) { gsub(",", "", $1); if (!(k in v)) v[k] = $1 }
  /PROGRAM TOTALS/ { gsub(",", "", $1); total = $1 }
  /simulate.c:cd_simulate / { add("engine") }
  /result.c:cd_result_json / { add("json") }
  /store_persist.c:cd_persist_ended / { add("end") }
  /store_persist.c:cd_persist_submit / { add("submit") }
  /store_persist.c:cd_persist_started / { add("start") }
  /store_persist.c:cd_http_commit / { add("commit") }
  /result.c:cd_result_csv / { add("csv") }
  END {
    store = v["end"] + v["submit"] + v["start"] + v["commit"]
    rest = total - v["engine"] - v["json"] - v["csv"] - store
    printf "%-7s %5.1f M instructions a request: engine %.1f M, JSON writer %.1f M, CSV writer %.1f M, store %.1f M, rest %.1f M (mean of %d)\n",
      b, total / n / 1e6, v["engine"] / n / 1e6, v["json"] / n / 1e6, v["csv"] / n / 1e6, store / n / 1e6, rest / n / 1e6, n
  }'
