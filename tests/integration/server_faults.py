"""Faults, each while another client keeps running simulations on the same
server: a client that leaves in the middle of its request body, one that
leaves during a long synchronous run, one that sends its body a byte a
second, a run that diverges (absurd stiffness), one that hits --max-wall,
and SIGTERM while synchronous and asynchronous jobs are in. Each fault ends
cleanly: its request is completed (counted, nothing left in progress), the
others get correct answers meanwhile and after, and on SIGTERM every
accepted job finishes and is answered."""
import json
import re
import socket
import threading
import time
import traceback

import openapi_check
from server_lib import Checks, Server, short_spec

T = Checks()
ok = T.check
OPENAPI = openapi_check.install(T)  # every answer is checked against its schema (each distinct body validated once)


def metric(srv, name, labels=""):
    t = srv.get("/metrics")[2].decode()
    m = re.search(r"^%s%s (\d+)$" % (re.escape(name), re.escape(labels)), t, re.M)
    return int(m.group(1)) if m else 0  # a counter still at 0 is not listed


def aborted(srv):
    # a request whose client left (499) is counted under status "other"
    return metric(srv, "cranedyn_http_requests_total", '{route="simulations",status="other"}')


def settled(srv, timeout=10):
    """Waits until only the asking request is in progress."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        if metric(srv, "cranedyn_http_requests_active") == 1:
            return True
        time.sleep(0.02)
    return False


class Others:
    """A client that runs short simulations back to back and checks each."""

    def __init__(self, srv):
        self.srv = srv
        self.body = json.dumps(short_spec(0.3))
        st, _, b = srv.post_json("/api/v1/simulations", self.body)
        self.q = json.loads(b)["result"]["q"]
        self.served = self.bad = 0
        self.stop = False
        self.t = threading.Thread(target=self.run)
        self.t.start()

    def run(self):
        while not self.stop:
            try:
                st, _, b = self.srv.post_json("/api/v1/simulations", self.body, timeout=30)
                good = st == 201 and json.loads(b)["result"]["q"] == self.q
            except Exception:
                good = False
            if good:
                self.served += 1
            else:
                self.bad += 1
            time.sleep(0.05)  # ~15 runs a second: the store keeps the faults' entries

    def during(self, what, fn):
        """Runs fn; checks that others were served meanwhile, correctly."""
        s0, b0 = self.served, self.bad
        fn()
        # until another run is served (a wait for the state, not a time)
        deadline = time.time() + 60
        while self.served == s0 and self.bad == b0 and time.time() < deadline:
            time.sleep(0.02)
        ok(self.served > s0 and self.bad == b0,
           "%s: others served meanwhile (%d runs, %d bad)" % (what, self.served - s0, self.bad - b0))

    def end(self):
        self.stop = True
        self.t.join()


def header(n):
    return (b"POST /api/v1/simulations HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
            b"Content-Length: %d\r\n\r\n" % n)


def mid_body(srv):
    a0 = aborted(srv)
    body = json.dumps(short_spec(0.3)).encode()
    s = socket.create_connection(("127.0.0.1", srv.port))
    s.sendall(header(len(body)) + body[:len(body) // 2])
    time.sleep(0.2)
    s.close()
    deadline = time.time() + 30
    while aborted(srv) == a0 and time.time() < deadline:
        time.sleep(0.02)
    ok(aborted(srv) == a0 + 1, "a client gone mid-body: its request completed as aborted")
    ok(settled(srv), "nothing left in progress after a client left mid-body")


def mid_run(srv):
    """The request waits suspended on its run; MHD sees the closed socket
    only when the run ends and the answer goes out, so the request is
    completed then (counted with the status it was answered with)."""
    done0 = metric(srv, "cranedyn_simulations_total", '{outcome="done"}')
    body = json.dumps(short_spec(60.0)).encode()  # 60,000 steps: ~0.3 s of a worker
    s = socket.create_connection(("127.0.0.1", srv.port))
    s.sendall(header(len(body)) + body)
    # until a run is going (a state, not a time)
    deadline, running = time.time() + 10, 0
    while running < 1 and time.time() < deadline:
        running = metric(srv, "cranedyn_jobs_running")
        time.sleep(0.005)
    ok(running >= 1, "the long run is going when its client leaves (%d running)" % running)
    s.close()
    deadline = time.time() + 30
    while metric(srv, "cranedyn_simulations_total", '{outcome="done"}') == done0 and time.time() < deadline:
        time.sleep(0.02)
    ok(metric(srv, "cranedyn_simulations_total", '{outcome="done"}') > done0, "the abandoned run ran to its end")
    ok(settled(srv), "nothing left in progress after a client left during its run")


def drip(srv):
    body = json.dumps(short_spec(0.3)).encode()
    cut0 = metric(srv, "cranedyn_guard_total", '{reason="body_deadline"}')
    s = socket.create_connection(("127.0.0.1", srv.port))
    s.sendall(header(len(body)))
    t0 = time.time()
    closed = False
    for i in range(10):
        try:
            s.sendall(body[i:i + 1])
        except OSError:
            closed = True
            break
        time.sleep(1)  # one byte a second
    if not closed:
        s.settimeout(5)
        try:
            closed = s.recv(100) == b""
        except socket.timeout:
            closed = False  # still open 5 s later
        except OSError:
            closed = True
    s.close()
    dt = time.time() - t0
    ok(closed and metric(srv, "cranedyn_guard_total", '{reason="body_deadline"}') > cut0,
       "a body at a byte a second is cut off by --body-timeout 2 (%.1f s, counted)" % dt)
    ok(settled(srv), "nothing left in progress after the dripping client")


def diverging(srv):
    wild = short_spec(1.0)
    for e in wild["base"]["sdes"]:
        for a in "xyz":
            e[a]["c"] = 1e30
    f0 = metric(srv, "cranedyn_simulations_total", '{outcome="failed"}')
    st, h, b = srv.post_json("/api/v1/simulations", wild)
    p = json.loads(b)
    ok(st == 422 and p.get("type") == "urn:cranedyn:problem:simulation-failed", "diverging run: 422 %s" % b[:200])
    st, _, b = srv.get(h.get("location", "/none"))
    ok(st == 200 and json.loads(b)["status"] == "failed", "diverging run's entry says failed")
    deadline = time.time() + 30  # the worker counts the run just after it wakes the request
    while metric(srv, "cranedyn_simulations_total", '{outcome="failed"}') == f0 and time.time() < deadline:
        time.sleep(0.02)
    ok(metric(srv, "cranedyn_simulations_total", '{outcome="failed"}') == f0 + 1, "counted as failed")


def max_wall(srv):
    # 9,000,000 steps: 10-40 s of a worker, far over --max-wall 0.2 however
    # fast the engine gets (it stops at the limit: the length costs no time)
    spec = short_spec(9000.0)
    spec["simulation"]["output_dt"] = 10.0  # few samples: the answer is small
    t0 = time.time()
    st, h, b = srv.post_json("/api/v1/simulations", spec)
    dt = time.time() - t0
    p = json.loads(b)
    ok(st == 422 and p.get("type") == "urn:cranedyn:problem:limit-exceeded" and "max-wall" in p.get("detail", ""),
       "a run over --max-wall 0.2: 422 limit-exceeded %s" % b[:200])
    # stopped part way (the failure's t), not run to its end
    ok(p.get("t", 9000) < 9000, "stopped at the limit (%.1f s, at t = %s s)" % (dt, p.get("t")))
    st, _, b = srv.get(h.get("location", "/none"))
    ok(st == 200 and json.loads(b).get("failure", {}).get("status") == "limit", "its entry reports the limit: %s %s" % (st, b[:300]))


def sigterm():
    """SIGTERM with 4 synchronous clients in a loop and async jobs queued:
    every job the server accepted is finished and was answered."""
    srv = Server("--workers", "2", "--queue", "16")
    body = json.dumps(short_spec(6.0))  # 6,000 steps
    answered = [0]
    refused = [0]
    lock = threading.Lock()
    stop = threading.Event()

    def client():
        while not stop.is_set():
            try:
                st, _, _ = srv.post_json("/api/v1/simulations", body, timeout=60)
            except OSError:
                st = 0
            with lock:
                if st == 201:
                    answered[0] += 1
                elif st in (0, 503):
                    refused[0] += 1
            if st == 0:
                return  # the server is gone
    threads = [threading.Thread(target=client) for _ in range(4)]
    for t in threads:
        t.start()
    time.sleep(1)
    asyncs = [srv.post_json("/api/v1/simulations?async=1", body)[0] for _ in range(6)]
    srv.proc.send_signal(15)
    time.sleep(0.5)
    stop.set()
    for t in threads:
        t.join()
    rc, log = srv.stop()
    m = re.search(r"jobs accepted (\d+), finished (\d+)", log)
    acc, fin = (int(m.group(1)), int(m.group(2))) if m else (-1, -2)
    n202 = asyncs.count(202)
    print("SIGTERM: accepted %d, finished %d; 201 answers %d, 202 answers %d" % (acc, fin, answered[0], n202), flush=True)
    ok(rc == 0, "exit 0 after SIGTERM (rc %s)" % rc)
    ok(n202 >= 1 and set(asyncs) <= {202, 503}, "async jobs accepted: %s" % asyncs)
    ok(acc == fin, "every accepted job finished (%d of %d)" % (fin, acc))
    ok(acc == answered[0] + n202 + 0, "every accepted job was answered (%d accepted, %d answered)" % (acc, answered[0] + n202))


def with_others(args, faults):
    """A server with args; each fault runs while the other client is served."""
    srv = Server(*args)
    try:
        others = Others(srv)
        try:
            for what, fn in faults:
                others.during(what, lambda: fn(srv))
                ok(srv.healthy(), "healthy after %s" % what)
        finally:
            others.end()
        ok(others.bad == 0 and others.served > 0, "the other client: %d runs, %d bad" % (others.served, others.bad))
    finally:
        rc, log = srv.stop()
        ok(rc == 0, "fault server exits 0 (rc %s)" % rc)


def main():
    with_others(("--workers", "2", "--body-timeout", "2", "--idle-timeout", "5", "--store", "1000"),
                (("mid-body disconnect", mid_body), ("disconnect during a run", mid_run),
                 ("byte-a-second body", drip), ("diverging run", diverging)))
    # the 900,000-step run takes 1-4 s (the engine is quicker once the
    # crane is at rest): a limit of 0.2 s is hit every time
    with_others(("--workers", "2", "--max-wall", "0.2", "--max-steps", "1e7", "--store", "1000"), (("--max-wall", max_wall),))
    sigterm()


try:
    main()
except Exception:
    traceback.print_exc()
    T.check(False, "raised")
OPENAPI.summary()
T.finish()
