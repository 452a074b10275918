#!/usr/bin/env bash
# Loopback benchmark of POST /api/v1/simulations for the reference crane with
# all nine images (?images=inline: simulate, write the JSON, render, base64):
# requests/s and latency p50/p99 with wrk, at 1 connection (latency of one
# request alone) and at 2x the cores (throughput), bounded in duration.
# Then the server's own split of the time (engine, JSON writer, render) from
# /metrics; and the same POST without images (simulation + JSON writer), alone
# on one connection and at 2x the cores.
# Usage: bench/server_bench.sh [seconds per run, default 10]
set -euo pipefail
cd "$(dirname "$0")/.."
DUR=${1:-10}
BIN=${CD_SERVER_BIN:-build/crane-server}
SPEC=${SPEC:-data/paper-crane.json}
command -v wrk >/dev/null || { echo "wrk is missing (apt-get install wrk)"; exit 1; }
[ -x "$BIN" ] || { echo "$BIN is missing (make)"; exit 1; }
CORES=$(nproc)
OUT=build/bench; mkdir -p "$OUT"
("$BIN" --port 0 --queue 256 > "$OUT/server.port" 2> "$OUT/server.log" & echo $! > "$OUT/server.pid")
PID=$(cat "$OUT/server.pid")
trap 'kill -TERM $PID 2>/dev/null || true' EXIT
for _ in $(seq 100); do [ -s "$OUT/server.port" ] && break; sleep 0.05; done
PORT=$(head -1 "$OUT/server.port")
URL="http://127.0.0.1:$PORT/api/v1/simulations?images=inline"
# warm-up: the first frame of each worker's GL context pays the shader JIT
for _ in $(seq "$CORES"); do curl -s -o /dev/null -H 'Content-Type: application/json' --data-binary @"$SPEC" "$URL"; done
echo "crane-server on $CORES cores, $(basename "$SPEC"), POST with all nine images inline, $DUR s per run"
# the server's CPU time (user + system, all threads) per request: steadier
# than latency on a machine that others share
cpu_per_request() { # ticks before, ticks after, wrk's lines, what
  echo "$3" | awk -v t="$(($2 - $1))" -v hz="$(getconf CLK_TCK)" -v what="$4" '/^requests/ {
    n = $2 + 0; if (n > 0) printf "server CPU per request %s: %.1f ms\n", what, 1e3 * t / hz / n }'
}
ticks() { awk '{print $14 + $15}' /proc/"$PID"/stat; }
for C in 1 $((2 * CORES)); do
  echo "== wrk -t1 -c$C -d${DUR}s (load average before: $(cut -d' ' -f1-3 /proc/loadavg))"
  T0=$(ticks)
  L=$(SPEC="$SPEC" wrk -t1 -c"$C" -d"${DUR}s" --timeout 30s -s bench/server_post.lua "$URL" | grep -E "^(requests|req/s|Non-2xx)")
  T1=$(ticks)
  echo "$L"
  cpu_per_request "$T0" "$T1" "$L" "with the nine images"
done
echo "== without images (simulate + JSON result only), wrk -t1 -c1 -d${DUR}s (one request alone)"
T0=$(ticks)
L=$(SPEC="$SPEC" wrk -t1 -c1 -d"${DUR}s" --timeout 30s -s bench/server_post.lua \
  "http://127.0.0.1:$PORT/api/v1/simulations" | grep -E "^(requests|req/s|Non-2xx)")
T1=$(ticks)
echo "$L"
cpu_per_request "$T0" "$T1" "$L" "without images"
echo "== without images (simulate + JSON result only), wrk -t1 -c$((2 * CORES)) -d${DUR}s"
SPEC="$SPEC" wrk -t1 -c$((2 * CORES)) -d"${DUR}s" --timeout 30s -s bench/server_post.lua \
  "http://127.0.0.1:$PORT/api/v1/simulations" | grep -E "^(requests|req/s|Non-2xx)"
M=$(curl -s "http://127.0.0.1:$PORT/metrics")
echo "$M" | awk '
  /^cranedyn_simulations_total\{outcome="done"\}/ {n=$2}
  /^cranedyn_engine_seconds_total/ {e=$2}
  /^cranedyn_json_seconds_total/ {j=$2}
  /^cranedyn_render_seconds_total/ {r=$2}
  /^cranedyn_renders_total/ {k=$2}
  END { if (n > 0) printf "per run (server side, mean of %d runs): engine %.1f ms, JSON writer %.1f ms; per picture (mean of %d): render %.1f ms\n", n, 1e3*e/n, 1e3*j/n, k, (k > 0 ? 1e3*r/k : 0) }'
echo "load average at the end: $(cut -d' ' -f1-3 /proc/loadavg)"
RSS=$(awk '/VmRSS/ {print $2, $3}' /proc/"$PID"/status)
echo "server resident memory at the end: $RSS"
