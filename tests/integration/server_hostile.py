"""Hostile requests: a table of bad specs and bad HTTP, each answered with
its 4xx and the server healthy after each; slow clients are cut off by the
body and idle timeouts while others are served."""
import copy
import json
import socket
import time
import traceback

import openapi_check
from server_lib import Checks, Server, short_spec

T = Checks()
ok = T.check


def mod(f):
    s = short_spec(0.2)
    f(s)
    return s


def table():
    sp = json.dumps(short_spec(0.2))
    link0 = lambda k, v: mod(lambda s: s["links"][0].__setitem__(k, v))
    sim = lambda k, v: mod(lambda s: s["simulation"].__setitem__(k, v))
    integ = lambda k, v: mod(lambda s: s["simulation"]["integrator"].__setitem__(k, v))
    knots = 100000
    return [
        # (name, body, status): 400 = not JSON, 422 = JSON that is not a valid spec
        ("duplicate keys", sp.replace('"gravity": 9.81', '"gravity": 9.81, "gravity": -5'), 422),
        ("invalid UTF-8", sp.encode().replace(b'"name": "column"', b'"name": "col\xff\xfeumn"'), 422),
        ("lone surrogate escape", sp.replace('"name": "column"', '"name": "\\ud800"'), 400),
        ("control byte in a string", sp.replace('"name": "column"', '"name": "co\x01lumn"'), 422),
        ("400,000-element array", '{"t":[' + ",".join(["0"] * 400000) + "]}", 422),
        ("100,000 table knots, decreasing", link0("drive", {"profile": "table", "from": 0, "t": list(range(knots, 0, -1)), "acc": [0] * knots}), 422),
        ("deep object nesting", '{"a":' * 5000 + "1" + "}" * 5000, 400),
        ("deep array nesting", "[" * 100000 + "]" * 100000, 400),
        ("negative mass", link0("mass", -5), 422),
        ("zero mass", link0("mass", 0), 422),
        ("NaN mass", sp.replace('"mass": 600', '"mass": NaN'), 400),
        ("infinite mass", sp.replace('"mass": 600', '"mass": 1e999'), 422),
        ("1e308 mass (valid, the run fails)", sp.replace('"mass": 600', '"mass": 1e308'), 422),
        ("mass as string", link0("mass", "600"), 422),
        ("com as string", link0("com", "center"), 422),
        ("inertia of 2 values", link0("inertia", [1, 2]), 422),
        ("unknown joint", link0("joint", "ball"), 422),
        ("unknown profile", mod(lambda s: s["links"][0]["drive"].__setitem__("profile", "sine")), 422),
        ("zero dt", sim("dt", 0), 422),
        ("negative dt", sim("dt", -0.001), 422),
        ("negative t_end", sim("t_end", -1), 422),
        ("1e12 steps", mod(lambda s: s["simulation"].update(t_end=1e9, dt=1e-3)), 422),
        ("output_dt below dt", sim("output_dt", 1e-9), 422),
        ("gamma below 1/2", integ("gamma", 0.2), 422),
        ("max_iter 0", integ("max_iter", 0), 422),
        ("negative tol", integ("tol", -1), 422),
        ("unknown link of a point", mod(lambda s: s["points"][0].__setitem__("link", "nolink")), 422),
        ("unknown point of a load", mod(lambda s: s["loads"][0].__setitem__("point", "nope")), 422),
        ("duplicate link names", mod(lambda s: s["links"][1].__setitem__("name", "column")), 422),
        ("no links", mod(lambda s: s.__setitem__("links", [])), 422),
        ("1000 links", mod(lambda s: s.__setitem__("links", [s["links"][0]] * 1000)), 422),
        ("negative stiffness", mod(lambda s: s["base"]["sdes"][0]["x"].__setitem__("c", -1)), 422),
        ("base null", mod(lambda s: s.__setitem__("base", None)), 422),
        ("sdes as string", mod(lambda s: s["base"].__setitem__("sdes", "x")), 422),
        ("a number", "42", 422),
        ("a string", '"crane"', 422),
        ("null", "null", 422),
        ("true", "true", 422),
        ("truncated", sp[:100], 400),
        ("trailing comma", sp[:-1] + ",}", 400),
        ("single quotes", sp.replace('"', "'"), 400),
        ("empty", "", 400),
        ("whitespace only", "   \n\t ", 400),
        # over --max-body (1 MB): refused from Content-Length before the body is read
        ("1e6-element array", "[" + ",".join(["0"] * 1000000) + "]", 413),
        ("1e6 table knots", link0("drive", {"profile": "table", "from": 0, "t": list(range(1000000)), "acc": [0] * 1000000}), 413),
        ("2 MB string", mod(lambda s: s.__setitem__("name", "x" * 2000000)), 413),
        ("NaN dt", sp.replace('"dt": 0.001', '"dt": NaN'), 400),
        ("negative inertia", link0("inertia", [-1, 121.9, 18.75, 0, 0, 0]), 422),
        ("point at a 2-vector", mod(lambda s: s["points"][0].__setitem__("at", [0.6, 0.0])), 422),
        ("unknown key", mod(lambda s: s.__setitem__("bogus", 1)), 422),
    ]


def huge_name(srv):
    """A crane name of 500,000 bytes (under --max-body): names have no
    length limit, so it is a valid spec that runs, as the same spec with a
    short name does."""
    spec = short_spec(0.2)
    spec["name"] = "x" * 500000
    st, _, b = srv.post_json("/api/v1/validate", json.dumps(spec))
    ok(st == 200 and json.loads(b)["valid"] is True, "a 500,000-byte name: valid (%s %s)" % (st, b[:160]))
    st, _, b = srv.post_json("/api/v1/simulations", json.dumps(spec))
    doc = json.loads(b) if st == 201 else {}
    ok(st == 201 and doc.get("status") == "done", "a 500,000-byte name runs: %s %s" % (st, b[:160]))
    spec["name"] = "short"
    st2, _, b2 = srv.post_json("/api/v1/simulations", json.dumps(spec))
    short = json.loads(b2) if st2 == 201 else {}
    summary = lambda d: {k: v for k, v in ((d.get("result") or {}).get("summary") or {}).items() if k != "engine_ms"}
    ok(summary(doc) and summary(doc) == summary(short), "its summary is the short-named spec's (but its engine_ms)")
    ok(srv.healthy(), "healthy after the 500,000-byte name")


def run_table(srv):
    huge_name(srv)
    cases = table()
    ok(len(cases) >= 40, "at least 40 hostile specs (%d)" % len(cases))
    for name, body, want in cases:
        t0 = time.time()
        for path in ("/api/v1/simulations", "/api/v1/validate"):
            if path.endswith("validate") and want == 422:
                want_here = 200  # validate answers the list of broken rules
            else:
                want_here = want
            data = body if isinstance(body, (str, bytes)) else json.dumps(body)
            if want_here == 413:
                # answered from Content-Length alone: the reply comes while the body is still going out
                data = data if isinstance(data, bytes) else data.encode()
                st, reply = srv.raw(b"POST %s HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                                    b"Content-Length: %d\r\n\r\n" % (path.encode(), len(data)) + data)
                b = reply.partition(b"\r\n\r\n")[2]
            else:
                st, _, b = srv.post_json(path, data)
            ok(st == want_here, "%s on %s: %s (want %s) %s" % (name, path, st, want_here, b[:160]))
            if want_here == 200:
                valid = json.loads(b)["valid"]
                ok(valid is ("run fails" in name), "%s: validate says valid=%s" % (name, valid))
        ok(srv.healthy(), "healthy after %s" % name)
        if time.time() - t0 > 1:
            print("slow: %s %.1f s" % (name, time.time() - t0), flush=True)


def paths():
    """(path, status) of GET requests at routes with bad parameters and at
    files that are not there or lie outside the static root."""
    sid = "0123456789abcdef0123456789abcdef"
    return [
        ("/api/v1/nope", 404),
        ("/api/v1/examples/nope", 404),
        ("/api/v1/examples/..%2f..%2fetc%2fpasswd", 404),
        ("/api/v1/examples/%00", 404),
        ("/api/v1/simulations/zzzz", 404),
        ("/api/v1/simulations/" + sid, 404),
        ("/api/v1/simulations/" + "a" * 5000, 404),
        ("/api/v1/simulations/" + sid + "/images/nope.png", 404),
        ("/api/v1/simulations/" + sid + "/images/..%2f..%2fetc%2fpasswd.png", 404),
        ("/api/v1/simulations/" + sid + "/result.csv", 404),
        ("/api/v1/simulations/../../../etc/passwd", 404),
        ("/../../etc/passwd", 400),
        ("/%2e%2e/%2e%2e/etc/passwd", 400),
        ("/%252e%252e/etc/passwd", 404),
        ("/..%5c..%5cetc%5cpasswd", 400),
        ("/index.html%00.png", 400),
        ("/%c0%ae%c0%ae/etc/passwd", 404),
        ("/.git/config", 404),
    ]


def run_paths(srv):
    for path, want in paths():
        code, reply = srv.raw(b"GET " + path.encode() + b" HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        ok(code == want and b"root:" not in reply, "GET %s: %s (want %s)" % (path[:80], code, want))
        ok(srv.healthy(), "healthy after GET %s" % path[:80])


def raw_http(srv):
    cases = [
        (b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\n" + b"X-Big: " + b"a" * 100000 + b"\r\n\r\n", (413, 431, 400)),
        (b"GARBAGE\r\n\r\n", (400, 0)),  # 0: MHD closes without a reply
        (b"GET /api/v1/health HTTP/9.9\r\nHost: x\r\n\r\n", (505, 400)),
        (b"POST /api/v1/simulations HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: -1\r\n\r\n", (400, 413)),
        (b"POST /api/v1/simulations HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 99999999999999999999\r\n\r\n", (400, 413)),
        (b"POST /api/v1/simulations HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\nzz\r\n", (400,)),
        (b"GET /" + b"a" * 70000 + b" HTTP/1.1\r\nHost: x\r\n\r\n", (414, 413, 431, 400)),
    ]
    for data, want in cases:
        code, _ = srv.raw(data)
        ok(code in want, "raw %r...: %s (want %s)" % (data[:40], code, want))
        ok(srv.healthy(), "healthy after raw %r" % data[:40])


def slow_clients():
    srv = Server("--body-timeout", "2", "--idle-timeout", "3", "--workers", "1")
    try:
        # a body at one byte a second is cut off after --body-timeout
        s = socket.create_connection(("127.0.0.1", srv.port))
        body = json.dumps(short_spec(0.1)).encode()
        s.sendall(b"POST /api/v1/simulations HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                  b"Content-Length: %d\r\n\r\n" % len(body))
        t0 = time.time()
        closed = False
        served = True
        for i in range(12):
            try:
                s.sendall(body[i:i + 1])
            except OSError:
                closed = True
                break
            served &= srv.healthy()  # others are served meanwhile
            time.sleep(1)
        if not closed:
            s.settimeout(5)
            try:
                closed = s.recv(100) == b""
            except socket.timeout:
                closed = False  # still open 5 s later
            except OSError:
                closed = True
        dt = time.time() - t0
        ok(closed, "drip-fed body cut off by the server (%.1f s)" % dt)
        ok(served, "other clients served while one drips")
        s.close()
        # headers that never end: closed by the idle timeout
        s = socket.create_connection(("127.0.0.1", srv.port))
        s.sendall(b"GET /api/v1/health HTTP/1.1\r\nHost: x\r\n")
        s.settimeout(10)
        t0 = time.time()
        try:
            data = s.recv(100)
        except socket.timeout:
            data = None  # still open 10 s later
        except OSError:
            data = b""
        dt = time.time() - t0
        ok(data == b"" and dt > 2, "unfinished headers closed by the server, not before --idle-timeout 3 "
           "(%.1f s, %r)" % (dt, data[:30] if data else data))
        s.close()
        ok(srv.healthy(), "healthy after slow clients")
    finally:
        rc, _ = srv.stop()
        ok(rc == 0, "slow-client server exits 0")


def main():
    srv = Server("--workers", "2")
    try:
        run_table(srv)
        run_paths(srv)
        raw_http(srv)
    finally:
        rc, log = srv.stop()
        ok(rc == 0, "server exits 0 after the hostile table (rc %s) %s" % (rc, log[-300:]))
    slow_clients()


if __name__ == "__main__":
    OPENAPI = openapi_check.install(T)  # every answer is checked against its schema
    try:
        main()
    except Exception:
        traceback.print_exc()
        T.check(False, "raised")
    OPENAPI.summary()
    T.finish()
