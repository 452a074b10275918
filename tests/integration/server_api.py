"""Every route and status of crane-server over real HTTP, a table of bad
inputs (each followed by a health check), static files, CORS, token,
metrics and the OpenAPI document against what the server answers."""
import base64
import copy
import json
import os
import re
import shutil
import subprocess
import time
import traceback

import openapi_check
from server_lib import BIN, OUT, ROOT, Checks, Server, many_parts_spec, reference_spec, short_spec

T = Checks()
ok = T.check
OPENAPI = openapi_check.install(T)  # every answer below is checked against its schema
IMAGES = ["initial", "final", "configurations", "trajectory", "z", "drives", "supports", "base", "profiles"]


def problem(body):
    try:
        return json.loads(body)
    except ValueError:
        return {}


def make_static():
    d = os.path.join(OUT, "static-it")
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(os.path.join(d, "js"))
    with open(os.path.join(d, "index.html"), "w") as f:
        f.write("<!doctype html><title>cranedyn</title>")
    with open(os.path.join(d, "js", "app.js"), "w") as f:
        f.write("console.log(1);")
    os.symlink("/etc/passwd", os.path.join(d, "passwd"))
    return d


def main_server():
    srv = Server("--workers", "2", "--queue", "16", "--max-body", "1048576", static=make_static())
    try:
        routes(srv)
        simulations(srv)
        sizes(srv)
        bad_inputs(srv)
        static_files(srv)
        openapi(srv)
        metrics(srv)
    finally:
        rc, log = srv.stop()
        ok(rc == 0, "server exits 0 on SIGTERM (rc %s)" % rc)
        ok("ERROR: AddressSanitizer" not in log and "runtime error" not in log, "no sanitizer report: " + log[-400:])


def routes(srv):
    st, h, b = srv.get("/api/v1/health")
    j = json.loads(b)
    ok(st == 200 and j["status"] == "ok" and j["workers"] == 2 and "length" in j["queue"], "health %s %s" % (st, b[:200]))
    ok(h.get("content-type") == "application/json", "health content type")
    ok(h.get("x-content-type-options") == "nosniff", "nosniff header")
    st, _, b = srv.get("/api/v1/examples")
    names = [e["name"] for e in json.loads(b)["examples"]]
    ok(st == 200 and names == ["reference", "rigid", "load-at-P1"], "examples list %s" % names)
    for n in names:
        st, _, b = srv.get("/api/v1/examples/" + n)
        ok(st == 200, "example %s: %s" % (n, st))
        spec = json.loads(b)
        st, _, vb = srv.post_json("/api/v1/validate", spec)
        v = json.loads(vb)
        ok(st == 200 and v["valid"] is True and v["errors"] == [], "example %s validates: %s" % (n, vb[:300]))
    ref = json.loads(srv.get("/api/v1/examples/reference")[2])
    ok(ref["base"]["sdes"] == reference_spec()["base"]["sdes"], "reference example is the reference crane")
    ok(json.loads(srv.get("/api/v1/examples/rigid")[2])["base"]["support"] == "rigid", "rigid variant")
    ok(all(l["point"] == "P1" for l in json.loads(srv.get("/api/v1/examples/load-at-P1")[2])["loads"]), "load-at-P1 variant")
    st, h, b = srv.get("/api/v1/examples/nope")
    ok(st == 404 and h.get("content-type") == "application/problem+json", "unknown example 404")
    # validate: a broken spec lists path and rule
    bad = short_spec()
    bad["links"][0]["mass"] = -1
    bad["simulation"]["dt"] = 0
    st, _, b = srv.post_json("/api/v1/validate", bad)
    v = json.loads(b)
    paths = [e["path"] for e in v.get("errors", [])]
    ok(st == 200 and v["valid"] is False and len(paths) >= 2, "validate lists errors: %s" % b[:300])
    ok(any("mass" in p for p in paths) and any("dt" in p for p in paths), "validate paths %s" % paths)
    ok(all(e["rule"] for e in v.get("errors", [])), "every error has a rule")
    st, _, b = srv.post_json("/api/v1/validate", '{"a": [1, 2,\n  3 x]}')
    p = problem(b)
    ok(st == 400 and p.get("line") == 2 and p.get("column", 0) > 0, "validate malformed: %s %s" % (st, b[:200]))
    # methods and unknown routes
    for method, path, allow in [("GET", "/api/v1/simulations", "POST, OPTIONS"), ("DELETE", "/api/v1/health", "GET, HEAD, OPTIONS"),
                                ("POST", "/api/v1/health", "GET, HEAD, OPTIONS"), ("PUT", "/api/v1/validate", "POST, OPTIONS"),
                                ("GET", "/api/v1/validate", "POST, OPTIONS")]:
        st, h, b = srv.request(method, path, body=b"{}" if method in ("POST", "PUT") else None,
                               headers={"Content-Type": "application/json"})
        ok(st == 405 and h.get("allow") == allow, "%s %s -> %s allow %s" % (method, path, st, h.get("allow")))
        ok(problem(b).get("status") == 405, "405 is a problem document")
    for path in ["/api/v1/nope", "/api/v1/simulations/0123456789abcdef0123456789abcdef", "/api/v1/simulations/xyz",
                 "/api/v1/simulations/0123456789abcdef0123456789abcdef/result.csv",
                 "/api/v1/simulations/0123456789abcdef0123456789abcdef/images/final.png", "/api/v2/health", "/nope.html"]:
        st, h, b = srv.get(path)
        ok(st == 404 and problem(b).get("status") == 404, "GET %s -> %s" % (path, st))
    st, h, _ = srv.request("OPTIONS", "/api/v1/simulations")
    ok(st == 204 and h.get("allow") == "POST, OPTIONS" and "access-control-allow-origin" not in h, "OPTIONS without --cors")
    st, h, _ = srv.request("HEAD", "/api/v1/health")
    ok(st == 200, "HEAD health")


def simulations(srv):
    spec = short_spec(0.3)
    st, h, b = srv.post_json("/api/v1/simulations", spec)
    ok(st == 201, "sync POST 201 (%s %s)" % (st, b[:300]))
    if st != 201:
        return
    j = json.loads(b)
    loc = h.get("location", "")
    ok(loc == "/api/v1/simulations/" + j["id"] and re.fullmatch(r"[0-9a-f]{32}", j["id"]), "Location %s" % loc)
    ok(j["status"] == "done" and j["progress"] == 1, "done with progress 1")
    res = j["result"]
    n = len(res["t"])
    ok(n == 31 and abs(res["t"][-1] - 0.3) < 1e-9, "result t has 31 samples to t_end (%d)" % n)  # 0.3 s / 0.01 s + 1
    ok(set(res["points"]) >= {"Pk1", "Pk2", "P1", "P2", "C7"}, "result points")
    ok(all(len(res["points"]["Pk1"][c]) == n for c in "xyz"), "point series have the length of t")
    ok(set(res["drives"]) == {"column", "boom", "arm", "telescope"}, "drives %s" % list(res["drives"]))
    ok(sorted(j["images"]) == sorted(IMAGES), "images map names %s" % sorted(j["images"]))
    ok(j["images"]["final"] == loc + "/images/final.png", "image URL")
    # same entry on GET; the engine text is spliced in byte for byte
    st, _, b2 = srv.get(loc)
    j2 = json.loads(b2)
    ok(st == 200 and j2["status"] == "done" and j2["result"] == res, "GET simulation returns the stored result")
    st, h, csv = srv.get(loc + "/result.csv")
    lines = csv.decode().strip().split("\n")
    ok(st == 200 and h.get("content-type", "").startswith("text/csv") and len(lines) == n + 1, "CSV %s rows %d" % (st, len(lines)))
    first = {}
    for name in IMAGES:
        st, h, png = srv.get(loc + "/images/%s.png" % name)
        ok(st == 200 and h.get("content-type") == "image/png" and png[:8] == b"\x89PNG\r\n\x1a\n", "image %s: %s" % (name, st))
        first[name] = png
    st, _, png = srv.get(loc + "/images/final.png")
    ok(png == first["final"], "image is kept, the same bytes on the second request")
    st, h, png = srv.request("HEAD", loc + "/images/final.png")
    ok(st == 200 and png == b"" and int(h.get("content-length", "0")) == len(first["final"]), "HEAD image")
    st, _, b = srv.get(loc + "/images/nope.png")
    ok(st == 404, "unknown image name 404")
    # inline images: base64 PNG, the same pictures
    st, _, b = srv.post_json("/api/v1/simulations?images=inline", spec)
    ji = json.loads(b)
    ok(st == 201 and sorted(ji["images"]) == sorted(IMAGES), "inline POST 201")
    if st == 201:
        raw = base64.b64decode(ji["images"]["final"])
        ok(raw[:8] == b"\x89PNG\r\n\x1a\n", "inline image is base64 PNG")
        ok(raw == first["final"], "inline image equals the rendered one of the same spec")
        ok(ji["result"]["t"] == res["t"] and ji["result"]["drives"] == res["drives"], "same spec, same numbers")
    # async: 202 at once, progress from 0 to 1
    # 300,000 steps (a second or more of a worker): a poll every 2 ms sees
    # it running unless the poller is not scheduled for all of that time
    long_spec = short_spec(300.0)
    long_spec["simulation"]["output_dt"] = 0.1  # 3001 samples, as many as 30 s at 10 ms
    st, h, b = srv.post_json("/api/v1/simulations?async=1", long_spec)
    ja = json.loads(b)
    ok(st == 202 and ja["status"] in ("queued", "running") and "result" not in ja, "async 202 (%s)" % st)
    loc = h.get("location", "")
    ok(loc == "/api/v1/simulations/" + ja.get("id", ""), "async Location")
    seen = []
    states = []
    deadline = time.time() + 120
    while time.time() < deadline:
        st, _, b = srv.get(loc)
        j = json.loads(b)
        seen.append(j["progress"])
        states.append(j["status"])
        if j["status"] in ("done", "failed"):
            break
        time.sleep(0.002)
    ok(states[-1] == "done" and seen[-1] == 1, "async ends done with progress 1 (%s)" % states[-1:])
    ok(all(a <= b for a, b in zip(seen, seen[1:])), "progress never decreases")
    ok(seen[0] < 0.5 and any(0 < p < 1 for p in seen), "progress seen between 0 and 1: %s" % seen[:5])
    ok("running" in states, "running state seen")
    ok("result" in j and len(j["result"]["t"]) == 3001, "async result")  # 300 s / 0.1 s + 1
    # 422 invalid spec with the list; 400 with line and column
    bad = short_spec()
    bad["links"][1]["mass"] = "heavy"
    st, h, b = srv.post_json("/api/v1/simulations", bad)
    p = problem(b)
    ok(st == 422 and h.get("content-type") == "application/problem+json" and p.get("errors"), "422 %s" % b[:300])
    ok(any("links[1]" in e["path"] for e in p.get("errors", [])), "422 names links[1]")
    st, _, b = srv.post_json("/api/v1/simulations", '{\n "gravity": 9.81,\n "base": {')
    p = problem(b)
    ok(st == 400 and p.get("line", 0) >= 3 and "column" in p, "400 line/column %s" % b[:200])


def bad_inputs(srv):
    spec = json.dumps(short_spec())
    ten_mb = b'{"pad":"' + b"x" * (10 * 1024 * 1024) + b'"}'
    table = [
        ("truncated JSON", "POST", "/api/v1/simulations", spec[: len(spec) // 2], 400),
        ("trailing garbage", "POST", "/api/v1/simulations", spec + " x", 400),
        ("wrong type t_end", "POST", "/api/v1/simulations", spec.replace('"t_end": 0.3', '"t_end": "long"'), 422),
        ("wrong type links", "POST", "/api/v1/simulations", json.dumps(dict(short_spec(), links=7)), 422),
        ("NaN literal", "POST", "/api/v1/simulations", spec.replace('"gravity": 9.81', '"gravity": NaN'), 400),
        ("1e308 mass", "POST", "/api/v1/simulations", spec.replace('"mass": 600', '"mass": 1e308'), 422),
        ("1e999 dt", "POST", "/api/v1/simulations", spec.replace('"dt": 0.001', '"dt": 1e999'), 422),
        ("empty body", "POST", "/api/v1/simulations", "", 400),
        ("empty object", "POST", "/api/v1/simulations", "{}", 422),
        ("array body", "POST", "/api/v1/simulations", "[1,2,3]", 422),
        ("deep nesting", "POST", "/api/v1/validate", "[" * 100000 + "]" * 100000, 400),
        ("wrong method", "DELETE", "/api/v1/simulations", None, 405),
        ("text/plain", "POST", "/api/v1/simulations", spec, 415),
    ]
    for name, method, path, body, want in table:
        headers = {"Content-Type": "text/plain" if name == "text/plain" else "application/json"}
        try:
            st, h, b = srv.request(method, path, body=body, headers=headers)
        except (ConnectionError, OSError) as e:
            st, b = "conn error %s" % e, b""
        ok(st == want, "bad input %s: %s (want %s) %s" % (name, st, want, b[:160]))
        if isinstance(st, int) and st >= 400:
            ok(problem(b).get("status") == st, "bad input %s answered with a problem document" % name)
        ok(srv.healthy(), "healthy after %s" % name)
    # 10 MB body with its Content-Length: 413 before it is read (the reply
    # is read while the body is still being sent)
    code, reply = srv.raw(b"POST /api/v1/simulations HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                          b"Content-Length: %d\r\n\r\n" % len(ten_mb) + ten_mb)
    ok(code == 413 and b"problem+json" in reply, "10 MB body -> 413 (%s)" % code)
    ok(srv.healthy(), "healthy after 10 MB body")
    # 413 before the body is read: only the headers are sent
    code, reply = srv.raw(b"POST /api/v1/simulations HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                          b"Content-Length: 10485760\r\n\r\n")
    ok(code == 413, "early 413 from Content-Length alone (%s)" % code)
    # 413 late: a chunked body with no Content-Length
    chunk = b"x" * 65536
    body = b"".join(b"%x\r\n%s\r\n" % (len(chunk), chunk) for _ in range(20)) + b"0\r\n\r\n"
    code, reply = srv.raw(b"POST /api/v1/simulations HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                          b"Transfer-Encoding: chunked\r\n\r\n" + body)
    ok(code == 413, "late 413 for a chunked body over --max-body (%s)" % code)
    ok(srv.healthy(), "healthy after chunked 413")
    # path traversal, raw (no client-side normalisation)
    for path in [b"/../../etc/passwd", b"/%2e%2e/%2e%2e/etc/passwd", b"/js/%2e%2e/%2e%2e/%2e%2e/etc/passwd",
                 b"/..%2f..%2fetc%2fpasswd", b"/passwd", b"/js/..%5c..%5cetc%5cpasswd", b"/%00/etc/passwd"]:
        code, reply = srv.raw(b"GET " + path + b" HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        ok(code in (400, 404) and b"root:" not in reply, "traversal %s -> %s" % (path.decode(), code))
        ok(srv.healthy(), "healthy after traversal %s" % path.decode())
    # a run that diverges (absurd stiffness): 422 with the failure, entry kept
    wild = short_spec()
    for e in wild["base"]["sdes"]:
        for a in "xyz":
            e[a]["c"] = 1e30
    st, h, b = srv.post_json("/api/v1/simulations", wild)
    p = problem(b)
    ok(st == 422 and p.get("type") == "urn:cranedyn:problem:simulation-failed" and p.get("id"), "diverging run 422: %s" % b[:200])
    ok(h.get("location") == "/api/v1/simulations/%s" % p.get("id"), "diverging run keeps its entry")
    ok(srv.healthy(), "healthy after a diverging run")
    # a client that leaves while its synchronous run is going: the run ends,
    # the answer is dropped, the server goes on
    m0 = sims_done(srv)
    body = json.dumps(short_spec(20.0)).encode()
    s0 = __import__("socket").create_connection(("127.0.0.1", srv.port))
    s0.sendall(b"POST /api/v1/simulations HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
               b"Content-Length: %d\r\n\r\n" % len(body) + body)
    s0.close()
    deadline = time.time() + 60
    while sims_done(srv) == m0 and time.time() < deadline:
        time.sleep(0.01)
    ok(sims_done(srv) == m0 + 1, "the abandoned run finished")
    ok(srv.healthy(), "healthy after a client left during its run")
    # an unfinished request then a disconnect
    code, _ = srv.raw(b"POST /api/v1/simulations HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                      b"Content-Length: 1000\r\n\r\n{\"a\":", timeout=0.5)
    ok(srv.healthy(), "healthy after a client left mid-body")


def sims_done(srv):
    t = srv.get("/metrics")[2].decode()
    m = re.search(r'cranedyn_simulations_total\{outcome="done"\} (\d+)', t)
    return int(m.group(1)) if m else -1


def static_files(srv):
    st, h, b = srv.get("/")
    ok(st == 200 and h.get("content-type", "").startswith("text/html") and b.startswith(b"<!doctype html>"), "GET / %s" % st)
    ok(h.get("cache-control") == "no-cache" and h.get("etag"), "page caching headers")
    ok("default-src 'self'" in h.get("content-security-policy", ""), "CSP on the page")
    st2, h2, b2 = srv.get("/", headers={"If-None-Match": h.get("etag", "")})
    ok(st2 == 304 and b2 == b"", "If-None-Match -> 304")
    st, h, b = srv.get("/js/app.js")
    ok(st == 200 and h.get("content-type", "").startswith("text/javascript") and "max-age" in h.get("cache-control", ""), "asset %s" % h)
    st, h, b = srv.get("/index.html")
    ok(st == 200, "index.html by name")


def openapi(srv):
    """Every documented path and method answers (not 404/405); paths that are
    not documented get 404."""
    st, h, b = srv.get("/api/v1/openapi.json")
    doc = json.loads(b)
    ok(st == 200 and doc["openapi"].startswith("3."), "openapi document")
    for name in doc["paths"]["/api/v1/schemas/{name}.json"]["get"]["parameters"][0]["schema"]["enum"]:
        st, h, b = srv.get("/api/v1/schemas/%s.json" % name)
        with open(os.path.join(os.path.dirname(__file__), "..", "..", "schemas", name + ".json"), "rb") as f:
            ok(st == 200 and b == f.read() and h.get("content-type") == "application/schema+json",
               "schema %s served as in schemas/" % name)
    st, h, b = srv.get("/api/v1/schemas/nope.json")
    ok(st == 404 and problem(b).get("status") == 404, "unknown schema 404")
    st, h, b = srv.post_json("/api/v1/simulations", short_spec(0.05))
    sid = json.loads(b)["id"]
    st, h, b = srv.post_json("/api/v1/studies?wait=1",
                             {"base": short_spec(0.05), "vary": [{"path": "loads[0].mass", "values": [400]}]})
    study_id = json.loads(b)["id"]
    values = {"id": sid, "name": None, "path": "index.html", "k": "1"}
    for path, item in doc["paths"].items():
        for method in item:
            url = path
            for par in re.findall(r"\{(\w+)\}", path):
                v = values[par]
                if par == "id" and path.startswith("/api/v1/studies/"):
                    v = study_id
                if par == "k" and "variants" in path:
                    v = "0"
                if par == "name":
                    v = ("initial" if "/simulations/" in path else "z" if "/studies/" in path
                         else "spec" if "/schemas/" in path else "reference")
                url = url.replace("{%s}" % par, v)
            if method == "post":
                st, _, _ = srv.post_json(url, short_spec(0.05))
            else:
                st, _, _ = srv.request(method.upper(), url)
            ok(st not in (404, 405), "documented %s %s answers (%s)" % (method.upper(), url, st))
            documented = set(item)
            for other in ("get", "post", "put", "delete", "patch"):
                if other not in documented:
                    st, _, _ = srv.request(other.upper(), url, body=b"{}" if other != "get" else None,
                                           headers={"Content-Type": "application/json"})
                    ok(st in (404, 405), "undocumented %s %s is refused (%s)" % (other.upper(), url, st))


def metrics(srv):
    st, h, b = srv.get("/metrics")
    t = b.decode()
    ok(st == 200 and h.get("content-type", "").startswith("text/plain"), "metrics 200")
    m = re.search(r'cranedyn_http_requests_total\{route="health",status="200"\} (\d+)', t)
    ok(m and int(m.group(1)) >= 20, "health requests counted")
    ok(re.search(r'cranedyn_http_requests_total\{route="simulations",status="201"\} \d+', t), "201s counted")
    ok(re.search(r'cranedyn_http_requests_total\{route="simulations",status="413"\} \d+', t), "413s counted")
    m = re.search(r'cranedyn_simulations_total\{outcome="done"\} (\d+)', t)
    ok(m and int(m.group(1)) >= 4, "simulations counted")
    ok(re.search(r"cranedyn_engine_seconds_total [0-9.]+", t) and "cranedyn_queue_length 0" in t, "engine seconds, queue")


def cors_and_token():
    srv = Server("--workers", "1", "--cors", "http://page.test", "--token", "s3cret")
    try:
        st, h, _ = srv.request("OPTIONS", "/api/v1/simulations", headers={
            "Origin": "http://page.test", "Access-Control-Request-Method": "POST"})
        ok(st == 204 and h.get("access-control-allow-origin") == "http://page.test", "preflight with --cors %s" % h)
        ok("POST" in h.get("access-control-allow-methods", "") and "Authorization" in h.get("access-control-allow-headers", ""), "preflight methods/headers")
        st, h, _ = srv.get("/api/v1/health", headers={"Origin": "http://evil.test"})
        ok(st == 200 and "access-control-allow-origin" not in h, "other origin gets no CORS header")
        st, h, _ = srv.get("/api/v1/health", headers={"Origin": "http://page.test"})
        ok(h.get("access-control-allow-origin") == "http://page.test", "allowed origin gets CORS header")
        st, h, b = srv.get("/api/v1/examples")
        ok(st == 401 and "bearer" in h.get("www-authenticate", "").lower(), "token required (%s)" % st)
        st, _, _ = srv.get("/api/v1/examples", headers={"Authorization": "Bearer wrong"})
        ok(st == 401, "wrong token 401")
        st, _, _ = srv.get("/api/v1/examples", headers={"Authorization": "Bearer s3cret"})
        ok(st == 200, "right token 200")
        st, _, _ = srv.get("/metrics")
        ok(st == 401, "metrics need the token")
        st, _, _ = srv.post_json("/api/v1/simulations", short_spec(0.05))
        ok(st == 401, "simulations need the token")
    finally:
        rc, _ = srv.stop()
        ok(rc == 0, "cors/token server exits 0")


def sizes(srv):
    """No compiled-in size: a crane of 40 SDEs, 300 points, 300 loads and
    300-byte names and a chain of 200 links run; only --max-links limits."""
    name = "p" * 300
    st, _, b = srv.post_json("/api/v1/simulations", many_parts_spec(name=name, t_end=1.0))
    j = json.loads(b) if st == 201 else {}
    res = j.get("result", {})
    ok(st == 201 and len(res.get("points", {})) == 300 and name in res["points"]
       and len(res.get("sdes", {})) == 40 and name in res["sdes"],
       "many parts and long names run: %s %s" % (st, b[:300]))
    chain = json.load(open(os.path.join(ROOT, "tests", "engine", "chain-200.json")))
    st, _, b = srv.post_json("/api/v1/simulations", chain)
    j = json.loads(b) if st == 201 else {}
    ok(st == 201 and len(j.get("result", {}).get("q", {})) == 206 and "L200" in j["result"]["q"],
       "a chain of 200 links runs: %s %s" % (st, b[:300]))
    over = copy.deepcopy(chain)
    while len(over["links"]) <= 1000:
        over["links"].append(dict(over["links"][0], name="M%d" % len(over["links"])))
    st, _, b = srv.post_json("/api/v1/validate", over)
    v = json.loads(b) if st == 200 else {}
    ok(st == 200 and v.get("valid") is False and [e["path"] for e in v.get("errors", [])] == ["links"],
       "validate: a chain over --max-links is not valid, at links: %s %s" % (st, b[:300]))
    st, _, b = srv.post_json("/api/v1/simulations", over)
    p = problem(b)
    errs = p.get("errors", [])
    ok(st == 422 and "--max-links 1000" in p.get("detail", "") and len(errs) == 1
       and errs[0].get("path") == "links" and "at most 1000 links besides the base" in errs[0].get("rule", ""),
       "--max-links: 422 at links naming the limit: %s %s" % (st, b[:400]))


def limits():
    srv = Server("--workers", "1", "--max-steps", "20000", "--max-wall", "0.001")
    try:
        over = reference_spec()
        over["simulation"]["t_end"] = 30.0  # 30,000 steps
        st, _, b = srv.post_json("/api/v1/simulations", over)
        ok(st == 422 and "max-steps" in json.dumps(problem(b)), "--max-steps gives 422 naming the limit: %s" % b[:300])
        # the full reference run (12,000 steps) takes far more than 1 ms
        st, h, b = srv.post_json("/api/v1/simulations", reference_spec())
        p = problem(b)
        ok(st == 422 and p.get("type") == "urn:cranedyn:problem:limit-exceeded" and "max-wall" in p.get("detail", ""),
           "--max-wall 422 naming the limit: %s %s" % (st, b[:300]))
        ok(h.get("location", "").startswith("/api/v1/simulations/"), "failed run keeps its entry")
        st2, _, b2 = srv.get(h.get("location", "/x"))
        j2 = json.loads(b2) if st2 == 200 else {}
        ok(st2 == 200 and j2.get("status") == "failed" and j2.get("failure", {}).get("status") == "limit",
           "failed entry reports failed: %s" % b2[:300])
        ok(srv.healthy(), "healthy after limits")
    finally:
        rc, _ = srv.stop()
        ok(rc == 0, "limits server exits 0")
    srv = Server("--workers", "1", "--queue", "1")
    try:
        # one running, one queued, the next refused with Retry-After; the
        # second is posted once the worker has taken the first (else both
        # wait in the queue of 1), and each takes seconds (600,000 steps), so
        # none ends before the third is posted, however fast the engine gets
        codes = []
        long_run = short_spec(600.0)
        long_run["simulation"]["output_dt"] = 0.2  # few samples: under --max-result-bytes
        for i in range(4):
            st, h, b = srv.post_json("/api/v1/simulations?async=1", long_run)
            codes.append(st)
            deadline = time.time() + 60
            while i == 0 and time.time() < deadline and json.loads(srv.get("/api/v1/health")[2])["queue"]["running"] < 1:
                time.sleep(0.005)
            if st == 503:
                ok(h.get("retry-after", "").isdigit() and problem(b).get("status") == 503, "503 with Retry-After")
                break
        ok(codes[:3] == [202, 202, 503], "queue full gives 503: %s" % codes)
        ok(srv.healthy(), "healthy while the queue is full")
    finally:
        rc, log = srv.stop()
        ok(rc == 0 and "jobs accepted 2, finished 2" in log, "queued jobs finish on SIGTERM: %s" % log[-200:])


def options():
    """getopt_long: --name=VALUE as --name VALUE; --help gives every default."""
    srv = Server("--port=0", "--workers=1", "--queue", "3")
    try:
        st, _, body = srv.get("/api/v1/health")
        h = json.loads(body)
        ok(st == 200 and h["workers"] == 1 and h["queue"]["capacity"] == 3,
           "--port=0 --workers=1 --queue 3 are taken: %s" % h)
    finally:
        srv.stop()
    p = subprocess.run([BIN, "--help"], capture_output=True,
                       text=True, timeout=30)
    opts = [l for l in p.stdout.splitlines() if l.strip().startswith("--") and "--help" not in l]
    ok(p.returncode == 0 and len(opts) >= 14 and all("(default " in l for l in opts),
       "--help lists every option with its default: %s" % p.stdout)
    p = subprocess.run([BIN, "--port=70000"],
                       capture_output=True, text=True, timeout=30)
    ok(p.returncode == 2 and "--port needs a number" in p.stderr, "a bad value: exit 2 naming it")


for fn in (main_server, cors_and_token, limits, options):
    try:
        fn()
    except Exception:
        traceback.print_exc()
        T.check(False, "%s raised" % fn.__name__)
OPENAPI.summary()
T.finish()
