"""valgrind memcheck of the CLI and of the server: a short CLI run (with its
CSV), a validate of a broken spec, the modes and a small study; then the
server serving 100 requests (every route, bad specs, ten short runs, two
of them with pictures) and stopped with SIGTERM. Any invalid access or
use of an uninitialised value, and any definitely lost block, fails the
test; only library-internal reports are suppressed (valgrind.supp)."""
import json
import os
import re
import subprocess
import traceback

from server_lib import CLI, OUT, ROOT, Checks, Server, short_spec

T = Checks()
ok = T.check
SUPP = os.path.join(ROOT, "tests", "integration", "valgrind.supp")


def vg(log):
    return ["valgrind", "--quiet", "--error-exitcode=99", "--leak-check=full",
            "--show-leak-kinds=definite", "--errors-for-leak-kinds=definite",
            "--suppressions=" + SUPP, "--log-file=" + log]


def report(log):
    """The error count and definitely lost bytes valgrind wrote to log."""
    with open(log) as f:
        text = f.read()
    errors = len(re.findall(r"^==\d+== (Invalid|Conditional|Use of uninit|Syscall param|Mismatched|.*definitely lost in)", text, re.M))
    return errors, text


def cli():
    os.makedirs(OUT, exist_ok=True)
    spec = os.path.join(OUT, "vg-spec.json")
    with open(spec, "w") as f:
        json.dump(short_spec(0.5), f)
    bad = os.path.join(OUT, "vg-bad.json")
    with open(bad, "w") as f:
        b = short_spec(0.5)
        b["links"][0]["mass"] = -1
        json.dump(b, f)
    study = os.path.join(OUT, "vg-study.json")
    with open(study, "w") as f:
        json.dump({"base": short_spec(0.2), "vary": [{"path": "base.sdes[*].z.c", "values": [5e6, 1e6]}]}, f)
    runs = [
        (["run", spec, "-o", os.path.join(OUT, "vg-out.json"), "--csv", os.path.join(OUT, "vg-out.csv")], 0),
        (["validate", bad], 2),
        (["modes", spec], 0),
        (["study", study, "-o", os.path.join(OUT, "vg-study-out.json"), "-j", "2"], 0),
    ]
    for args, want in runs:
        log = os.path.join(OUT, "vg-cli-%s.log" % args[0])
        p = subprocess.run(vg(log) + [CLI] + args, capture_output=True, timeout=300)
        n, text = report(log)
        ok(p.returncode == want and n == 0, "valgrind cranesim %s: exit %s (want %s), %d errors %s"
           % (args[0], p.returncode, want, n, text[-1500:]))
        print("valgrind cranesim %s: exit %d, %d errors" % (args[0], p.returncode, n), flush=True)


def server():
    log = os.path.join(OUT, "vg-server.log")
    # one renderer: valgrind makes its start slow; --max-wall bounds the
    # whole job (pictures included), which valgrind makes ~50 times slower
    srv = Server("--workers", "1", "--store", "4", "--max-wall", "900", wrap=vg(log))
    served = 0
    try:
        codes = {}

        def count(st):
            nonlocal served
            served += 1
            codes[st] = codes.get(st, 0) + 1
            return st
        sp = short_spec(0.2)
        for i in range(10):
            q = "?images=inline" if i == 3 else ""
            st, h, b = srv.post_json("/api/v1/simulations" + q, sp, timeout=300)
            ok(count(st) == 201, "run %d under valgrind: %s %s" % (i, st, b[:200]))
            loc = h.get("location", "/none")
            if i == 5:
                ok(count(srv.get(loc + "/images/final.png", timeout=300)[0]) == 200, "a picture under valgrind")
            ok(count(srv.get(loc + "/result.csv")[0]) == 200, "csv")
            ok(count(srv.get(loc)[0]) == 200, "entry")
        bad = short_spec(0.2)
        bad["simulation"]["dt"] = 0
        wild = short_spec(0.2)
        for e in wild["base"]["sdes"]:
            e["z"]["c"] = 1e30
        while served < 99:
            k = served % 9
            if k == 0:
                st = srv.get("/api/v1/health")[0]
            elif k == 1:
                st = srv.get("/api/v1/examples/reference")[0]
            elif k == 2:
                st = srv.post_json("/api/v1/validate", bad)[0]
            elif k == 3:
                st = srv.post_json("/api/v1/simulations", bad)[0]
            elif k == 4:
                st = srv.post_json("/api/v1/simulations", "{\"a\":" * 3000)[0]
            elif k == 5:
                st = srv.get("/metrics")[0]
            elif k == 6:
                st = srv.get("/api/v1/openapi.json")[0]
            elif k == 7:
                st = srv.get("/api/v1/simulations/0123456789abcdef0123456789abcdef")[0]
            else:
                st = srv.get("/%2e%2e/etc/passwd")[0]
            count(st)
        st = srv.post_json("/api/v1/simulations", wild, timeout=300)[0]
        ok(count(st) == 422, "diverging run 422 under valgrind (%s)" % st)
        print("requests served under valgrind: %d %s" % (served, sorted(codes.items())), flush=True)
        ok(served >= 100 and 500 not in codes, "100 requests, no 500")
    finally:
        rc, _ = srv.stop(timeout=300)
    n, text = report(log)
    ok(rc == 0 and n == 0, "valgrind crane-server: exit %s, %d errors %s" % (rc, n, text[-3000:]))
    print("valgrind crane-server: exit %d, %d errors of ours" % (rc, n), flush=True)


for fn in (cli, server):
    try:
        fn()
    except Exception:
        traceback.print_exc()
        T.check(False, "%s raised" % fn.__name__)
T.finish()
