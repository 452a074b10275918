"""The durable store's figures (docs/reliability.md): the latency a request
gains from each backend against the in-memory server (p50, p99 of
POST /simulations?async=1: the commit before the 202; and of a synchronous
POST of a short run), throughput of a fleet of 1, 2 and 3 instances on one
PostgreSQL, jobs lost on kill -9 under load, and the time from an
instance's death to its job running elsewhere. First the light request of
issue 14 (the reference crane without images, one connection) on each
backend, with the server's CPU time a request. PostgreSQL runs with fsync
on (as in production); SQLite with synchronous=FULL (the server's setting).
Usage: python3 bench/store_bench.py [requests per latency run, default 300]"""
import json
import os
import shutil
import signal
import sys
import threading
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests", "integration"))
from pg_lib import Cluster  # noqa: E402
from server_lib import OUT, Server, short_spec  # noqa: E402

N = int(sys.argv[1]) if len(sys.argv) > 1 else 300
API = "/api/v1"


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))] * 1e3


def latency(srv, path, t_end, salt):
    c = srv.conn(60)
    out = []
    for k in range(N):
        # each spec new (salt: another one per run): no answer from the store
        body = json.dumps(short_spec(t_end + 1e-7 * (salt + 2 * k)))
        t0 = time.perf_counter()
        c.request("POST", path, body=body, headers={"Content-Type": "application/json"})
        r = c.getresponse()
        r.read()
        out.append(time.perf_counter() - t0)
        assert r.status in (201, 202), r.status
    c.close()
    return out


def wait_ended(srv, ids, timeout=600):
    left, deadline = set(ids), time.time() + timeout
    while left and time.time() < deadline:
        for i in list(left):
            st, _, b = srv.get(API + "/simulations/" + i)
            if st == 200 and json.loads(b)["status"] in ("done", "failed"):
                left.discard(i)
        time.sleep(0.1)
    return len(ids) - len(left)


def latencies(pg):
    print("== added latency per request (1 connection, %d requests each, p50 / p99 ms)" % N)
    d = os.path.join(OUT, "bench-store-%d" % os.getpid())
    rows = {}
    for name, args in (("memory", ()), ("sqlite", ("--data", d)), ("postgresql", ("--database", pg.url))):
        srv = Server("--workers", "2", "--queue", "4096", *args)
        a = latency(srv, API + "/simulations?async=1", 0.1, 0)
        time.sleep(1)
        s = latency(srv, API + "/simulations", 0.1, 1)
        rows[name] = (a, s)
        srv.stop()
    base = rows["memory"]
    print("%-11s %22s %22s" % ("backend", "async POST (202)", "sync POST, t_end 0.1 s"))
    for name, (a, s) in rows.items():
        print("%-11s %9.2f / %-9.2f %+5.2f  %9.2f / %-9.2f %+5.2f" % (
            name, pct(a, .5), pct(a, .99), pct(a, .5) - pct(base[0], .5),
            pct(s, .5), pct(s, .99), pct(s, .5) - pct(base[1], .5)))


def cpu_s(pid):
    """User + system CPU time of process pid (all its threads), s."""
    with open("/proc/%d/stat" % pid) as f:
        v = f.read().rsplit(")", 1)[1].split()
    return (int(v[11]) + int(v[12])) / os.sysconf("SC_CLK_TCK")


def light(pg):
    """The light request of issue 14: POST of the reference crane (12 s,
    1,201 samples) without images, one connection, a fresh run each time
    (?fresh=1: not answered from the store), on each backend."""
    n = max(20, N // 3)
    with open(os.path.join(os.path.dirname(__file__), "..", "data", "paper-crane.json"), "rb") as f:
        body = f.read()
    print("== light POST /simulations?fresh=1 of the reference crane, no images (1 connection, "
          "%d requests each; load %s)" % (n, open("/proc/loadavg").read().split()[0]))
    print("%-11s %8s %8s %8s %16s" % ("backend", "p50 ms", "p99 ms", "mean ms", "server CPU ms/req"))
    d = os.path.join(OUT, "bench-light-%d" % os.getpid())
    for name, args in (("memory", ()), ("sqlite", ("--data", d)), ("postgresql", ("--database", pg.url))):
        srv = Server("--workers", "2", "--queue", "4096", *args)
        c = srv.conn(60)
        out = []
        for k in range(n + 5):
            t0 = time.perf_counter()
            c.request("POST", API + "/simulations?fresh=1", body=body,
                      headers={"Content-Type": "application/json"})
            r = c.getresponse()
            r.read()
            assert r.status == 201, r.status
            if k == 4:
                c0 = cpu_s(srv.proc.pid)  # after a warm-up of 5
            if k >= 5:
                out.append(time.perf_counter() - t0)
        cpu = cpu_s(srv.proc.pid) - c0
        c.close()
        srv.stop()
        print("%-11s %8.1f %8.1f %8.1f %16.1f" % (name, pct(out, .5), pct(out, .99),
                                                 1e3 * sum(out) / len(out), 1e3 * cpu / n))
    shutil.rmtree(d, ignore_errors=True)


def throughput(pg):
    print("== throughput of a fleet on one PostgreSQL (2 workers each, 6 clients, sync POST t_end 2 s)")
    for n in (0, 1, 2, 3):
        srv = [Server("--workers", "2", "--queue", "4096")] if n == 0 else [
            Server("--database", pg.url, "--workers", "2", "--queue", "4096") for _ in range(n)]
        count, lock, stop = [0], threading.Lock(), time.time() + 8

        def client(i):
            c = srv[i % len(srv)].conn(120)
            k = 0
            while time.time() < stop:
                c.request("POST", API + "/simulations?fresh=1", body=json.dumps(short_spec(2)),
                          headers={"Content-Type": "application/json"})
                r = c.getresponse()
                r.read()
                if r.status == 201:
                    with lock:
                        count[0] += 1
                k += 1
            c.close()
        t0 = time.time()
        ts = [threading.Thread(target=client, args=(i,)) for i in range(6)]
        for t in ts:
            t.start()
        for t in ts:
            t.join()
        dt = time.time() - t0
        print("%-22s %6.1f runs/s" % ("memory, 1 instance:" if n == 0 else "postgresql, %d instance%s:"
                                       % (n, "" if n == 1 else "s"), count[0] / dt))
        for s in srv:
            s.stop()


def kill9(pg):
    print("== jobs lost on kill -9 under load (accepted, then ended after the restart / takeover)")
    d = os.path.join(OUT, "bench-kill-%d" % os.getpid())
    srv = Server("--data", d, "--workers", "2", "--queue", "4096")
    ids = [json.loads(srv.post_json(API + "/simulations?async=1", short_spec(0.5 + 1e-4 * k))[2])["id"]
           for k in range(200)]
    srv.proc.send_signal(signal.SIGKILL)
    srv.stop()
    srv = Server("--data", d, "--workers", "2", "--queue", "4096")
    ended = wait_ended(srv, ids)
    print("sqlite: %d accepted, %d lost" % (len(ids), len(ids) - ended))
    srv.stop()
    fleet = [Server("--database", pg.url, "--workers", "1", "--lease", "2") for _ in range(3)]
    ids = []
    for k in range(300):
        s = fleet[k % 3]
        if s.proc.poll() is None:
            st, _, b = s.post_json(API + "/simulations?async=1", short_spec(0.5 + 1e-4 * k))
            if st == 202:
                ids.append(json.loads(b)["id"])
        if k == 150:
            fleet[2].proc.send_signal(signal.SIGKILL)
            fleet[2].stop()
    ended = wait_ended(fleet[0], ids)
    print("postgresql, 3 instances, one killed: %d accepted, %d lost" % (len(ids), len(ids) - ended))
    for s in fleet[:2]:
        s.stop()


def takeover(pg):
    print("== time from an instance's death to its job running elsewhere")
    for lease in ("2", "10"):
        a = Server("--database", pg.url, "--workers", "1", "--lease", lease, "--max-steps", "1e7")
        spec = short_spec(1000)  # about 6 s of one core: still running when a dies
        spec["simulation"]["output_dt"] = 1.0
        st, _, b = a.post_json(API + "/simulations?async=1&fresh=1", spec)
        jid = json.loads(b)["id"]
        while pg.psql("SELECT state FROM jobs WHERE id = '%s'" % jid) != "1":
            time.sleep(0.05)
        b_srv = Server("--database", pg.url, "--workers", "1", "--lease", lease, "--max-steps", "1e7")
        a.proc.send_signal(signal.SIGKILL)
        t0 = time.time()
        a.stop()
        deadline = t0 + 120
        while pg.psql("SELECT attempts FROM jobs WHERE id = '%s'" % jid) != "2":
            if time.time() > deadline:
                print("--lease %s s: not taken over in 120 s" % lease)
                break
            time.sleep(0.05)
        print("--lease %-3s s: running elsewhere %.2f s after the kill" % (lease, time.time() - t0))
        b_srv.stop(timeout=120)


with Cluster("bench", fsync=True) as pg:
    if os.environ.get("BENCH_STORE_ONLY") == "light":
        light(pg)
        sys.exit(0)
    light(pg)
    latencies(pg)
    throughput(pg)
    kill9(pg)
    takeover(pg)
