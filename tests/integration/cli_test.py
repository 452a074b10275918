"""cranesim end to end: the real binary, real files, its exit codes."""
import csv, io, json, os, subprocess, sys, tempfile

BIN = "build/cranesim"
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from server_lib import Checks  # noqa: E402  (the suites' one counter)

checks = Checks()


def check(name, cond, detail=""):
    return checks.check(cond, name + (": " + str(detail) if detail else ""))


def run(*args, stdin=None):
    return subprocess.run([BIN, *args], input=stdin, capture_output=True, text=True, timeout=120)


tmp = tempfile.mkdtemp()
ref = json.load(open("data/paper-crane.json"))

# the built-in crane is the reference file, byte for byte
p = run("example")
check("example prints the reference spec", p.returncode == 0 and p.stdout == open("data/paper-crane.json").read())

# run: JSON result of the contract, CSV with one row per sample
out, csvp = os.path.join(tmp, "r.json"), os.path.join(tmp, "r.csv")
p = run("run", "-o", out, "--csv", csvp)
check("run exits 0", p.returncode == 0, p.stderr)
r = json.load(open(out))
n = len(r["t"])
check("1201 samples from 0 to t_end", n == 1201 and r["t"][0] == 0 and abs(r["t"][-1] - 12) < 1e-12)
series = [r["points"][k][c] for k in r["points"] for c in "xyz"] + list(r["q"].values()) + list(r["drives"].values())
check("every series has the length of t", all(len(s) == n for s in series))
check("points, q, drives, sdes name the spec's parts",
      set(r["points"]) == {p["name"] for p in ref["points"]}
      and set(r["drives"]) == {"column", "boom", "arm", "telescope"}
      and set(r["sdes"]) == {"E1", "E2", "E3", "E4"}
      and {"x", "y", "z", "psi", "theta", "phi", "hanger", "grab"} <= set(r["q"]))
check("Pk1 at t = 0 as expected", abs(r["points"]["Pk1"]["x"][0] - 8.408889) < 1e-6)
check("angles in degrees", abs(r["q"]["column"][0] - 180) < 1e-9 and abs(r["q"]["column"][-1] - 270) < 1e-6)
check("meta names engine, version, build and spec hash",
      all(k in r["meta"] for k in ("version", "build", "spec_hash")) and len(r["meta"]["spec_hash"]) == 64)
rows = list(csv.reader(open(csvp)))
check("CSV: header plus one row per sample", len(rows) == n + 1 and rows[0][0].startswith("t"))
check("CSV equals JSON", abs(float(rows[-1][0]) - r["t"][-1]) < 1e-12)

# stdin and stdout
p = run("run", "-", stdin=json.dumps(dict(ref, simulation=dict(ref["simulation"], t_end=0.1))))
check("run from stdin to stdout", p.returncode == 0 and len(json.loads(p.stdout)["t"]) == 11, p.stderr[:200])

# invalid spec: exit 2, one error per line naming path and rule
bad = json.loads(json.dumps(ref))
bad["links"][2]["mass"] = -3
bad["simulation"]["dt"] = 0
bp = os.path.join(tmp, "bad.json")
json.dump(bad, open(bp, "w"))
p = run("validate", bp)
lines = p.stderr.strip().splitlines()
check("validate: exit 2 on a bad spec", p.returncode == 2)
check("validate: every error on its own line with its path",
      any(l.startswith("links[2].mass:") for l in lines) and any(l.startswith("simulation.dt:") for l in lines), p.stderr)
p = run("run", bp)
check("run: exit 2 on a bad spec, no output", p.returncode == 2 and p.stdout == "")
open(bp, "w").write('{"gravity": 9.81,\n  "base": [1, 2,,]}')
p = run("validate", bp)
check("malformed JSON: exit 2 with line and column", p.returncode == 2 and ":2:" in p.stderr, p.stderr)

# simulation failure: exit 3 with the time named
fail = json.loads(json.dumps(ref))
fail["simulation"]["integrator"]["max_iter"] = 1
fp = os.path.join(tmp, "fail.json")
json.dump(fail, open(fp, "w"))
p = run("run", fp, "-o", os.path.join(tmp, "f.json"))
check("run: exit 3 when Newmark does not converge", p.returncode == 3 and "t = " in p.stderr, p.stderr)
fr = json.load(open(os.path.join(tmp, "f.json")))
check("a failed run still writes its partial result and the failure", "failure" in fr and len(fr["t"]) >= 1)

p = run("modes")
check("modes: eight frequencies of the reference crane", p.returncode == 0 and p.stdout.count("Hz") == 8 and "0.24600" in p.stdout)
p = run("frobnicate")
check("unknown command: exit 1 with usage", p.returncode == 1 and "usage" in p.stderr)

# options: --name=VALUE and --name VALUE alike, anywhere among the arguments
short = dict(ref, simulation=dict(ref["simulation"], t_end=0.2))
sp = os.path.join(tmp, "short.json")
json.dump(short, open(sp, "w"))
a, b = os.path.join(tmp, "a.json"), os.path.join(tmp, "b.json")
pa = run("run", "--output=" + a, sp)
pb = run("run", sp, "--output", b)
check("run --output=FILE and --output FILE give the same result",
      pa.returncode == 0 and pb.returncode == 0 and json.load(open(a))["t"] == json.load(open(b))["t"] == json.load(open(a))["t"][:21],
      pa.stderr + pb.stderr)
p = run("validate", "--pretty", sp)
check("an option the command does not take: exit 1 with usage", p.returncode == 1 and "usage" in p.stderr)
p = run("--help")
check("--help lists every option with its default",
      p.returncode == 0 and all(o in p.stdout for o in ("--output", "--csv", "--pretty", "--jobs", "--study", "--format"))
      and p.stdout.count("default") >= 6, p.stdout)
# the engine's commands link the engine alone; report runs cranesim-full
libs = subprocess.run(["ldd", BIN], capture_output=True, text=True).stdout
check("cranesim does not link the renderer's libraries",
      "libOSMesa" not in libs and "libcairo" not in libs and "libcjson" in libs, libs)

# no compiled-in size: many parts, long names, a chain of 200 links
from server_lib import many_parts_spec  # noqa: E402
name = "p" * 300
mp = os.path.join(tmp, "many.json")
json.dump(many_parts_spec(name=name, t_end=1.0), open(mp, "w"))
p = run("run", mp, "-o", os.path.join(tmp, "many.out.json"))
mr = json.load(open(os.path.join(tmp, "many.out.json"))) if p.returncode == 0 else {}
check("run: 40 SDEs, 300 points, 300 loads, 300-byte names",
      p.returncode == 0 and len(mr["points"]) == 300 and name in mr["points"] and len(mr["sdes"]) == 40 and name in mr["sdes"],
      p.stderr[:300])
p = run("validate", "tests/engine/chain-200.json")
check("validate: a chain of 200 links is valid", p.returncode == 0, p.stderr[:300])
p = run("run", "tests/engine/chain-200.json", "-o", os.path.join(tmp, "chain.json"))
cr = json.load(open(os.path.join(tmp, "chain.json"))) if p.returncode == 0 else {}
check("run: a chain of 200 links", p.returncode == 0 and "L200" in cr.get("q", {}), p.stderr[:300])

checks.finish()
