"""The Python client clients/python (package cranedyn) against the real
crane-server: every method, the error type on bad specs, async progress,
studies, reports, retries on 503 and timeouts, the bearer token, units
covering every number of a result, an offline pip install, an import that
touches no network; then the example scripts, whose figures must equal
the API's. Every answer the client gets is also checked against
server/openapi.json and its schemas."""
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import traceback

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import openapi_check  # noqa: E402
from server_lib import OUT, ROOT, Checks, Server, reference_spec, short_spec  # noqa: E402

CLIENT_DIR = os.path.join(ROOT, "clients", "python")
EXAMPLES = os.path.join(CLIENT_DIR, "examples")
sys.path.insert(0, CLIENT_DIR)
import cranedyn  # noqa: E402

T = Checks()
ok = T.check
OPENAPI = openapi_check.install(T)  # the suite's own Server.request calls
SEEN = {"n": 0, "ops": set()}  # answers checked; operationIds they answered


def checked(client):
    """Checks every answer the client receives against the OpenAPI document."""
    raw = client.request

    def request(method, path, body=None, query=None, accept=None):
        url = path + ("?" + "&".join("%s=%s" % kv for kv in query.items()) if query else "")
        try:
            st, h, data = raw(method, path, body, query, accept)
        except cranedyn.CranedynError as e:
            if e.status:
                SEEN["n"] += 1
                SEEN["ops"].add(openapi_check.operation_id(method, url))
                for msg in openapi_check.check(method, url, e.status,
                                               {"content-type": "application/problem+json"}, json.dumps(e.problem)):
                    ok(False, "openapi (client): " + msg)
            raise
        SEEN["n"] += 1
        SEEN["ops"].add(openapi_check.operation_id(method, url))
        for msg in openapi_check.check(method, url, st, h, data):
            ok(False, "openapi (client): " + msg)
        return st, h, data
    client.request = request
    return client


def numbers(doc, path=""):
    """(dot path, value) of every number in doc; array elements share their array's path."""
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from numbers(v, path + "." + k if path else k)
    elif isinstance(doc, list):
        if doc and all(isinstance(x, (int, float)) or x is None for x in doc):
            yield path, doc
        else:
            for i, v in enumerate(doc):
                yield from numbers(v, "%s.%d" % (path, i))
    elif isinstance(doc, (int, float)) and not isinstance(doc, bool):
        yield path, doc


def units_cover(result):
    """Paths of numbers of a result without a unit."""
    r = cranedyn.Result(None, {"id": "x", "result": result})
    return [p for p, _ in numbers({k: v for k, v in result.items() if k != "units"}) if r.unit(p) is None]


def test_methods(srv, c):
    url = "http://127.0.0.1:%d" % srv.port
    ok(c.health()["status"] == "ok", "health")
    ok(c.examples()[:1] == ["reference"], "examples")
    spec = c.example("reference")
    ok(spec == reference_spec(), "example('reference') is data/paper-crane.json")
    ok(c.schema("spec")["$schema"].endswith("2020-12/schema"), "schema('spec')")
    ok(c.validate(spec) == [], "validate: the reference is valid")
    bad = short_spec(0.05)
    bad["links"][0]["mass"] = -1
    bad["simulation"]["dt"] = 0
    errs = c.validate(bad)
    ok({"path": "links[0].mass", "rule": "must be > 0"} in errs and any(e["path"] == "simulation.dt" for e in errs),
       "validate lists every error: %s" % errs)
    # the one error type, on a bad spec, on malformed JSON, on an unknown id
    try:
        c.simulate(bad)
        ok(False, "simulate of a bad spec raises")
    except cranedyn.CranedynError as e:
        ok(e.status == 422 and e.type == "urn:cranedyn:problem:invalid-spec" and e.errors == errs
           and e.problem["status"] == 422 and "links[0].mass: must be > 0" in str(e),
           "CranedynError carries the problem and the {path, rule} list")
    try:
        c.validate('{"base": ')
        ok(False, "malformed JSON raises")
    except cranedyn.CranedynError as e:
        ok(e.status == 400 and e.problem.get("line") == 1 and e.problem.get("column"), "malformed JSON: 400 with line/column")
    try:
        c.simulation("0" * 32)
        ok(False, "unknown id raises")
    except cranedyn.CranedynError as e:
        ok(e.status == 404 and e.title == "Not Found", "unknown id: 404")
    # a synchronous run
    r = c.simulate(short_spec(0.3))
    ok(isinstance(r, cranedyn.Result) and r.status == "done" and len(r.id) == 32, "simulate -> Result")
    st, _, raw = srv.get("/api/v1/simulations/" + r.id)
    api = json.loads(raw)["result"]
    ok(r.summary == api["summary"] and r.data == api, "Result.summary and data are the API's")
    import numpy
    z = r.series("points.Pk1.z")
    ok(isinstance(z, numpy.ndarray) and z.dtype == float and z.tolist() == api["points"]["Pk1"]["z"]
       and r.t.tolist() == api["t"], "series and t: numpy arrays of the JSON's values")
    ok(r.unit("points.Pk1.z") == "m" and r.unit("drives.boom") == "N m" and r.unit("drives.telescope") == "N"
       and r.unit("q.boom") == "deg" and r.unit("t") == "s" and r.unit("summary.max_tilt") == "deg", "units by path")
    missing = units_cover(api)
    ok(not missing, "every number of the result has a unit: %s" % missing[:5])
    st, _, csv = srv.get("/api/v1/simulations/%s/result.csv" % r.id)
    ok(r.csv() == csv.decode(), "csv() is the API's CSV")
    import pandas
    fr = r.frame()
    header, *rows = [ln.split(",") for ln in csv.decode().splitlines()]
    cols = {h: [float(x[i]) if x[i] else None for x in rows] for i, h in enumerate(header)}
    ok(isinstance(fr, pandas.DataFrame) and list(fr.columns) == header and len(fr) == len(api["t"])
       and all([None if numpy.isnan(v) else v for v in fr[h].tolist()] == cols[h] for h in header)
       and fr["t_s"].tolist() == api["t"] and fr["z_m"].tolist() == api["q"]["z"],
       "frame(): a DataFrame with the CSV's columns, each value the CSV's and the JSON's double")
    test_without_numpy(r, api, cols)
    png = r.image("z")
    st, _, api_png = srv.get("/api/v1/simulations/%s/images/z.png" % r.id)
    ok(png[:8] == b"\x89PNG\r\n\x1a\n" and png == api_png, "image('z') is the API's PNG")
    folder = os.path.join(OUT, "py-client-save")
    shutil.rmtree(folder, ignore_errors=True)
    files = r.save(folder)
    ok(len(files) == 11 and json.load(open(os.path.join(folder, "result.json")))["result"] == api
       and open(os.path.join(folder, "result.csv")).read() == csv.decode()
       and open(os.path.join(folder, "initial.png"), "rb").read()[:4] == b"\x89PNG", "save(folder): JSON, CSV, nine PNGs")
    ok(c.simulation(r.id).data == api, "simulation(id)")
    path = os.path.join(OUT, "py-client-spec.json")
    with open(path, "w") as f:
        json.dump(short_spec(0.3), f)
    ok(c.simulate(path).summary["drives"] == api["summary"]["drives"], "simulate(file name) runs the same spec")
    ok(c.validate(json.dumps(short_spec(0.3))) == [], "validate(JSON text)")
    ri = c.simulate(short_spec(0.1), images=True)
    ok(sorted(ri._png) == sorted(cranedyn.client.IMAGES) and ri.image("final")[:4] == b"\x89PNG",
       "simulate(images=True) brings the nine PNGs")
    # asynchronous with progress
    seen = []
    job = c.submit(reference_spec())
    ok(isinstance(job, cranedyn.Job) and job.status in ("queued", "running", "done"), "submit -> Job")
    res = job.wait(progress=lambda f, s: seen.append((f, s)), poll=0.005)
    fr_ = [f for f, _ in seen]
    ok(res.status == "done" and seen and seen[-1] == (1, "done") and fr_ == sorted(fr_) and all(0 <= f <= 1 for f in fr_),
       "wait(progress=...) reports rising fractions ending at (1, done): %s" % seen[:6])
    st, _, raw = srv.get("/api/v1/simulations/" + res.id)
    ok(res.summary == json.loads(raw)["result"]["summary"], "the waited result is the API's")
    # modes
    m = c.modes(res)
    st, _, raw = srv.get("/api/v1/simulations/%s/modes" % res.id)
    ok(m == json.loads(raw) and abs(m["frequencies_hz"][0] - 0.24600) < 5e-6, "modes: the API's, 0.24600 Hz first")
    ok(res.modes() == m, "Result.modes()")
    # reports
    pdf = c.report(res)
    ok(pdf[:5] == b"%PDF-", "report(result) is a PDF")
    html = res.report(fmt="html")
    ok(html.lstrip()[:15].lower().startswith(b"<!doctype html"), "report(fmt='html') is HTML")
    ok(c.report(short_spec(0.1))[:5] == b"%PDF-", "report(spec) runs it and reports")
    return url


# run before a script: importing the modules named in $CRANEDYN_BLOCK fails,
# as on a python3 without them
BLOCKER = (
    "import importlib.abc, os, sys\n"
    "class Block(importlib.abc.MetaPathFinder):\n"
    "    def find_spec(self, name, path=None, target=None):\n"
    "        if name.split('.')[0] in os.environ['CRANEDYN_BLOCK'].split(','):\n"
    "            raise ImportError('%s is blocked' % name)\n"
    "sys.meta_path.insert(0, Block())\n")


def python_without(modules, script_args, **kw):
    """Runs python3 with a script (or -c code) where importing modules fails."""
    if script_args[0] == "-c":
        code = BLOCKER + script_args[1]
        argv = []
    else:
        code = BLOCKER + ("import runpy; sys.argv = sys.argv[1:]; sys.path.insert(0, os.path.dirname(sys.argv[0]))\n"
                          "runpy.run_path(sys.argv[0], run_name='__main__')")
        argv = list(script_args)
    env = dict(os.environ, CRANEDYN_BLOCK=",".join(modules), PYTHONPATH=CLIENT_DIR)
    return subprocess.run([sys.executable, "-c", code] + argv, capture_output=True, text=True, env=env, timeout=600, **kw)


def test_without_numpy(r, api, cols):
    """Without numpy and pandas: series() and t are lists, frame() a dict of the CSV's columns."""
    probe = ("import json, cranedyn\n"
             "r = cranedyn.Client(%r).simulation(%r)\n"
             "fr = r.frame()\n"
             "print(json.dumps({'types': [type(r.series('points.Pk1.z')).__name__, type(r.t).__name__, type(fr).__name__],\n"
             "                  'z': r.series('points.Pk1.z'), 't': r.t, 'frame': fr,\n"
             "                  'loaded': [m for m in ('numpy', 'pandas') if m in sys.modules]}))\n") % (r.client.url, r.id)
    p = python_without(("numpy", "pandas"), ["-c", probe])
    try:
        out = json.loads(p.stdout)
    except ValueError:
        ok(False, "the no-numpy probe prints JSON: %s %s" % (p.stdout[:200], p.stderr[-400:]))
        return
    ok(out["types"] == ["list", "list", "dict"] and out["loaded"] == [], "without numpy/pandas: lists and a dict: %s" % out["types"])
    ok(out["z"] == api["points"]["Pk1"]["z"] and out["t"] == api["t"] and out["frame"] == cols,
       "without numpy/pandas: the same values as the JSON and the CSV")


def test_study(srv, c):
    seen = []
    study = {"name": "c_z", "base": short_spec(0.2), "vary": [{"path": "base.sdes[*].z.c", "values": [5e6, 5e5], "label": "c_z"}]}
    s = c.study(study, progress=lambda f, st: seen.append((f, st)))
    ok(isinstance(s, cranedyn.Study) and s.status == "done" and len(s.labels()) == 2 and s.labels()[0].startswith("c_z="),
       "study -> Study with its labels: %s" % s.labels())
    stiff, soft = s.labels()
    ok(seen and seen[-1] == (1, "done") and [f for f, _ in seen] == sorted(f for f, _ in seen), "study progress: %s" % seen)
    st, _, raw = srv.get("/api/v1/studies/" + s.id)
    ok(s.data == json.loads(raw)["result"], "Study.data is the API's comparison")
    dev = s.deviations()
    ok(set(dev) == {stiff, soft} and dev[soft]["max"] > dev[stiff]["max"] > 0,
       "deviations: softer supports deviate more from the rigid twin")
    spec, result = s.variant(1)
    ok(spec["base"]["sdes"][0]["z"]["c"] == 5e5 and result["summary"] == s.variants[1]["result"]["summary"], "variant(k)")
    ok(s.image("z")[:4] == b"\x89PNG", "Study.image")
    ok(s.report()[:5] == b"%PDF-", "Study.report")
    job = c.submit_study("rigid-vs-flexible")
    ok(isinstance(job, cranedyn.StudyJob), "submit_study(builtin) -> StudyJob")
    ok(job.wait().deviations()["flexible"]["max"] > 0.1, "the built-in study by name")


def test_limits():
    # 503 with Retry-After: one worker, a queue of one, filled by two slow runs
    srv = Server("--workers", "1", "--queue", "1")
    try:
        url = "http://127.0.0.1:%d" % srv.port
        slow = short_spec(3.0)
        slow["simulation"]["dt"] = 0.0002
        c0 = cranedyn.Client(url, retries=0)
        jobs = []
        busy = None
        for _ in range(4):
            try:
                jobs.append(c0.submit(slow))
            except cranedyn.CranedynError as e:
                busy = e
                break
        ok(busy is not None and busy.status == 503 and busy.type == "urn:cranedyn:problem:busy",
           "retries=0: a full queue raises 503")
        r = cranedyn.Client(url, retries=50, max_wait=0.2).simulate(short_spec(0.05))
        ok(r.status == "done", "retries: the run goes through once the queue drains")
        # a spec of its own (the service answers a spec it has run from its
        # store) and long enough (150,000 steps) to outlast the timeout
        longer = dict(slow, simulation=dict(slow["simulation"], t_end=30.0))
        try:
            cranedyn.Client(url, timeout=0.02).simulate(longer)
            ok(False, "a timeout raises")
        except cranedyn.CranedynError as e:
            ok(e.status == 0 and "cannot reach" in str(e), "timeout: CranedynError with status 0 (%s)" % e)
        for j in jobs:
            j.wait(timeout=120)
    finally:
        srv.stop()
    srv = Server("--workers", "1", "--token", "s3cret")
    try:
        url = "http://127.0.0.1:%d" % srv.port
        try:
            cranedyn.Client(url).examples()
            ok(False, "no token raises")
        except cranedyn.CranedynError as e:
            ok(e.status == 401, "no token: 401")
        ok(cranedyn.Client(url, token="s3cret").examples()[0] == "reference", "token=...")
    finally:
        srv.stop()
    try:
        cranedyn.Client("http://127.0.0.1:9", timeout=2).health()
        ok(False, "no server raises")
    except cranedyn.CranedynError as e:
        ok(e.status == 0, "no server: CranedynError status 0")


def test_install():
    """pip installs it offline, and importing it opens no socket nor imports numpy/pandas."""
    tmp = tempfile.mkdtemp(prefix="cranedyn-pip-", dir=OUT)
    p = subprocess.run([sys.executable, "-m", "pip", "install", "--no-index", "--no-deps", "--no-cache-dir",
                        "--disable-pip-version-check", "--target", tmp, CLIENT_DIR], capture_output=True, text=True, timeout=300)
    ok(p.returncode == 0, "pip install --no-index ./clients/python: %s" % p.stderr[-300:])
    probe = ("import socket, sys\n"
             "class NoSocket(socket.socket):\n"
             "    def __init__(self, *a, **k): raise AssertionError('a socket at import')\n"
             "def no(*a, **k): raise AssertionError('a connection at import')\n"
             "socket.socket = NoSocket; socket.create_connection = no\n"
             "import cranedyn\n"
             "assert 'numpy' not in sys.modules and 'pandas' not in sys.modules\n"
             "print(cranedyn.__file__, cranedyn.__version__)\n")
    p = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=tmp), cwd=tmp)
    ok(p.returncode == 0 and p.stdout.startswith(tmp), "the installed package imports without network: %s %s" % (p.stdout, p.stderr[-300:]))
    shutil.rmtree(tmp, ignore_errors=True)
    for f in ("__pycache__", "build"):  # pip builds in place; nothing may be left in the clone
        shutil.rmtree(os.path.join(CLIENT_DIR, f), ignore_errors=True)


def run_example(name, url, *args):
    p = subprocess.run([sys.executable, os.path.join(EXAMPLES, name), "--url", url, "--json"] + list(args),
                       capture_output=True, text=True, timeout=600)
    ok(p.returncode == 0, "%s runs: %s" % (name, p.stderr[-400:]))
    try:
        return json.loads(p.stdout)
    except ValueError:
        ok(False, "%s prints JSON: %r" % (name, p.stdout[:200]))
        return {}


def test_examples(srv, url):
    def builtin(name):
        st, _, raw = srv.post_json("/api/v1/studies?wait=1", {"builtin": name}, timeout=600)
        return json.loads(raw)["result"]
    out = run_example("table3_rigid_vs_flexible.py", url)
    api = builtin("rigid-vs-flexible")
    flex = [v for v in api["variants"] if v["label"] == "flexible"][0]
    ok(out.get("deviation_from_rigid_m") == flex["deviation_from_rigid"], "table 3 equals the API's study")
    out = run_example("table4_stiffness_by_fixing_point.py", url)
    api = builtin("stiffness-by-fixing-point")
    rows = out.get("rows", [])
    ok(len(rows) == 6 and [r["deviation_from_rigid_m"] for r in rows] == [v["deviation_from_rigid"] for v in api["variants"]]
       and [r["c_z_N_per_m"] for r in rows] == [5e6, 5e6, 1e6, 1e6, 5e5, 5e5] and [r["load_at"] for r in rows] == ["P1", "P2"] * 3,
       "table 4 equals the API's study")
    folder = os.path.join(OUT, "py-sweep")
    shutil.rmtree(folder, ignore_errors=True)
    # without matplotlib the sweep falls back to sweep.csv
    p = python_without(("matplotlib",), [os.path.join(EXAMPLES, "sde_stiffness_sweep.py"), "--url", url, "--json",
                                        "--n", "3", "--out", folder])
    ok(p.returncode == 0, "the sweep runs without matplotlib: %s" % p.stderr[-400:])
    out = json.loads(p.stdout or "{}")
    ok(out.get("file") == os.path.join(folder, "sweep.csv") and not os.path.exists(os.path.join(folder, "sweep.png")),
       "without matplotlib: sweep.csv, no plot")
    st, _, raw = srv.get("/api/v1/studies/%s" % out.get("study_id"))
    variants = json.loads(raw)["result"]["variants"]
    rows = out.get("rows", [])
    ok(len(rows) == 3 and [r["deviation_max_m"] for r in rows] == [v["deviation_from_rigid"]["max"] for v in variants]
       and [r["boom_peak_Nm"] for r in rows] == [v["result"]["summary"]["drives"]["boom"]["peak"] for v in variants]
       and [r["max_tilt_deg"] for r in rows] == [v["result"]["summary"]["max_tilt"] for v in variants],
       "the sweep's figures are the API's")
    ok(rows and rows[0]["deviation_max_m"] > rows[-1]["deviation_max_m"] and rows[0]["max_tilt_deg"] > rows[-1]["max_tilt_deg"],
       "softer supports: larger deviation and tilt")
    with open(os.path.join(folder, "sweep.csv")) as f:
        lines = f.read().splitlines()
    ok(len(lines) == 4 and lines[0].startswith("factor,c_z_N_per_m,deviation_max_m"), "sweep.csv written")
    plotted = run_example("sde_stiffness_sweep.py", url, "--n", "3", "--out", folder)
    with open(os.path.join(folder, "sweep.png"), "rb") as f:
        png = f.read()
    # figsize 6 x 8 in at 100 dpi; IHDR: width, height, bit depth 8, colour type 6 (RGBA)
    ok(plotted.get("file") == os.path.join(folder, "sweep.png") and png[:8] == b"\x89PNG\r\n\x1a\n" and png[12:16] == b"IHDR"
       and struct.unpack(">IIBB", png[16:26]) == (600, 800, 8, 6) and png[-8:-4] == b"IEND",
       "with matplotlib: sweep.png, a 600 x 800 PNG (%r)" % (png[16:26],))
    ok(plotted.get("rows") == rows, "the plotted sweep has the same figures")
    p = subprocess.run([sys.executable, os.path.join(EXAMPLES, "table3_rigid_vs_flexible.py"), "--url", url],
                       capture_output=True, text=True, timeout=600)
    ok(p.returncode == 0 and "%.2f" % (1000 * flex["deviation_from_rigid"]["Pk1"]) in p.stdout, "table 3 printed in mm")


def main():
    srv = Server("--workers", "2")
    try:
        c = checked(cranedyn.Client("http://127.0.0.1:%d" % srv.port))
        for fn in (lambda: test_methods(srv, c), lambda: test_study(srv, c)):
            try:
                fn()
            except Exception:
                traceback.print_exc()
                ok(False, "raised")
        url = "http://127.0.0.1:%d" % srv.port
        try:
            test_examples(srv, url)
        except Exception:
            traceback.print_exc()
            ok(False, "examples raised")
    finally:
        srv.stop()
    for fn in (test_limits, test_install):
        try:
            fn()
        except Exception:
            traceback.print_exc()
            ok(False, "%s raised" % fn.__name__)
    # which operations the methods above call does not depend on timing (how
    # often an async job was polled does): each must have been checked
    called = {"createReport", "createSimulation", "createStudy", "getExample", "getHealth", "getModes",
              "getSchema", "getSimulation", "getSimulationCsv", "getSimulationImage", "getStudy",
              "getStudyImage", "getStudyVariant", "listExamples", "validateSpec"}
    ok(called <= SEEN["ops"] and SEEN["n"] >= len(called),
       "the client's answers were checked against the OpenAPI document (%d answers; not seen: %s)"
       % (SEEN["n"], " ".join(sorted(called - SEEN["ops"])) or "none"))
    OPENAPI.summary()
    T.finish()


if __name__ == "__main__":
    main()
