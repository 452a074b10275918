"""nginx in front of crane-server as shipped in deploy/nginx/cranedyn.conf:
TLS with a self-signed certificate made here, the page and the API
through it, slow clients and framing attacks through it. nginx runs in
the foreground with its own prefix under build/, on a loopback port, and
is stopped at the end; attackers from 127.0.0.1, the normal client from
127.0.0.2."""
import json
import os
import re
import shutil
import signal
import socket
import ssl
import subprocess
import time
import traceback

from server_guard import CLIENT, SMUGGLED, framing_cases, metric
from server_lib import ROOT, Checks, Server, free_port, parse_response, short_spec, start_nginx

T = Checks()
ok = T.check
PREFIX = os.path.join(ROOT, "build", "nginx-test")
CONF = os.path.join(ROOT, "deploy", "nginx", "cranedyn.conf")


class Nginx:
    """nginx -p PREFIX in the foreground with the shipped server block."""

    def __init__(self, upstream_port):
        shutil.rmtree(PREFIX, ignore_errors=True)
        for d in ("conf", "logs", "tmp"):
            os.makedirs(os.path.join(PREFIX, d))
        self.cert = os.path.join(PREFIX, "conf", "cert.pem")
        key = os.path.join(PREFIX, "conf", "key.pem")
        subprocess.run(["openssl", "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1",
                        "-nodes", "-keyout", key, "-out", self.cert, "-days", "1", "-subj", "/CN=localhost",
                        "-addext", "subjectAltName=DNS:localhost,IP:127.0.0.1"], check=True, capture_output=True)
        self.port = free_port()
        text = open(CONF).read()
        repl = {"CRANEDYN_UPSTREAM": "server 127.0.0.1:%d;" % upstream_port,
                "CRANEDYN_LISTEN": "listen 127.0.0.1:%d ssl backlog=4096;" % self.port,
                "CRANEDYN_CERT": "ssl_certificate %s;" % self.cert,
                "CRANEDYN_KEY": "ssl_certificate_key %s;" % key}
        lines = []
        for line in text.split("\n"):
            m = re.search(r"# (CRANEDYN_\w+)", line)
            if m:
                line = re.match(r"\s*", line).group(0) + repl.pop(m.group(1))
            lines.append(line)
        assert not repl, "markers missing in the shipped config: %s" % repl
        self.proc = start_nginx(PREFIX, "\n".join(lines), self.port)
        self.ctx = ssl.create_default_context(cafile=self.cert)

    def tls(self, src=CLIENT, timeout=10):
        raw = socket.create_connection(("127.0.0.1", self.port), timeout=timeout, source_address=(src, 0))
        return self.ctx.wrap_socket(raw, server_hostname="localhost")

    def exchange(self, data, src=CLIENT, timeout=5):
        """Sends data over TLS; reads until nginx closes or timeout."""
        s = self.tls(src, timeout)
        s.sendall(data)
        buf, t0 = b"", time.time()
        try:
            while time.time() - t0 < timeout:
                c = s.recv(65536)
                if not c:
                    break
                buf += c
        except (socket.timeout, ssl.SSLError, OSError):
            pass
        s.close()
        return buf

    def request(self, method, path, body=None, src=CLIENT, timeout=30):
        head = "%s %s HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n" % (method, path)
        data = b""
        if body is not None:
            data = body.encode() if isinstance(body, str) else body
            head += "Content-Type: application/json\r\nContent-Length: %d\r\n" % len(data)
        buf = self.exchange(head.encode() + b"\r\n" + data, src, timeout)
        st, hd, rest = parse_response(buf)
        if hd.get("transfer-encoding") == "chunked":
            rest = dechunk(rest)
        return st, hd, rest

    def stop(self):
        self.proc.send_signal(signal.SIGQUIT)  # graceful
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        return self.proc.returncode


def dechunk(b):
    out = b""
    while b:
        size, _, b = b.partition(b"\r\n")
        n = int(size.split(b";")[0] or b"0", 16)
        if n == 0:
            break
        out += b[:n]
        b = b[n + 2:]
    return out


def health_time(ng):
    t0 = time.time()
    try:
        st, _, b = ng.request("GET", "/api/v1/health", timeout=5)
        good = st == 200 and json.loads(b)["status"] == "ok"
    except Exception:
        good = False
    return good, time.time() - t0


def after(ng, what, q_ref):
    good, dt = health_time(ng)
    ok(good and dt < 1, "healthy through nginx after %s (%.2f s)" % (what, dt))
    st, _, b = ng.request("POST", "/api/v1/simulations", json.dumps(short_spec(0.3)))
    ok(st == 201 and json.loads(b)["result"]["q"] == q_ref, "a normal simulation through nginx after %s: %s" % (what, st))


def page_and_api(ng, srv):
    st, hd, b = ng.request("GET", "/")
    ok(st == 200 and hd.get("content-type", "").startswith("text/html") and b"<html" in b.lower(),
       "the page through nginx: %s %s" % (st, hd.get("content-type")))
    ok("default-src 'self'" in hd.get("content-security-policy", "") and "max-age" in hd.get("strict-transport-security", ""),
       "the page's CSP passes through, HSTS added")
    st, _, b = ng.request("GET", "/api/v1/examples")
    ok(st == 200 and b"examples" in b, "the API through nginx: examples %s" % st)
    body = json.dumps(short_spec(0.3))
    st, _, b = srv.post_json("/api/v1/simulations", body)
    q_ref = json.loads(b)["result"]["q"]
    st, hd, b = ng.request("POST", "/api/v1/simulations", body)
    ok(st == 201 and json.loads(b)["result"]["q"] == q_ref, "a simulation through nginx equals the direct one: %s" % st)
    st, _, b = ng.request("GET", hd.get("location", "/none") + "/result.csv")
    ok(st == 200 and b.startswith(b"t_s,"), "its CSV through nginx: %s" % st)
    big = b"[" + b",".join([b"0"] * 600000) + b"]"
    st, _, _ = ng.request("POST", "/api/v1/simulations", big)
    ok(st == 413, "a body over 1 MB is refused by nginx: %s" % st)
    return q_ref


def slow_clients(ng, srv, q_ref):
    """1,000 sockets that never finish a TLS handshake, 50 that trickle a
    request header and 20 that trickle a body, for 12 s: the normal client
    is served within 1 s each time, the body tricklers never reach the
    service, and nginx has closed every trickler by its 10 s timeouts."""
    raws = []
    for _ in range(1000):
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        s.setblocking(False)
        s.connect_ex(("127.0.0.1", ng.port))
        raws.append(s)
    heads, bodies = [], []
    for i in range(70):
        try:
            s = ng.tls(src="127.0.0.1", timeout=5)
        except OSError:
            continue
        if i < 50:
            s.sendall(b"GET /api/v1/health HTTP/1.1\r\nHost: localhost\r\nX-Filler: ")
            heads.append(s)
        else:
            s.sendall(b"POST /api/v1/simulations HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\n"
                      b"Content-Length: 1000\r\n\r\n{")
            bodies.append(s)
        s.setblocking(False)
    times, bad, active = [], 0, []
    t_end = time.time() + 12.5
    hello = b"\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03"  # a ClientHello that never ends
    tick = 0
    while time.time() < t_end:
        for s in raws:
            try:
                s.send(hello[tick % len(hello):tick % len(hello) + 1])
            except OSError:
                pass
        for s in heads:
            try:
                s.send(b"a")
            except (OSError, ssl.SSLError):
                pass
        if tick % 4 == 0:  # the body every 2 s: within nginx's 10 s between reads
            for s in bodies:
                try:
                    s.send(b" ")
                except (OSError, ssl.SSLError):
                    pass
        good, dt = health_time(ng)
        times.append(dt)
        bad += not good
        active.append(metric(srv, "cranedyn_http_requests_active"))
        tick += 1
        time.sleep(0.25)

    def closed(s):
        try:
            return s.recv(1) == b""
        except (BlockingIOError, ssl.SSLWantReadError):
            return False
        except (OSError, ssl.SSLError):
            return True
    n_raw = sum(closed(s) for s in raws)
    n_head = sum(closed(s) for s in heads)
    slow = [(i, round(t, 2)) for i, t in enumerate(times) if t >= 0.5]
    print("through nginx: %d health probes (slow ones: %s), worst %.3f s; closed by nginx after 12.5 s: %d of %d handshakes, "
          "%d of %d headers; service requests in progress at most %d"
          % (len(times), slow, max(times), n_raw, len(raws), n_head, len(heads), max(active)), flush=True)
    ok(bad == 0 and max(times) < 1, "normal client served within 1 s during the slow clients (%d probes, %d bad, worst %.3f s)"
       % (len(times), bad, max(times)))
    ok(n_raw == len(raws) and n_head == len(heads), "every handshake and header trickler closed by client_header_timeout 10 s")
    ok(max(active) <= 2, "the body tricklers never reached the service (requests in progress <= 2: %d)" % max(active))
    for s in raws + heads + bodies:
        s.close()
    after(ng, "the slow clients", q_ref)


def framing(ng, srv, q_ref):
    """Each framing case of server_guard.py through nginx: nginx refuses it
    or re-frames it; the service never sees bad framing and no smuggled
    request is answered out of a refused one."""
    bad0 = metric(srv, "cranedyn_guard_total", '{reason="bad_framing"}')
    passed = []
    for name, data, _ in framing_cases():
        data = data.replace(b"Host: x", b"Host: localhost")
        buf = ng.exchange(data + SMUGGLED, timeout=1.5)
        try:
            st = int(buf.split(b" ", 2)[1])
        except (IndexError, ValueError):
            st = 0
        answers = len(re.findall(rb"(?:^|\r\n)HTTP/1\.1 \d\d\d ", buf))
        by_service = b"problem+json" in buf.partition(b"\r\n\r\n")[0]
        print("  through nginx, %s: %d%s%s" % (name, st, " (from the service)" if by_service else "",
                                                ", then the pipelined request" if answers > 1 else ""))
        passed.append(name) if by_service else None
        # nginx refuses the case, or frames it itself (a bare LF, which RFC
        # 9112 lets a recipient take as a line end; control bytes in a value,
        # which it forwards and the service refuses): the bytes after it are
        # then a request of nginx's framing, answered in order, never a
        # request smuggled out of the body
        ok(st in (200, 400, 501) and answers <= 2, "%s through nginx: %d, %d answers" % (name, st, answers))
    for name in ("two different Content-Length", "Content-Length with Transfer-Encoding",
                 "Transfer-Encoding: xchunked", "a NUL in a field value", "HTTP/1.1 without Host"):
        data = dict((n, d) for n, d, _ in framing_cases())[name].replace(b"Host: x", b"Host: localhost")
        buf = ng.exchange(data, timeout=3)
        ok(buf[9:12] in (b"400", b"501"), "%s: nginx answers %r" % (name, buf[9:12]))
    bad1 = metric(srv, "cranedyn_guard_total", '{reason="bad_framing"}')
    ok(bad1 - bad0 == len(passed), "what nginx let through the service refused itself: %d (%s)"
       % (bad1 - bad0, ", ".join(passed)))
    after(ng, "the framing cases", q_ref)


def main():
    if not shutil.which("nginx"):
        ok(False, "nginx is not installed (scripts/deps.txt: test nginx)")
        return
    srv = Server("--workers", "2", "--max-per-client", "0")
    ng = None
    try:
        ng = Nginx(srv.port)
        q_ref = page_and_api(ng, srv)
        framing(ng, srv, q_ref)
        slow_clients(ng, srv, q_ref)
    finally:
        if ng:
            rc = ng.stop()
            ok(rc == 0, "nginx stops cleanly (rc %s)" % rc)
        rc, _ = srv.stop()
        ok(rc == 0, "server exits 0 (rc %s)" % rc)


if __name__ == "__main__":
    try:
        main()
    except Exception:
        traceback.print_exc()
        T.check(False, "raised")
    T.finish()
