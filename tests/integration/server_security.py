"""Security of crane-server: it listens on loopback unless told otherwise;
with --token every API route and /metrics need `Authorization: Bearer`,
health, the page and its files do not (a browser loads the page before it
has a token); no file outside --static is served (symlinks out, encoded
dots and slashes, double encoding); every answer carries
X-Content-Type-Options: nosniff and the page a restrictive CSP."""
import json
import os
import re
import shutil
import subprocess
import traceback

import openapi_check
from server_lib import BIN, OUT, ROOT, Checks, Server, short_spec

T = Checks()
OPENAPI = openapi_check.install(T)  # every answer is checked against its schema
ok = T.check
TOKEN = "t0k-" + "9" * 28
AUTH = {"Authorization": "Bearer " + TOKEN}


def make_static():
    d = os.path.join(OUT, "static-sec")
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(os.path.join(d, "js"))
    with open(os.path.join(d, "index.html"), "w") as f:
        f.write("<!doctype html><title>cranedyn</title>")
    with open(os.path.join(d, "js", "app.js"), "w") as f:
        f.write("console.log(1);")
    os.symlink("/etc/passwd", os.path.join(d, "passwd"))          # a file link out
    os.symlink("/etc", os.path.join(d, "etc"))                    # a directory link out
    os.symlink(os.path.join(ROOT, "data"), os.path.join(d, "js", "data"))  # out, into the repo
    return d


def listen_addresses(pid):
    """Local addresses (hex ip:port) of the sockets pid listens on (IPv4)."""
    inodes = set()
    for fd in os.listdir("/proc/%d/fd" % pid):
        try:
            t = os.readlink("/proc/%d/fd/%s" % (pid, fd))
        except OSError:
            continue
        m = re.match(r"socket:\[(\d+)\]", t)
        if m:
            inodes.add(m.group(1))
    out = []
    with open("/proc/net/tcp") as f:
        for line in f.readlines()[1:]:
            p = line.split()
            if p[3] == "0A" and p[9] in inodes:  # 0A = LISTEN
                out.append(p[1])
    return out


def loopback_default():
    p = subprocess.Popen([BIN, "--port", "0"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, cwd=ROOT)
    try:
        port = int(p.stdout.readline())
        addrs = listen_addresses(p.pid)
        ok(addrs == ["0100007F:%04X" % port], "without --bind it listens on 127.0.0.1 only: %s" % addrs)
    finally:
        p.terminate()
        p.wait(30)
        p.stdout.close()


def token():
    srv = Server("--workers", "1", "--token", TOKEN, static=make_static())
    try:
        st, h, b = srv.post_json("/api/v1/simulations", short_spec(0.05), headers=AUTH)
        ok(st == 201, "a run with the token: %s" % st)
        sid = json.loads(b)["id"]
        doc = json.loads(srv.get("/api/v1/openapi.json", headers=AUTH)[2])
        n = 0
        for path, item in doc["paths"].items():
            url = path.replace("{id}", sid).replace("{path}", "index.html")
            url = url.replace("{name}", "final" if "images" in path else "reference")
            public = path in ("/api/v1/health", "/", "/{path}")
            for method in item:
                def call(headers):
                    if method == "post":
                        return srv.post_json(url, short_spec(0.05), headers=headers)[0]
                    return srv.request(method.upper(), url, headers=headers)[0]
                bare, wrong, right = call({}), call({"Authorization": "Bearer nope"}), call(AUTH)
                n += 1
                if public:
                    ok(bare == 200 and right == 200, "%s %s is public: %s %s" % (method, url, bare, right))
                else:
                    # with the token the route answers on its own terms (a study
                    # id that is a simulation's is 404, a spec that is no study 422)
                    ok(bare == 401 and wrong == 401 and right != 401 and right < 500,
                       "%s %s needs the token: none %s, wrong %s, right %s" % (method, url, bare, wrong, right))
        ok(n >= 10, "every documented route tried (%d)" % n)
        for path in ("/metrics", "/api/v1/simulations/%s/result.csv" % sid):
            st, h, _ = srv.get(path)
            ok(st == 401 and "bearer" in h.get("www-authenticate", "").lower(), "%s: 401 with WWW-Authenticate" % path)
        for bad in ("Bearer", "Bearer ", "Basic " + TOKEN, "Bearer " + TOKEN + "x", "Bearer " + TOKEN[:-1], TOKEN):
            ok(srv.get("/api/v1/examples", headers={"Authorization": bad})[0] == 401, "refused: Authorization %r" % bad[:20])
        for path in ("/", "/index.html", "/js/app.js"):
            ok(srv.get(path)[0] == 200, "static %s public with --token" % path)
        # a preflight carries no credentials (browsers never send them)
        ok(srv.request("OPTIONS", "/api/v1/simulations")[0] == 204, "OPTIONS without the token: 204")
    finally:
        rc, _ = srv.stop()
        ok(rc == 0, "token server exits 0")


def outside_static():
    srv = Server("--workers", "1", static=make_static())
    try:
        for path in ("/passwd", "/etc/passwd", "/etc/hostname", "/js/data/paper-crane.json",
                     "/../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "/%2E%2E/%2E%2E/etc/passwd",
                     "/js/..%2f..%2f..%2fetc%2fpasswd", "/js/%2e%2e%2f%2e%2e%2fdata/paper-crane.json",
                     "/%252e%252e/%252e%252e/etc/passwd", "/..%5c..%5cetc%5cpasswd", "/./../etc/passwd",
                     "//etc/passwd", "/js/../../etc/passwd", "/%2fetc%2fpasswd", "/etc%2fpasswd",
                     "/%c0%ae%c0%ae/etc/passwd", "/index.html/../../etc/passwd", "/%00../etc/passwd"):
            code, reply = srv.raw(b"GET " + path.encode() + b" HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
            leaked = b"root:" in reply or b"links" in reply or b"localhost" in reply
            ok(code in (400, 404) and not leaked, "not served: %s (%s)" % (path, code))
        ok(srv.get("/js/app.js")[0] == 200 and srv.get("/js/./app.js")[0] == 200, "files inside are served")
        ok(srv.healthy(), "healthy after the traversal attempts")
    finally:
        rc, _ = srv.stop()
        ok(rc == 0, "static server exits 0")


def headers():
    srv = Server("--workers", "1", static=make_static())
    try:
        st, h, b = srv.post_json("/api/v1/simulations", short_spec(0.05))
        loc = h["location"]
        answers = {
            "health": srv.get("/api/v1/health"), "page": srv.get("/"), "asset": srv.get("/js/app.js"),
            "entry": srv.get(loc), "png": srv.get(loc + "/images/final.png"), "csv": srv.get(loc + "/result.csv"),
            "metrics": srv.get("/metrics"), "openapi": srv.get("/api/v1/openapi.json"),
            "404": srv.get("/nope"), "405": srv.request("DELETE", "/api/v1/health"),
            "415": srv.request("POST", "/api/v1/validate", body="{}", headers={"Content-Type": "text/plain"}),
            "422": srv.post_json("/api/v1/validate", "[]"), "201": (st, h, b),
        }
        for name, (st, h, _) in answers.items():
            ok(h.get("x-content-type-options") == "nosniff", "nosniff on %s (%s)" % (name, st))
        for name in ("page",):
            csp = answers[name][1].get("content-security-policy", "")
            d = {p.split()[0]: p.split()[1:] for p in csp.split(";") if p.strip()}
            ok(d.get("default-src") == ["'self'"], "CSP default-src 'self': %s" % csp)
            ok(d.get("script-src") == ["'self'"], "CSP scripts only from the page's origin, no inline or eval")
            ok(d.get("object-src") == ["'none'"] and d.get("base-uri") == ["'none'"], "CSP no plugins, no <base>")
            ok(d.get("frame-ancestors") == ["'none'"], "CSP no framing")
            ok(all("*" not in v for vs in d.values() for v in vs), "CSP has no wildcard source")
        ok(answers["page"][1].get("referrer-policy") == "no-referrer", "Referrer-Policy on the page")
    finally:
        rc, _ = srv.stop()
        ok(rc == 0, "headers server exits 0")


for fn in (loopback_default, token, outside_static, headers):
    try:
        fn()
    except Exception:
        traceback.print_exc()
        T.check(False, "%s raised" % fn.__name__)
OPENAPI.summary()
T.finish()
