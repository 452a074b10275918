"""One client must not take the service down (issue 13): connection limits
and deadlines. Attackers on loopback from their own address (127.0.0.1),
the normal client from another (127.0.0.2; all of 127/8 is loopback):
1,000 sockets trickling header bytes, bodies trickled, an idle keep-alive
flood, the per-client and the global limit. After each: a health check and
a normal simulation that must succeed."""
import json
import os
import re
import select
import socket
import sys
import threading
import time
import traceback

from server_lib import Checks, Server, parse_response, short_spec

T = Checks()
ok = T.check
ATTACKER = "127.0.0.1"
CLIENT = "127.0.0.2"


def metric(srv, name, labels=""):
    t = get(srv, "/metrics")[2].decode()
    m = re.search(r"^%s%s (\d+)$" % (re.escape(name), re.escape(labels)), t, re.M)
    return int(m.group(1)) if m else 0


def until(cond, timeout=30):
    """Polls cond() (which may also act, e.g. tick a flood) until it holds:
    a wait for a state, bounded only so that a failure does not hang."""
    deadline = time.time() + timeout
    while not cond() and time.time() < deadline:
        time.sleep(0.02)
    return cond()


def guard(srv, reason):
    return metric(srv, "cranedyn_guard_total", '{reason="%s"}' % reason)


def request(srv, method, path, body=None, src=CLIENT, timeout=30):
    """(status, headers, body) from the normal client's address."""
    s = socket.create_connection(("127.0.0.1", srv.port), timeout=timeout, source_address=(src, 0))
    head = "%s %s HTTP/1.1\r\nHost: x\r\nConnection: close\r\n" % (method, path)
    data = b""
    if body is not None:
        data = body.encode() if isinstance(body, str) else body
        head += "Content-Type: application/json\r\nContent-Length: %d\r\n" % len(data)
    s.sendall(head.encode() + b"\r\n" + data)
    buf = b""
    try:
        while True:
            c = s.recv(65536)
            if not c:
                break
            buf += c
    except OSError:
        pass
    s.close()
    return parse_response(buf)


def get(srv, path, **kw):
    return request(srv, "GET", path, **kw)


def health_time(srv):
    t0 = time.time()
    try:
        st, _, b = get(srv, "/api/v1/health", timeout=5)
        good = st == 200 and json.loads(b)["status"] == "ok"
    except Exception:
        good = False
    return good, time.time() - t0


SPEC = json.dumps(short_spec(3.0))  # 3,000 steps


def simulate(srv):
    """A normal simulation: (ok, seconds)."""
    t0 = time.time()
    try:
        st, _, b = request(srv, "POST", "/api/v1/simulations", SPEC, timeout=60)
        good = st == 201 and json.loads(b)["status"] == "done"
    except Exception:
        good = False
    return good, time.time() - t0


def after(srv, what):
    good, dt = health_time(srv)  # answered within the client's 5 s: not blocked
    ok(good, "healthy after %s (%.2f s)" % (what, dt))
    good, dt = simulate(srv)
    ok(good, "a normal simulation after %s (%.2f s)" % (what, dt))


class Flood:
    """n non-blocking sockets from src; each sends head, then one byte of
    filler every period (a header or body that never ends). Sockets the
    server closes are counted, with the time they lived."""

    def __init__(self, srv, n, head, src=ATTACKER, reconnect=False):
        self.srv, self.head, self.src, self.reconnect = srv, head, src, reconnect
        self.socks = {}
        self.opened = {}
        self.lifetimes = []
        self.refused = 0
        self.closed = 0
        self.attempts = 0
        for _ in range(n):
            self.open()

    def open(self):
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.bind((self.src, 0))
        s.setblocking(False)
        s.connect_ex(("127.0.0.1", self.srv.port))
        self.socks[s] = self.head
        self.opened[s] = time.time()
        self.attempts += 1

    def tick(self):
        """Sends one byte (or the head) on each live socket; reaps closed ones."""
        for s in list(self.socks):
            data = self.socks[s]
            dead = False
            try:
                got = s.recv(4096)
                if got == b"":
                    dead = True
                elif got.startswith(b"HTTP/1.1 503"):
                    self.refused += 1
                    dead = True
            except BlockingIOError:
                pass
            except OSError:
                dead = True
            if not dead:
                try:
                    s.send(data[:1] if len(data) > 1 else b"a")
                    if len(data) > 1:
                        s.send(data[1:])
                        self.socks[s] = b"a"
                except BlockingIOError:
                    pass
                except OSError:
                    dead = True
            if dead:
                self.lifetimes.append(time.time() - self.opened[s])
                self.closed += 1
                del self.socks[s]
                s.close()
                if self.reconnect:
                    self.open()  # the attacker comes back at once

    def close(self):
        for s in self.socks:
            s.close()
        self.socks = {}


def probe_during(srv, seconds, flood, period=0.5, sims=1):
    """Health every 0.25 s and sims simulations while flood ticks every
    period; returns (health times, failures, simulation times)."""
    times, bad, sim_times = [], [0], []
    stop = threading.Event()

    def prober():
        while not stop.is_set():
            good, dt = health_time(srv)
            times.append(dt)
            if not good:
                bad[0] += 1
            time.sleep(0.25)

    def simmer():
        for _ in range(sims):
            good, dt = simulate(srv)
            sim_times.append(dt if good else float("inf"))
            time.sleep(1)
    threads = [threading.Thread(target=prober), threading.Thread(target=simmer)]
    for t in threads:
        t.start()
    t_end = time.time() + seconds
    while time.time() < t_end:
        flood.tick()
        time.sleep(period)
    stop.set()
    for t in threads:
        t.join()
    return times, bad[0], sim_times


def baseline(srv):
    ts = [simulate(srv)[1] for _ in range(3)]
    return sorted(ts)[1]


def trickle_headers():
    """1,000 sockets from one address trickling a header byte every 0.5 s."""
    srv = Server("--workers", "2", "--header-timeout", "3")
    try:
        base = baseline(srv)
        flood = Flood(srv, 1000, b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\nX-Filler: ", reconnect=True)
        times, bad, sims = probe_during(srv, 8, flood)
        flood.close()
        print("trickled headers: %d health probes, worst %.3f s, simulation %.2f s (alone %.2f s); "
              "%d connections tried, %d refused, %d cut, lifetimes max %.1f s"
              % (len(times), max(times), sims[0], base, flood.attempts, flood.refused,
                 flood.closed - flood.refused, max(flood.lifetimes or [0])), flush=True)
        # answered, each within its client's 5 s (the times are printed above:
        # a speed is a benchmark's figure, not a test's)
        ok(times and bad == 0,
           "1,000 trickling sockets: every health probe answered (%d probes, %d bad, worst %.3f s)"
           % (len(times), bad, max(times or [9])))
        ok(sims[0] != float("inf"), "a simulation answered meanwhile (%.2f s, alone %.2f s)" % (sims[0], base))
        ok(flood.refused >= 900, "the per-client limit (64) refused the rest with 503 (%d)" % flood.refused)
        cut = guard(srv, "header_deadline")
        ok(cut >= 64, "the header deadline cut the trickling sockets that got in (%d)" % cut)
        # what closed them is the counter above; how long each lived (printed
        # above) depends on how soon the flood's client noticed
        after(srv, "the header trickle")
    finally:
        rc, log = srv.stop()
        ok(rc == 0, "server exits 0 (rc %s) %s" % (rc, log[-300:]))


def trickle_bodies():
    """Bodies trickled a byte every 0.5 s on every connection one address
    may open: cut at the body deadline, others served meanwhile."""
    srv = Server("--workers", "2", "--body-timeout", "2", "--header-timeout", "2")
    try:
        # a kept-alive connection that sends nothing more: closed once its
        # next header has not come within --header-timeout of the answer
        k = socket.create_connection(("127.0.0.1", srv.port), timeout=6, source_address=(ATTACKER, 0))
        k.sendall(b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\n\r\n")
        first = k.recv(4096)
        t0 = time.time()
        try:
            rest = k.recv(4096)  # b"": closed by the server
        except socket.timeout:
            rest = None  # not closed within the socket's 6 s
        except OSError:
            rest = b""
        dt = time.time() - t0
        k.close()
        ok(first.startswith(b"HTTP/1.1 200") and rest == b"" and dt > 1.9,
           "an idle kept-alive connection closed by the server, not before the 2 s header "
           "deadline (%.2f s)" % dt)
        ok(guard(srv, "keepalive_deadline") == 1, "counted as keepalive_deadline")
        head = (b"POST /api/v1/simulations HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                b"Content-Length: 100000\r\n\r\n{")
        flood = Flood(srv, 64, head)
        times, bad, sims = probe_during(srv, 4, flood)
        flood.close()
        cut = guard(srv, "body_deadline")
        ok(times and bad == 0, "bodies trickled: every health probe answered (%d probes, worst %.3f s)"
           % (len(times), max(times or [9])))
        ok(cut == 64, "each trickled body cut by the 2 s body deadline (%d counted, longest %.2f s)"
           % (cut, max(flood.lifetimes or [99])))
        after(srv, "the body trickle")
    finally:
        rc, _ = srv.stop()
        ok(rc == 0, "server exits 0 (rc %s)" % rc)


def keepalive_flood():
    """1,000 connections each make one request and stay idle: at most
    --max-idle (256) are kept, the oldest closed first, and a new client
    is served at once."""
    srv = Server("--workers", "2", "--max-per-client", "0")
    try:
        socks = []
        for i in range(1000):
            s = socket.create_connection(("127.0.0.1", srv.port), timeout=5, source_address=(ATTACKER, 0))
            s.sendall(b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\n\r\n")
            buf = b""
            while b"}" not in buf:
                c = s.recv(4096)
                if not c:
                    break
                buf += c
            socks.append(s)
        def still_open():
            alive = []
            for s in socks:
                s.setblocking(False)
                try:
                    alive.append(s.recv(1) != b"")
                except BlockingIOError:
                    alive.append(True)
                except OSError:
                    alive.append(False)
            return alive
        # until the closes the server made have arrived (bounded wait for a state)
        alive = still_open()
        deadline = time.time() + 10
        while sum(alive) > 257 and time.time() < deadline:
            time.sleep(0.05)
            alive = still_open()
        n_alive = sum(alive)
        first_closed = alive.index(True) if True in alive else -1
        ok(n_alive <= 257 and all(alive[first_closed:]),
           "idle keep-alive flood: %d of 1,000 kept, the oldest %d closed first" % (n_alive, 1000 - n_alive))
        good, dt = health_time(srv)
        ok(good, "a new client is served during the idle flood (%.3f s)" % dt)
        ok(guard(srv, "idle_evicted") >= 1000 - 257, "evictions counted (%d)" % guard(srv, "idle_evicted"))
        for s in socks:
            s.close()
        after(srv, "the idle keep-alive flood")
    finally:
        rc, _ = srv.stop()
        ok(rc == 0, "server exits 0 (rc %s)" % rc)


def limits():
    """The per-client limit (another address is not affected, IPv6 counted
    by /64) and the global one."""
    srv = Server("--workers", "2", "--max-per-client", "8", "--max-connections", "20")
    try:
        head = b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\n"
        a = Flood(srv, 10, head, src="127.0.0.3")
        until(lambda: a.tick() or a.refused >= 2)
        ok(a.refused == 2 and len(a.socks) == 8, "per-client limit 8: 2 of 10 refused (%d refused, %d open)"
           % (a.refused, len(a.socks)))
        good, dt = health_time(srv)
        ok(good, "another address is served while one is at its limit (%.3f s)" % dt)
        b = Flood(srv, 8, head, src="127.0.0.4")
        c = Flood(srv, 8, head, src="127.0.0.5")
        until(lambda: b.tick() or c.tick() or b.refused + c.refused >= 4)
        open_now = len(a.socks) + len(b.socks) + len(c.socks)
        ok(open_now == 20 and b.refused + c.refused == 4,
           "global limit 20: %d open, %d refused" % (open_now, b.refused + c.refused))
        st, hd, body = get(srv, "/api/v1/health", timeout=5)
        ok(st == 503 and hd.get("retry-after") == "1", "at the global limit a newcomer gets 503 with Retry-After (%s)" % st)
        for f in (a, b, c):
            f.close()
        until(lambda: guard(srv, "connection_limit") >= 5)
        ok(guard(srv, "connection_limit") >= 5 and guard(srv, "per_client_limit") == 2,
           "limits counted (%d global, %d per client)" % (guard(srv, "connection_limit"), guard(srv, "per_client_limit")))
        after(srv, "the connection limits")
    finally:
        rc, _ = srv.stop()
        ok(rc == 0, "server exits 0 (rc %s)" % rc)
    # IPv6: a connection of ::1 counts under its /64
    try:
        srv6 = Server("--workers", "1", "--max-per-client", "2", "--bind", "::1")
    except Exception as e:
        print("no IPv6 loopback here (%s): IPv6 limit not tried" % e)
        return
    try:
        socks = [socket.create_connection(("::1", srv6.port), timeout=5) for _ in range(3)]
        for s in socks:
            s.sendall(b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\n")
        # until the refused one has its 503 (a state, bounded), then 0.3 s
        # more for a second refusal that must not come
        refused, pending = 0, list(socks)
        deadline = time.time() + 30
        while pending and time.time() < deadline:
            readable, _, _ = select.select(pending, [], [], 0.05)
            for s in readable:
                try:
                    refused += s.recv(100).startswith(b"HTTP/1.1 503")
                except OSError:
                    pass
                pending.remove(s)
            if refused and deadline > time.time() + 0.3:
                deadline = time.time() + 0.3
        for s in socks:
            s.close()
        ok(refused == 1, "IPv6 per-client limit 2: 1 of 3 refused (%d)" % refused)
    finally:
        srv6.stop()


SMUGGLED = b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\n\r\n"
POST = b"POST /api/v1/validate HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"


def framing_cases():
    """(name, bytes, status) of requests with broken framing, each followed
    by a smuggled request that must never be answered."""
    return [
        ("two different Content-Length", POST + b"Content-Length: 2\r\nContent-Length: 40\r\n\r\n{}", 400),
        ("duplicate equal Content-Length", POST + b"Content-Length: 2\r\nContent-Length: 2\r\n\r\n{}", 400),
        ("Content-Length with Transfer-Encoding", POST + b"Content-Length: 40\r\nTransfer-Encoding: chunked\r\n\r\n"
         b"2\r\n{}\r\n0\r\n\r\n", 400),
        ("Transfer-Encoding: xchunked", POST + b"Transfer-Encoding: xchunked\r\n\r\n2\r\n{}\r\n0\r\n\r\n", 501),
        ("Transfer-Encoding: gzip, chunked", POST + b"Transfer-Encoding: gzip, chunked\r\n\r\n2\r\n{}\r\n0\r\n\r\n", 501),
        ("two Transfer-Encoding", POST + b"Transfer-Encoding: chunked\r\nTransfer-Encoding: chunked\r\n\r\n"
         b"2\r\n{}\r\n0\r\n\r\n", 501),
        ("Content-Length not a number", POST + b"Content-Length: 2x\r\n\r\n{}", 400),
        ("HTTP/1.1 without Host", b"GET /api/v1/health HTTP/1.1\r\nX-A: 1\r\n\r\n", 400),
        ("two Host fields", b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\nHost: y\r\n\r\n", 400),
        ("bare LF line ends", b"GET /api/v1/health HTTP/1.1\nHost: x\nX-A: 1\n\n", 400),
        ("a bare LF after the request line", b"GET /api/v1/health HTTP/1.1\nHost: x\r\n\r\n", 400),
        ("a bare LF inside the header", b"GET /api/v1/health HTTP/1.1\r\nHost: x\nX-A: 1\r\n\r\n", 400),
        ("a bare CR inside the header", b"GET /api/v1/health HTTP/1.1\r\nHost: x\rX-A: 1\r\n\r\n", 400),
        ("a NUL in a field value", b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\nX-A: a\x00b\r\n\r\n", 400),
        ("a control byte in a field value", b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\nX-A: a\x01b\r\n\r\n", 400),
        ("DEL in a field value", b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\nX-A: a\x7fb\r\n\r\n", 400),
        ("a control byte in a field name", b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\nX\x01A: 1\r\n\r\n", 400),
        ("space before the colon", b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\nX-A : 1\r\n\r\n", 400),
    ]


def exchange(port, data, timeout=3):
    """Sends data, reads until the server closes (or timeout): (bytes, closed)."""
    s = socket.create_connection(("127.0.0.1", port), timeout=timeout, source_address=(CLIENT, 0))
    s.sendall(data)
    buf, closed = b"", False
    t0 = time.time()
    try:
        while time.time() - t0 < timeout:
            c = s.recv(65536)
            if not c:
                closed = True
                break
            buf += c
    except socket.timeout:
        pass
    except OSError:
        closed = True
    s.close()
    return buf, closed


def framing():
    srv = Server("--workers", "1")
    try:
        for name, data, want in framing_cases():
            buf, closed = exchange(srv.port, data + SMUGGLED)
            # the smuggled health request would be answered 200 with "status":"ok"
            smuggled = b"HTTP/1.1 200" in buf or b'"status":"ok"' in buf
            try:
                st = int(buf.split(b" ", 2)[1])
            except (IndexError, ValueError):
                st = 0
            head = buf.partition(b"\r\n\r\n")[0].lower()
            ok(st == want and not smuggled and closed and b"connection: close" in head,
               "%s: %s (want %s), smuggled request answered %s, closed %s: %r" % (name, st, want, smuggled, closed, buf[:120]))
            print("  %s: %d by %s" % (name, st, "the handler" if b"problem+json" in head else "MHD itself"))
            ok(health_time(srv)[0], "healthy after %s" % name)
        n = guard(srv, "bad_framing")
        ok(n >= len(framing_cases()) - 1, "framing refusals counted (%d)" % n)
        # sound framing still works: chunked, one Content-Length, HTTP/1.0 without Host, keep-alive
        body = b'{"links": []}'
        chunked = POST + b"Transfer-Encoding: chunked\r\n\r\n%x\r\n%s\r\n0\r\n\r\n" % (len(body), body)
        buf, _ = exchange(srv.port, chunked + SMUGGLED, timeout=1.5)
        ok(buf.count(b"HTTP/1.1 200") == 2, "a chunked body and a pipelined request: two answers %r" % buf[:80])
        buf, _ = exchange(srv.port, POST + b"Content-Length: %d\r\n\r\n%s" % (len(body), body) + SMUGGLED, timeout=1.5)
        ok(buf.count(b"HTTP/1.1 200") == 2, "one Content-Length and a pipelined request: two answers")
        buf, _ = exchange(srv.port, b"GET /api/v1/health HTTP/1.0\r\n\r\n")
        ok(buf.startswith(b"HTTP/1.") and b" 200 " in buf[:20], "HTTP/1.0 without Host: 200")
        buf, _ = exchange(srv.port, b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\nX-Tab: a\tb\r\nX-E:\r\n\r\n", timeout=1)
        ok(b" 200 " in buf[:20], "a tab and an empty value are allowed: %r" % buf[:40])
        after(srv, "the framing cases")
    finally:
        rc, _ = srv.stop()
        ok(rc == 0, "server exits 0 (rc %s)" % rc)


def rss_mb(srv):
    with open("/proc/%d/status" % srv.proc.pid) as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return -1


def memory():
    """The 10^6-sample spec is refused before it runs; one just under the
    limit runs; reading 300 variants in turn keeps memory bounded."""
    limit_mb = 16
    srv = Server("--workers", "2", "--max-result-bytes", str(limit_mb << 20), "--queue", "64")
    try:
        simulate(srv)
        r0 = rss_mb(srv)
        huge = short_spec(1000.0)
        huge["simulation"].update(dt=0.001, output_dt=0.001)  # 10^6 samples
        runs = metric(srv, "cranedyn_simulations_total", '{outcome="done"}') + \
            metric(srv, "cranedyn_simulations_total", '{outcome="failed"}')
        st, _, b = request(srv, "POST", "/api/v1/simulations", json.dumps(huge))
        p = json.loads(b) if b.startswith(b"{") else {}
        ok(st == 422 and p.get("type") == "urn:cranedyn:problem:limit-exceeded"
           and "--max-result-bytes %d" % (limit_mb << 20) in p.get("detail", ""),
           "the 10^6-sample spec: 422 naming --max-result-bytes (%s) %s" % (st, p.get("detail", b[:200])))
        ran = metric(srv, "cranedyn_simulations_total", '{outcome="done"}') + \
            metric(srv, "cranedyn_simulations_total", '{outcome="failed"}') - runs
        ok(ran == 0 and not p.get("id"), "refused before it runs: no run, no entry (%d runs)" % ran)
        st, _, b = request(srv, "POST", "/api/v1/reports", json.dumps(huge))
        ok(st == 422 and b"--max-result-bytes" in b, "its report too: 422 (%s)" % st)
        r1 = rss_mb(srv)
        ok(r1 - r0 < 5, "RSS after the refusals: %.1f -> %.1f MB" % (r0, r1))
        # a result near the limit runs (the estimate is an upper bound: 27
        # bytes of text a value where the writer's are ~18 on average)
        near = short_spec(4.0)
        near["simulation"].update(dt=0.001, output_dt=0.001)
        st, _, b = request(srv, "POST", "/api/v1/simulations", json.dumps(near))
        ok(st == 201, "a result under the limit (4,001 samples) runs: %s %s" % (st, b[:200]))
        r2 = rss_mb(srv)
        # the store keeps it: at most the limit, plus 8 MB of allocator slack
        ok(r2 - r1 < limit_mb + 8, "RSS after it: %.1f -> %.1f MB (limit %d MB)" % (r1, r2, limit_mb))
        print("memory: RSS %.1f MB at start, %.1f after the refused 10^6-sample spec, %.1f after a "
              "4,001-sample result" % (r0, r1, r2), flush=True)
        # 300 variants varying only the support stiffness (one rigid twin)
        base = short_spec(1.0)
        base["simulation"].update(output_dt=0.001)  # 1,001 samples: ~1.2 MB a variant's document
        study = {"name": "readloop", "base": base,
                 "vary": [{"path": "base.sdes[*].z.c", "range": {"from": 5e5, "to": 5e6, "n": 300}}]}
        st, _, b = request(srv, "POST", "/api/v1/studies?wait=1", json.dumps(study), timeout=120)
        ok(st == 201, "the 300-variant study: %s %s" % (st, b[:200]))
        sid = json.loads(b).get("id", "none") if st == 201 else "none"
        get(srv, "/api/v1/studies/%s/variants/0" % sid)
        r3 = rss_mb(srv)
        sizes, worst = [], r3
        for k in range(300):
            st, _, b = get(srv, "/api/v1/studies/%s/variants/%d" % (sid, k), timeout=30)
            if st != 200:
                break
            sizes.append(len(b))
            worst = max(worst, rss_mb(srv))
        r4 = rss_mb(srv)
        ok(len(sizes) == 300, "all 300 variants read (%d)" % len(sizes))
        total = sum(sizes) / 1048576.0
        print("read loop: %d documents, %.0f MB in all (%.2f MB each); RSS %.1f MB before, %.1f after, "
              "%.1f at most" % (len(sizes), total, total / max(1, len(sizes)), r3, r4, worst), flush=True)
        # the cache holds at most --max-result-bytes, a document being made
        # and one being sent lie beside it, and the allocator keeps freed
        # blocks: under 2 MiB at the top of each of its per-thread arenas
        # (the server sets M_TRIM_THRESHOLD; 4 threads here), and what lies
        # between blocks in use (measured: 14.8 MB of growth in all; 31.7 MB
        # with glibc's default threshold, which grows with the blocks freed)
        bound = limit_mb + 2 * max(sizes or [0]) / 1048576.0 + 6
        ok(worst - r3 < bound, "RSS grew %.1f MB over the read loop (bound %.1f MB; %.0f MB were read)"
           % (worst - r3, bound, total))
        after(srv, "the memory limits")
    finally:
        rc, _ = srv.stop()
        ok(rc == 0, "server exits 0 (rc %s)" % rc)


def timed_post(srv, path, body, timeout=60):
    t0 = time.time()
    st, h, b = request(srv, "POST", path, json.dumps(body), timeout=timeout)
    return st, h, b, time.time() - t0


def wall():
    """--max-wall bounds the whole job (run, result, pictures, report). The
    limit is set from this machine's own cost of each job, measured first
    without a limit on one worker: a quarter of the quicker of the two, so
    that every job is well over it however fast the machine is; each then
    answers 422 naming the limit within the limit plus a second."""
    spec = short_spec(12.0)
    spec["simulation"]["output_dt"] = 0.001
    cases = (("/api/v1/simulations?images=inline", "inline pictures"),
             ("/api/v1/reports", "a PDF report"))
    srv = Server("--workers", "1", "--max-wall", "600")
    try:
        cost = [timed_post(srv, path, spec, timeout=120) for path, _ in cases]
        cost = [(st, t) for st, _, _, t in cost]
    finally:
        srv.stop()
    print("without a limit: %s" % ", ".join("%s %d in %.2f s" % (w, st, t) for (_, w), (st, t) in zip(cases, cost)), flush=True)
    ok(all(st in (200, 201) for st, _ in cost), "both jobs run without a limit")
    limit = max(0.05, round(min(t for _, t in cost) / 4, 2))
    flag = "--max-wall %g" % limit
    srv = Server("--workers", "1", "--max-wall", "%g" % limit)
    try:
        for path, what in cases:
            st, _, b, dt = timed_post(srv, path, spec)
            p = json.loads(b) if b.startswith(b"{") else {}
            print("%s with %s: %s in %.2f s" % (flag, what, st, dt), flush=True)
            ok(st == 422 and p.get("type") == "urn:cranedyn:problem:limit-exceeded"
               and flag in p.get("detail", ""),
               "%s over --max-wall: 422 naming the limit (%s) %s" % (what, st, b[:160]))
            ok(health_time(srv)[0], "healthy after %s" % what)
        # a report drawing once begun runs to its end on its worker (the
        # renderer has no cancel hook): the normal run below waits for it
        deadline = time.time() + 15
        while time.time() < deadline and json.loads(get(srv, "/api/v1/health")[2])["queue"]["running"] > 0:
            time.sleep(0.1)
        print("the abandoned drawings ended %.1f s after the last answer" % (time.time() - deadline + 15), flush=True)
        after(srv, "the --max-wall cases")
    finally:
        rc, _ = srv.stop()
        ok(rc == 0, "server exits 0 (rc %s)" % rc)
    # a whole study: --max-study-wall 1 for ~300 runs of 40 s of crane time
    # (each ~40 ms of engine on this machine: ~6 s in all on 2 workers)
    srv = Server("--workers", "2", "--max-study-wall", "1")
    try:
        base = short_spec(40.0)
        base["simulation"]["output_dt"] = 0.1
        study = {"name": "long", "base": base,
                 "vary": [{"path": "base.sdes[*].z.c", "range": {"from": 5e5, "to": 5e6, "n": 300}}]}
        st, h, b, dt = timed_post(srv, "/api/v1/studies?wait=1", study)
        p = json.loads(b) if b.startswith(b"{") else {}
        print("--max-study-wall 1: %s in %.2f s" % (st, dt), flush=True)
        ok(st == 422 and "--max-study-wall 1" in p.get("detail", ""),
           "a study over --max-study-wall: 422 naming it (%s, %.2f s)" % (st, dt))
        doc = {}
        for _ in range(50):
            st, _, b = get(srv, "/api/v1/studies/%s" % p.get("id", "none"))
            doc = json.loads(b) if st == 200 else {}
            if doc.get("status") == "done":
                break
            time.sleep(0.1)
        ok(doc.get("status") == "done" and "--max-study-wall" in doc.get("stopped", ""),
           "the study ends at once, its runs kept, the rest marked: %s" % {k: doc.get(k) for k in ("status", "stopped", "runs_done")})
        cut = [v for v in doc.get("result", {}).get("variants", []) if "max-study-wall" in (v.get("message") or "")]
        ok(0 < len(cut) < 300, "%d of 300 variants not run, named by the limit" % len(cut))
        after(srv, "the study over its wall limit")
    finally:
        rc, _ = srv.stop()
        ok(rc == 0, "server exits 0 (rc %s)" % rc)


def sigterm_study():
    """SIGTERM during a 1,000-variant study: the running single simulation
    finishes and is answered, the study stops at a variant boundary and
    its waiting client gets the runs done; the server exits at once."""
    srv = Server("--workers", "2")
    study = {"name": "thousand", "base": short_spec(2.0),
             "vary": [{"path": "base.sdes[*].z.c", "range": {"from": 5e5, "to": 5e6, "n": 1000}}]}
    got = {}

    def waiter():
        got["study"] = request(srv, "POST", "/api/v1/studies?wait=1", json.dumps(study), timeout=60)

    def single():
        got["sim"] = request(srv, "POST", "/api/v1/simulations", json.dumps(short_spec(30.0)), timeout=60)
    tw = threading.Thread(target=waiter)
    tw.start()
    deadline = time.time() + 20  # the parse of 1,000 variants comes first
    while metric(srv, "cranedyn_work_total", '{kind="study_run"}') < 50 and time.time() < deadline:
        time.sleep(0.05)
    e0 = metric(srv, "cranedyn_store_entries")
    ts = threading.Thread(target=single)
    ts.start()
    # until the single simulation is in (its entry is listed just before its
    # job is queued): a state, not a time
    until(lambda: metric(srv, "cranedyn_store_entries") > e0)
    t0 = time.time()
    srv.proc.send_signal(15)
    tw.join()
    ts.join()
    rc, log = srv.stop()
    dt = time.time() - t0
    st, _, b = got.get("study", (0, {}, b""))
    doc = json.loads(b) if b.startswith(b"{") else {}
    print("SIGTERM during a 1,000-variant study: exit in %.2f s, study %s with %s of %s runs done"
          % (dt, st, doc.get("runs_done"), doc.get("runs_total")), flush=True)
    ok(rc == 0, "exit 0 after SIGTERM (%.2f s, rc %s)" % (dt, rc))
    ok(st == 201 and "stopping" in doc.get("stopped", ""), "the waiting study client got its state: %s %s" % (st, doc.get("stopped")))
    variants = doc.get("result", {}).get("variants", [])
    ran = [v for v in variants if v.get("status") == "ok"]
    ok(0 < len(ran) < 1000, "the runs done are kept (%d of 1000)" % len(ran))
    ok(got.get("sim", (0,))[0] == 201, "the single simulation running at SIGTERM finished: %s" % got.get("sim", (0,))[0])


def csv_formulas():
    """Names that a spreadsheet would run as formulas become quoted text
    cells in the CSV; numbers (negative ones too) stay plain numbers."""
    import csv as csvmod
    import io
    srv = Server("--workers", "1")
    try:
        spec = short_spec(0.2)
        names = ["=HYPERLINK(1)", "+cmd", "-2+3", "@SUM(1)"]
        for i, n in enumerate(names):
            spec["links"][i + 1]["name"] = n
        spec["points"][0]["name"] = "=1+1"
        body = json.dumps(spec)
        st, h, b = request(srv, "POST", "/api/v1/simulations", body)
        if st != 201:
            print("spec with formula names: %s %s" % (st, b[:300]))
        ok(st == 201, "a spec whose names look like formulas runs: %s" % st)
        sid = json.loads(b).get("id", "none") if st == 201 else "none"
        st, _, text = get(srv, "/api/v1/simulations/%s/result.csv" % sid)
        text = text.decode()
        head = text.split("\n", 1)[0].split(",")
        risky = [c for c in head if c[:1] in "=+-@\t\r"]
        ok(st == 200 and not risky, "no header cell starts with = + - @ tab or CR: %s" % risky)
        for n in names:
            ok(('"\'%s' % n) in text.split("\n", 1)[0], "%s written as a quoted text cell" % n)
        rows = list(csvmod.reader(io.StringIO(text)))
        ok(len(set(len(r) for r in rows if r)) == 1, "every row has as many cells as the header")
        values = [c for r in rows[1:] for c in r if c]
        neg = [c for c in values if c.startswith("-")]
        ok(neg and all(float(c) < 0 for c in neg) and not any(c.startswith('"') for c in values),
           "value cells are plain numbers, negative ones unquoted (%d negative cells)" % len(neg))
        after(srv, "the formula names")
    finally:
        rc, _ = srv.stop()
        ok(rc == 0, "server exits 0 (rc %s)" % rc)


def out_of_memory():
    """Under an address-space limit (prlimit --as 600 MB; the idle server
    maps ~370 MB), a run whose series alone need 470 MB (10^6 samples,
    allowed here by --max-result-bytes 1e12) runs out of memory: 503 with
    Retry-After, counted, /health degraded until a run succeeds again."""
    srv = Server("--workers", "1", "--max-result-bytes", "1e12", wrap=["prlimit", "--as=%d" % (600 << 20)])
    try:
        ok(simulate(srv)[0], "a normal run under the address-space limit")
        big = short_spec(1000.0)
        big["simulation"]["output_dt"] = 0.001
        st, h, b = request(srv, "POST", "/api/v1/simulations", json.dumps(big))
        p = json.loads(b) if b.startswith(b"{") else {}
        ok(st == 503 and h.get("retry-after") == "1" and p.get("type") == "urn:cranedyn:problem:out-of-memory",
           "out of memory: 503 with Retry-After (%s %s)" % (st, b[:160]))
        ok(metric(srv, "cranedyn_out_of_memory_total", '{where="job"}') == 1, "counted in /metrics")
        st, _, b = get(srv, "/api/v1/health")
        ok(st == 200 and json.loads(b)["status"] == "degraded", "/health says degraded: %s" % b[:60])
        ok(simulate(srv)[0], "the next normal run succeeds")
        time.sleep(0.1)  # the worker counts its run just after answering it
        after(srv, "running out of memory")
    finally:
        rc, _ = srv.stop()
        ok(rc == 0, "server exits 0 (rc %s)" % rc)


def main():
    which = sys.argv[1:] or ["framing", "limits", "keepalive", "bodies", "headers", "memory", "wall", "sigterm", "csv", "oom"]
    if os.environ.get("CD_SANITIZED") and not sys.argv[1:]:
        # ASan keeps freed memory in quarantine and maps terabytes of shadow:
        # RSS bounds and an address-space limit mean nothing there; its
        # slower runs would also miss the wall-time cases' timings
        which = [w for w in which if w not in ("memory", "oom", "wall", "headers")]
        print("sanitized build: memory, oom, wall and the 1,000-socket trickle are left to the normal build")
    if "oom" in which:
        out_of_memory()
    if "csv" in which:
        csv_formulas()
    if "wall" in which:
        wall()
    if "sigterm" in which:
        sigterm_study()
    if "memory" in which:
        memory()
    if "framing" in which:
        framing()
    if "limits" in which:
        limits()
    if "keepalive" in which:
        keepalive_flood()
    if "bodies" in which:
        trickle_bodies()
    if "headers" in which:
        trickle_headers()


if __name__ == "__main__":
    try:
        main()
    except Exception:
        traceback.print_exc()
        T.check(False, "raised")
    T.finish()
