"""Helpers of the server integration tests: start the real crane-server on
an ephemeral loopback port, talk real HTTP, count checks."""
import http.client
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BIN = os.path.join(ROOT, os.environ.get("CD_SERVER_BIN", "build/crane-server"))
CLI = os.path.join(ROOT, os.environ.get("CD_CLI_BIN", "build/cranesim"))
OUT = os.path.join(ROOT, "build", "test-out")


class Checks:
    """Counts passed and failed checks; prints failures as they happen."""

    def __init__(self):
        self.passed = 0
        self.failed = 0

    def check(self, cond, what):
        if cond:
            self.passed += 1
        else:
            self.failed += 1
            print("FAIL " + what, flush=True)
        return cond

    def finish(self):
        print("%d passed, %d failed" % (self.passed, self.failed), flush=True)
        sys.exit(1 if self.failed else 0)


class Server:
    """A crane-server process on 127.0.0.1 with an ephemeral port."""

    on_response = None  # called with (method, path, status, headers, body) of every request

    def __init__(self, *args, static=None, wrap=()):
        """wrap: a command prefix, e.g. valgrind and its options."""
        os.makedirs(OUT, exist_ok=True)
        self.log = open(os.path.join(OUT, "server-%d.log" % time.time_ns()), "w+")
        cmd = list(wrap) + [BIN, "--port", "0", "--bind", "127.0.0.1"]
        if static:
            cmd += ["--static", static]
        cmd += list(args)
        env = dict(os.environ)
        supp = os.path.join(ROOT, "tests", "integration", "lsan.supp")
        if "suppressions=" not in env.get("LSAN_OPTIONS", ""):
            env["LSAN_OPTIONS"] = (env.get("LSAN_OPTIONS", "") + ":suppressions=" + supp).lstrip(":")
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=self.log, cwd=ROOT, env=env)
        line = self.proc.stdout.readline().decode().strip()
        if not line.isdigit():
            raise RuntimeError("server did not print its port: %r" % line)
        self.port = int(line)

    def conn(self, timeout=60):
        return http.client.HTTPConnection("127.0.0.1", self.port, timeout=timeout)

    def request(self, method, path, body=None, headers=None, timeout=60):
        """(status, headers dict lower-cased, body bytes) on a new connection."""
        c = self.conn(timeout)
        h = dict(headers or {})
        if body is not None and not isinstance(body, bytes):
            body = body.encode()
        c.request(method, path, body=body, headers=h)
        r = c.getresponse()
        data = r.read()
        hd = {k.lower(): v for k, v in r.getheaders()}
        c.close()
        if self.on_response:
            self.on_response(method, path, r.status, hd, data)
        return r.status, hd, data

    def get(self, path, **kw):
        return self.request("GET", path, **kw)

    def post_json(self, path, obj, headers=None, timeout=120):
        h = {"Content-Type": "application/json"}
        h.update(headers or {})
        body = obj if isinstance(obj, (str, bytes)) else json.dumps(obj)
        return self.request("POST", path, body=body, headers=h, timeout=timeout)

    def raw(self, data, timeout=10):
        """Sends raw bytes; returns the status line's code (0 if none) and the reply."""
        s = socket.create_connection(("127.0.0.1", self.port), timeout=timeout)

        def send():
            try:
                s.sendall(data)
            except OSError:
                pass
        sender = threading.Thread(target=send)
        sender.start()
        buf = b""
        try:
            while True:
                chunk = s.recv(65536)
                if not chunk:
                    break
                buf += chunk
                if b"\r\n\r\n" in buf:
                    head, _, rest = buf.partition(b"\r\n\r\n")
                    cl = [l for l in head.split(b"\r\n") if l.lower().startswith(b"content-length:")]
                    if cl and len(rest) >= int(cl[0].split(b":")[1]):
                        break
        except OSError:
            pass
        try:
            s.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        sender.join()
        s.close()
        try:
            code = int(buf.split(b" ", 2)[1])
        except (IndexError, ValueError):
            code = 0
        return code, buf

    def healthy(self):
        try:
            st, _, body = self.get("/api/v1/health", timeout=10)
            return st == 200 and json.loads(body)["status"] == "ok"
        except Exception:
            return False

    def stop(self, sig=signal.SIGTERM, timeout=60):
        """Signals the server and returns its exit code and stderr text."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            rc = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            rc = self.proc.wait()
        self.log.seek(0)
        text = self.log.read()
        self.log.close()
        self.proc.stdout.close()
        return rc, text


def reference_spec():
    with open(os.path.join(ROOT, "data", "paper-crane.json")) as f:
        return json.load(f)


def many_parts_spec(nsde=40, npoint=300, nload=300, name="p" * 300, t_end=None):
    """The reference crane with nsde SDEs, npoint tracked points and nload
    loads (copies of the first; the added loads of 1 kg), the last added of
    each and the crane itself named name: the engine sizes all of it from
    the spec (no compiled-in limit)."""
    s = reference_spec()
    s["name"] = name
    sdes = s["base"]["sdes"]
    for i in range(len(sdes), nsde):
        e = dict(sdes[0], name=name if i == nsde - 1 else "S%d" % i)
        sdes.append(e)
    pts = s["points"]
    for i in range(len(pts), npoint):
        pts.append(dict(pts[0], name=name if i == npoint - 1 else "Q%d" % i))
    loads = s["loads"]
    for i in range(len(loads), nload):
        loads.append(dict(loads[0], name=name if i == nload - 1 else "W%d" % i, mass=1.0))
    if t_end is not None:
        s["simulation"]["t_end"] = t_end
    return s


def short_spec(t_end=0.3):
    """The reference crane over a short time (the test is not about the run)."""
    s = reference_spec()
    s["simulation"]["t_end"] = t_end
    return s


def free_port():
    """A loopback TCP port nobody listens on (for a process that takes no port 0)."""
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def start_nginx(prefix, site, port):
    """nginx -p prefix in the foreground with the server block(s) site (text,
    written to prefix/conf/cranedyn.conf) inside a minimal http block, once
    it answers on port; the Popen (stop it with SIGQUIT)."""
    for d in ("conf", "logs", "tmp"):
        os.makedirs(os.path.join(prefix, d), exist_ok=True)
    with open(os.path.join(prefix, "conf", "cranedyn.conf"), "w") as f:
        f.write(site)
    t = os.path.join(prefix, "tmp")
    main = ("%sworker_processes 1;\ndaemon off;\nworker_rlimit_nofile 8192;\npid %s/nginx.pid;\n"
            "error_log %s/logs/error.log warn;\nevents { worker_connections 4096; }\n"
            "http {\n  access_log off;\n  client_body_temp_path %s/body;\n  proxy_temp_path %s/proxy;\n"
            "  fastcgi_temp_path %s/fcgi;\n  uwsgi_temp_path %s/uwsgi;\n  scgi_temp_path %s/scgi;\n"
            "  include %s/conf/cranedyn.conf;\n}\n"
            % ("user root;\n" if os.geteuid() == 0 else "", prefix, prefix, t, t, t, t, t, prefix))
    conf = os.path.join(prefix, "conf", "nginx.conf")
    with open(conf, "w") as f:
        f.write(main)
    proc = subprocess.Popen(["nginx", "-p", prefix, "-c", conf, "-e", os.path.join(prefix, "logs", "error.log")],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 10
    while time.time() < deadline:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            return proc
        except OSError:
            if proc.poll() is not None:
                raise RuntimeError("nginx did not start: %s" % proc.stderr.read()[:500])
            time.sleep(0.05)
    return proc


def metric(srv, name):
    """The value of an unlabelled metric of srv's /metrics (0 if not listed)."""
    for line in srv.get("/metrics")[2].decode().splitlines():
        if line.startswith(name + " "):
            return float(line.split()[1])
    return 0.0


def parse_response(buf):
    """(status, headers lower-cased, rest) of the raw bytes of one answer."""
    head, _, rest = buf.partition(b"\r\n\r\n")
    try:
        st = int(head.split(b" ", 2)[1])
    except (IndexError, ValueError):
        st = 0
    hd = {}
    for line in head.split(b"\r\n")[1:]:
        k, _, v = line.partition(b":")
        hd[k.decode().lower()] = v.strip().decode()
    return st, hd, rest
