#!/usr/bin/env bash
# Benchmark of a large study with cranesim study (and crane-server): a grid of support
# stiffness x load mass over the reference crane (N x N variants, N twins),
# run on 1 core and on every core; prints runs per second, the speed-up and
# the peak resident memory (ru_maxrss of the process).
# Usage: bench/study_bench.sh [variants on all cores, default 10000]
#        [variants for the 1-core/all-core speed-up, default 400]
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${CRANESIM_BIN:-build/cranesim}
BIG=${1:-10000}
SMALL=${2:-400}
CORES=$(nproc)
OUT=build/bench; mkdir -p "$OUT"
[ -x "$BIN" ] || { echo "$BIN is missing (make)"; exit 1; }
# a study of about n variants: a square grid of c_z and load mass
study() {
  python3 - "$1" <<'PY'
import json, math, sys
k = max(1, round(math.sqrt(int(sys.argv[1]))))
print(json.dumps({"name": "bench %dx%d" % (k, k), "base": "reference", "vary": [
    {"path": "base.sdes[*].z.c", "range": {"from": 2e5, "to": 5e6, "n": k}, "label": "c_z"},
    {"path": "loads[0].mass", "range": {"from": 100, "to": 1000, "n": k}, "label": "m"}]}))
PY
}
# runs the study file $1 on $2 threads: "<runs> <seconds> <peak RSS MB>"
measure() {
  python3 - "$BIN" "$1" "$2" "$OUT/study_out.json" <<'PY'
import json, resource, subprocess, sys, time
binary, path, threads, out = sys.argv[1:]
t0 = time.monotonic()
subprocess.run([binary, "study", path, "-j", threads, "-o", out], check=True,
               stderr=subprocess.DEVNULL)
dt = time.monotonic() - t0
rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
r = json.load(open(out))
print(r["nvariant"] + len(r["rigid_twins"]), "%.1f" % dt, "%.0f" % rss)
PY
}
study "$SMALL" > "$OUT/study_small.json"
study "$BIG" > "$OUT/study_big.json"
read -r n1 t1 m1 < <(measure "$OUT/study_small.json" 1)
read -r n2 t2 m2 < <(measure "$OUT/study_small.json" "$CORES")
awk -v n="$n1" -v a="$t1" -v b="$t2" -v c="$CORES" -v m1="$m1" -v m2="$m2" 'BEGIN {
  printf "study of %d runs: 1 core %.1f runs/s (%.0f MB peak), %d cores %.1f runs/s (%.0f MB peak), speed-up %.2fx\n",
    n, n / a, m1, c, n / b, m2, a / b }'
read -r n3 t3 m3 < <(measure "$OUT/study_big.json" "$CORES")
awk -v n="$n3" -v t="$t3" -v c="$CORES" -v m="$m3" 'BEGIN {
  printf "study of %d runs on %d cores: %.1f s, %.1f runs/s, peak resident memory %.0f MB\n", n, c, t, n / t, m }'
# the same study through the service (its comparison is held in memory too)
if [ -x build/crane-server ]; then
  read -r n4 t4 m4 < <(python3 bench/study_server_bench.py "$OUT/study_big.json" "$CORES")
  awk -v n="$n4" -v t="$t4" -v c="$CORES" -v m="$m4" 'BEGIN {
    printf "study of %d runs through crane-server (%d workers): %.1f s, %.1f runs/s, peak resident memory %.0f MB\n", n, c, t, n / t, m }'
fi
