"""A large study through the service: POST /api/v1/studies of a study file
on a crane-server with --workers CORES, polled until it ends; prints
"<runs> <seconds> <peak RSS MB>" (VmHWM of the server process, which holds
the study's comparison as well as its runs); fails unless every run ended
well.
Usage: python3 bench/study_server_bench.py STUDY.json [workers]"""
import json, os, sys, time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "integration"))
from server_lib import Server  # noqa: E402

path = sys.argv[1]
workers = sys.argv[2] if len(sys.argv) > 2 else str(os.cpu_count())
study = json.load(open(path))
srv = Server("--workers", workers, "--max-variants", "10000", "--max-study-wall", "3600")
try:
    t0 = time.monotonic()
    st, h, b = srv.post_json("/api/v1/studies", study)
    if st != 202:
        raise SystemExit("POST /studies: %s %s" % (st, b[:300]))
    loc = h["location"]
    while True:  # the status and progress (the result once it is done)
        st, _, b = srv.get(loc)
        doc = json.loads(b)
        if doc["status"] in ("done", "failed"):
            break
        time.sleep(1)
    dt = time.monotonic() - t0
    hwm = 0
    with open("/proc/%d/status" % srv.proc.pid) as f:
        for line in f:
            if line.startswith("VmHWM:"):
                hwm = int(line.split()[1]) / 1024
    if doc["status"] != "done" or doc.get("runs_failed"):
        raise SystemExit("the study ended %s with %s failed runs" % (doc["status"], doc.get("runs_failed")))
    print(doc["runs_total"], "%.1f" % dt, "%.0f" % hwm)
finally:
    srv.stop()
