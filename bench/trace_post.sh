#!/usr/bin/env bash
# The critical path of one POST /api/v1/simulations?images=inline of the
# reference crane, alone (no other request waits): a build of the server
# with -DCD_TRACE (build/trace/, server/trace.h) logs each stage's start,
# end and thread CPU; N requests one after the other (curl), then for each
# stage the median of its start and end in ms after the request's first
# handler call, its thread CPU, and the thread that ran it (S: the worker
# that simulated, O: the other one, H: the HTTP thread). Also the server's
# CPU (user + system, all threads) and minor page faults per request over
# those N. BIN=other/crane-server measures another build (no stage table
# unless it was built with -DCD_TRACE); GAP seconds between requests (0.2).
# Usage: bench/trace_post.sh [N requests, default 20]
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-20}
SPEC=${SPEC:-data/paper-crane.json}
B=build/trace
if [ -z "${BIN:-}" ]; then
  nice make -s -j2 B=$B CFLAGS=-DCD_TRACE $B/crane-server >/dev/null
  BIN=$B/crane-server
fi
OUT=build/bench; mkdir -p "$OUT"
("$BIN" --port 0 --workers 2 > "$OUT/trace.port" 2> "$OUT/trace.log" & echo $! > "$OUT/trace.pid")
PID=$(cat "$OUT/trace.pid")
trap 'kill -TERM $PID 2>/dev/null || true' EXIT
for _ in $(seq 100); do [ -s "$OUT/trace.port" ] && break; sleep 0.05; done
URL="http://127.0.0.1:$(head -1 "$OUT/trace.port")/api/v1/simulations?images=inline"
post() { curl -s -o /dev/null -w '%{time_total}\n' -H 'Content-Type: application/json' --data-binary @"$SPEC" "$URL"; }
for _ in 1 2 3 4; do post >/dev/null; done # both workers' renderers made and warm
: > "$OUT/trace.log.skip"; wc -l < "$OUT/trace.log" > "$OUT/trace.log.skip"
pressure() { [ -r /proc/pressure/cpu ] && awk '/^some/ {print ", CPU pressure " $2}' /proc/pressure/cpu; }
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)$(pressure)"
stat_of() { awk '{print $14 + $15, $10}' /proc/"$PID"/stat; } # CPU ticks, minor faults
read -r T0 F0 < <(stat_of)
for _ in $(seq "$N"); do post; sleep "${GAP:-0.2}"; done > "$OUT/trace.curl"
read -r T1 F1 < <(stat_of)
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)$(pressure)"
awk -v t=$((T1 - T0)) -v f=$((F1 - F0)) -v n="$N" -v hz="$(getconf CLK_TCK)" \
  'BEGIN { printf "server per request: CPU %.1f ms, minor page faults %d\n", 1e3 * t / hz / n, f / n }'
kill -TERM "$PID"; wait "$PID" 2>/dev/null || true; trap - EXIT
python3 - "$OUT/trace.log" "$(cat "$OUT/trace.log.skip")" "$OUT/trace.curl" <<'EOF'
import sys, statistics as st, collections
lines = open(sys.argv[1]).read().splitlines()[int(sys.argv[2]):]
reqs = collections.defaultdict(list)
for l in lines:
    f = l.split()
    if len(f) == 7 and f[0] == "trace":
        reqs[f[1]].append((f[3], int(f[2]), float(f[4]), float(f[5]), float(f[6])))
stages = collections.defaultdict(list)
for rid, ev in reqs.items():
    ref = [e for e in ev if e[0] == "request"]
    eng = [e for e in ev if e[0] == "engine"]
    if not ref or not eng: continue
    t0, sim_tid = ref[0][2], eng[0][1]
    http_tid = ref[0][1]
    for what, tid, a, b, cpu in ev:
        who = "H" if tid == http_tid else ("S" if tid == sim_tid else "O")
        stages[what].append((1e3 * (a - t0), 1e3 * (b - t0), cpu, who))
order = sorted(stages, key=lambda k: st.median(x[0] for x in stages[k]))
n = max((len(v) for v in stages.values()), default=0)
print(f"{n} requests; ms after the request's first call (median): start, end; thread CPU ms; thread")
cpu_pics = 0
for k in order:
    v = stages[k]
    who = collections.Counter(x[3] for x in v).most_common()
    whos = " ".join(f"{w}{c}" for w, c in who)
    print(f"  {k:18s} {st.median(x[0] for x in v):7.1f} {st.median(x[1] for x in v):7.1f} "
          f"{st.median(x[2] for x in v):7.1f}   {whos}")
wall = [float(x) * 1e3 for x in open(sys.argv[3]).read().split()]
print(f"curl total: p50 {st.median(wall):.1f} ms, min {min(wall):.1f}, max {max(wall):.1f}")
EOF
