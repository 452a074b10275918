"""Concurrency and shutdown of crane-server over real HTTP: 32 simultaneous
runs of the reference crane, all identical to the CLI's result for the same
spec; SIGTERM with jobs running and queued loses none of them."""
import json
import os
import socket
import subprocess
import threading
import time
import traceback

import openapi_check
from server_lib import CLI, OUT, Checks, Server, reference_spec, short_spec

T = Checks()
ok = T.check
OPENAPI = openapi_check.install(T)  # every answer is checked against its schema (each distinct body validated once)
SERIES = ("t", "points", "q", "qd", "drives", "sdes")


def cli_result(spec):
    """The CLI's result JSON for spec (build/cranesim run SPEC)."""
    path = os.path.join(OUT, "load-spec.json")
    with open(path, "w") as f:
        json.dump(spec, f)
    p = subprocess.run([CLI, "run", path], capture_output=True, timeout=120)
    ok(p.returncode == 0, "cranesim run exits 0 (%s) %s" % (p.returncode, p.stderr[-300:]))
    return json.loads(p.stdout)


def concurrent(srv, spec, n):
    """n POSTs at once on n connections; returns [(status, json)]."""
    out = [None] * n
    start = threading.Barrier(n)

    def one(i):
        start.wait()
        try:
            st, _, b = srv.post_json("/api/v1/simulations", spec, timeout=300)
            out[i] = (st, json.loads(b))
        except Exception as e:  # counted as a failed check below
            out[i] = (0, {"error": repr(e)})
    threads = [threading.Thread(target=one, args=(i,)) for i in range(n)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return out


def thirty_two():
    spec = reference_spec()
    srv = Server("--queue", "64", "--store", "64")
    try:
        t0 = time.time()
        res = concurrent(srv, spec, 32)
        wall = time.time() - t0
        print("32 concurrent reference runs: %.2f s wall" % wall, flush=True)
        codes = [st for st, _ in res]
        ok(codes == [201] * 32, "32 concurrent runs all 201: %s" % codes)
        ids = {j.get("id") for _, j in res}
        ok(len(ids) == 32, "32 distinct ids")
        good = [j["result"] for st, j in res if st == 201]
        ok(all(all(r[k] == good[0][k] for k in SERIES) for r in good), "all 32 results identical")
        ref = cli_result(spec)
        for k in SERIES:
            ok(k in ref and good and good[0][k] == ref[k], "series %s identical to the CLI's" % k)
        ok(good and len(good[0]["t"]) == 1201, "1201 samples over 12 s")  # 12 s / 0.01 s + 1
        # the contract's figures: Pk1 at t = 0 (paper-crane.expected.md, 6 digits given)
        if good:
            p = good[0]["points"]["Pk1"]
            ok(abs(p["x"][0] - 8.408889) < 5e-7 and abs(p["z"][0] + 0.700329) < 5e-7,  # half a unit of the 6th decimal
               "Pk1(0) = (%.6f, %.6f)" % (p["x"][0], p["z"][0]))
        ok(srv.healthy(), "healthy after the burst")
    finally:
        rc, log = srv.stop()
        ok(rc == 0, "exit 0")


def shutdown():
    """SIGTERM with jobs running and queued: the sync clients get their
    results, the async jobs finish, nothing new is accepted, exit 0."""
    # 120,000 steps a job (1,201 samples): all ten are in long before the
    # first ends, however fast the engine gets
    spec = short_spec(120.0)
    spec["simulation"]["output_dt"] = 0.1
    srv = Server("--workers", "1", "--queue", "64")
    sync = [None] * 6

    def one(i):
        try:
            st, _, b = srv.post_json("/api/v1/simulations", spec, timeout=300)
            sync[i] = (st, json.loads(b))
        except Exception as e:
            sync[i] = (0, {"error": repr(e)})
    threads = [threading.Thread(target=one, args=(i,)) for i in range(6)]
    for t in threads:
        t.start()
    asyncs = []
    for _ in range(4):
        st, h, _ = srv.post_json("/api/v1/simulations?async=1", spec)
        asyncs.append(st)
    ok(asyncs == [202] * 4, "async accepted: %s" % asyncs)
    deadline = time.time() + 30
    while time.time() < deadline:
        st, _, b = srv.get("/api/v1/health")
        q = json.loads(b)["queue"]
        if q["length"] + q["running"] == 10:
            break
        time.sleep(0.005)
    ok(q["length"] + q["running"] == 10, "10 jobs in: %s" % q)
    ok(q["length"] >= 5, "jobs still queued when the signal comes: %s" % q)
    srv.proc.send_signal(15)
    # until the listener is closed (a state: the signal is handled when the
    # server gets to it, later on a loaded machine)
    refused = False
    deadline = time.time() + 30
    while not refused and time.time() < deadline:
        try:
            socket.create_connection(("127.0.0.1", srv.port), timeout=2).close()
            time.sleep(0.01)
        except OSError:
            refused = True
    ok(refused, "no new connection accepted after SIGTERM")
    for t in threads:
        t.join()
    rc, log = srv.stop()
    ok(rc == 0, "exit 0 after SIGTERM (rc %s)" % rc)
    ok([st for st, _ in sync] == [201] * 6, "every sync client got its 201: %s" % [st for st, _ in sync])
    first = sync[0][1].get("result", {})
    ok(all(j.get("result", {}).get("q") == first.get("q") for _, j in sync), "and the same numbers")
    ok("jobs accepted 10, finished 10" in log, "every accepted job finished: %s" % log[-200:])


def renders_total(srv):
    import re
    t = srv.get("/metrics")[2].decode()
    m = re.search(r"^cranedyn_renders_total (\d+)$", t, re.M)
    return int(m.group(1)) if m else -1


def concurrent_images():
    """27 simultaneous requests for the 9 pictures of a fresh run: each is
    drawn once, every request gets the same bytes."""
    srv = Server("--queue", "64")
    try:
        st, h, b = srv.post_json("/api/v1/simulations", short_spec(0.5))
        loc = h.get("location", "")
        names = list(json.loads(b)["images"])
        r0 = renders_total(srv)
        got = {}
        lock = threading.Lock()
        start = threading.Barrier(27)

        def one(name):
            start.wait()
            st, hd, png = srv.get(loc + "/images/%s.png" % name)
            with lock:
                got.setdefault(name, []).append((st, png))
        threads = [threading.Thread(target=one, args=(n,)) for n in names for _ in range(3)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        ok(len(names) == 9 and all(len(got[n]) == 3 for n in names), "27 answers")
        ok(all(st == 200 for n in names for st, _ in got[n]), "all 200")
        ok(all(len({png for _, png in got[n]}) == 1 for n in names), "the same bytes for the same picture")
        ok(renders_total(srv) - r0 == 9, "each picture drawn once (%d renders)" % (renders_total(srv) - r0))
    finally:
        rc, _ = srv.stop()
        ok(rc == 0, "exit 0")


def rss_kb(pid):
    with open("/proc/%d/status" % pid) as f:
        return int([l for l in f if l.startswith("VmRSS")][0].split()[1])


def memory_flat():
    """160 runs through a store of 8: once the store is full every new entry
    replaces one of the same size, so resident memory stays where it was.
    The first level is taken after a warm-up that fills the store and gives
    each of the two workers its renderer (two concurrent runs with pictures
    inline: each worker draws some of its own run's pictures; a renderer is
    ~60 MB of Mesa state, made on first use, so without it the second
    worker's first picture looks like growth). Measured after that: flat
    within ~2 %. A leak of one result per request (~0.5 MB of JSON and CSV
    at t_end = 2 s) would add ~80 MB over the 160 runs; the bound, 30 %
    over the first level, is far below that and above the allocator's
    drift."""
    if os.environ.get("CD_SANITIZED"):
        print("memory_flat skipped: ASan's quarantine holds freed memory", flush=True)
        return
    srv = Server("--store", "8", "--workers", "2")
    try:
        body = json.dumps(short_spec(2.0))
        warm = concurrent_path(srv, "/api/v1/simulations?images=inline", body, 2)
        ok(warm == [201, 201], "warm-up runs with pictures: %s" % warm)
        for _ in range(8):
            srv.post_json("/api/v1/simulations", body)
        st, _, b = srv.get("/api/v1/health")
        ok(json.loads(b)["store"]["entries"] == 8, "store full before the first level")
        levels = {0: rss_kb(srv.proc.pid)}
        for i in range(1, 161):
            st, h, _ = srv.post_json("/api/v1/simulations", body)
            if st != 201:
                ok(False, "run %d: %s" % (i, st))
                break
            if i % 10 == 0:
                srv.get(h["location"] + "/images/final.png")
                srv.get(h["location"] + "/result.csv")
            if i % 40 == 0:
                levels[i] = rss_kb(srv.proc.pid)
        print("resident memory (kB) after warm-up and 40/80/120/160 runs: %s" % levels, flush=True)
        ok(len(levels) == 5 and max(levels.values()) <= 1.3 * levels[0], "resident memory flat: %s" % levels)
        st, _, b = srv.get("/api/v1/health")
        ok(json.loads(b)["store"]["entries"] == 8, "store holds 8")
    finally:
        rc, _ = srv.stop()
        ok(rc == 0, "exit 0")


def concurrent_path(srv, path, body, n):
    """n POSTs of body to path at once; their status codes."""
    out = [0] * n
    start = threading.Barrier(n)

    def one(i):
        start.wait()
        out[i] = srv.post_json(path, body, timeout=300)[0]
    threads = [threading.Thread(target=one, args=(i,)) for i in range(n)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return out


for fn in (thirty_two, concurrent_images, memory_flat, shutdown):
    try:
        fn()
    except Exception:
        traceback.print_exc()
        T.check(False, "%s raised" % fn.__name__)
OPENAPI.summary()
T.finish()
