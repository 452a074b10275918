"""cranesim end to end: the real binary, real files, its exit codes; and the
deployment files (compose, Kubernetes, the Dockerfile's entrypoint) checked
against the binaries' --help."""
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

# The deployment files: docker/compose.yaml, deploy/kubernetes.yaml and the
# Dockerfile's entrypoint use only flags the binaries have (with a value
# where one is taken), and hang together (services, volumes, ports,
# selectors). There is no Docker engine nor cluster here: what can be
# checked offline is.
import re  # noqa: E402
import signal  # noqa: E402
import yaml  # noqa: E402  (Debian's python3-yaml)

SERVER = "build/crane-server"
server_help = subprocess.run([SERVER, "--help"], capture_output=True, text=True).stdout
# "  --bind ADDR   ..." takes a value, "  --help   ..." none
SERVER_FLAGS = {m.group(1): bool(m.group(2)) for m in
                re.finditer(r"(?m)^  (--[a-z][a-z-]*)(?: ([A-Z][A-Z/]*))?\s", server_help)}
# cranesim --help: the worker's line and its continuations up to the next command
main_help = run("--help").stdout
worker_usage = re.search(r"(?ms)^ +cranesim worker (.*?)\n(?= +cranesim |Options)", main_help).group(1)
USAGE_FLAGS = {m.group(1): bool(m.group(2)) for m in
               re.finditer(r"(-{1,2}[a-z][a-z-]*)(?: ([a-zA-Z]+))?", re.sub(r"\(.*?\)", "", worker_usage))}
wh = run("worker", "--help")
# "  -j, --jobs N   ..." gives -j and --jobs, "  --exit-when-idle   ..." no value
WORKER_FLAGS = {}
for m in re.finditer(r"(?m)^  (?:(-[a-z]), )?(--[a-z][a-z-]*)(?: ([A-Z][A-Z/]*))?\s", wh.stdout):
    WORKER_FLAGS.update({f: bool(m.group(3)) for f in (m.group(1), m.group(2)) if f})
WORKER_FLAGS.pop("-h", None), WORKER_FLAGS.pop("--help", None)
check("the flags of crane-server and cranesim worker read from their --help",
      len(SERVER_FLAGS) > 20 and SERVER_FLAGS.get("--database") and wh.returncode == 0 and
      WORKER_FLAGS == {"--database": True, "-j": True, "--jobs": True, "--lease": True,
                       "--exit-when-idle": False, "--max-wall": True, "--max-result-bytes": True,
                       "--max-attempts": True},
      (sorted(SERVER_FLAGS), WORKER_FLAGS, wh.stderr))
check("cranesim --help names the worker's flags as cranesim worker --help does",
      USAGE_FLAGS == {f: v for f, v in WORKER_FLAGS.items() if f != "--jobs"}, (USAGE_FLAGS, WORKER_FLAGS))
check("the worker's limit flags are crane-server's, with the same defaults",
      all(SERVER_FLAGS.get(f) for f in ("--lease", "--max-wall", "--max-result-bytes", "--max-attempts")) and
      all(re.search(r"(?m)^  %s \S+ .*\(default %s\)" % (f, re.escape(re.search(
          r"(?ms)^  %s .*?\(default (\S+)\)" % f, wh.stdout).group(1))), server_help)
          for f in ("--lease", "--max-wall", "--max-result-bytes", "--max-attempts")), wh.stdout)
p = run("worker", "--max-attempts", "0")
check("cranesim worker: a limit out of its range is refused with the range",
      p.returncode == 1 and "--max-attempts needs a number in [1, 1000]" in p.stderr, p.stderr)


def bad_args(args, flags):
    """What is wrong with a command line's flags (empty: nothing)."""
    wrong, i = [], 0
    while i < len(args):
        a = str(args[i])
        name = a.split("=", 1)[0]
        if name not in flags:
            wrong.append("%r is not a flag of it" % a)
        elif flags[name] and "=" not in a:
            if i + 1 >= len(args) or str(args[i + 1]).startswith("--"):
                wrong.append("%s needs a value" % a)
            i += 1
        i += 1
    return wrong


def flag(args, name):
    """The value of flag name in a command line (None if absent)."""
    for i, a in enumerate(args):
        if a == name and i + 1 < len(args):
            return args[i + 1]
    return None


dockerfile = open("docker/Dockerfile").read()
entry = json.loads(re.search(r"(?m)^ENTRYPOINT (\[.*\])$", dockerfile).group(1))
check("the Dockerfile's entrypoint: crane-server with its flags",
      entry[0] == "crane-server" and not bad_args(entry[1:], SERVER_FLAGS), bad_args(entry[1:], SERVER_FLAGS))
port = int(flag(entry, "--port"))
check("it listens on the port the image exposes", re.search(r"(?m)^EXPOSE %d$" % port, dockerfile), port)
copied = re.search(r"(?m)^COPY --from=build (/src/build/\S+(?: /src/build/\S+)*) /usr/local/bin/$", dockerfile)
check("the image gets the binaries the build makes (crane-server, cranesim, cranesim-full)",
      copied and all(os.path.exists(b.replace("/src/", "")) for b in copied.group(1).split())
      and {os.path.basename(b) for b in copied.group(1).split()} >= {"crane-server", "cranesim", "cranesim-full"},
      copied and copied.group(1))
uid = int(re.search(r"--uid (\d+)", dockerfile).group(1))

compose = yaml.safe_load(open("docker/compose.yaml"))
svc = compose["services"]
problems = []
for name, c in svc.items():
    for d in c.get("depends_on", []):
        if d not in svc:
            problems.append("%s depends on %s, which is not a service" % (name, d))
    for v in c.get("volumes", []):
        src = v.split(":")[0]
        if src.startswith("."):
            if not os.path.exists(os.path.join("docker", src)):
                problems.append("%s mounts %s, which is not there" % (name, src))
        elif src not in (compose.get("volumes") or {}):
            problems.append("%s uses the volume %s, not declared" % (name, src))
    if c.get("build"):
        if c["build"].get("dockerfile") != "docker/Dockerfile" or c["build"].get("context") != "..":
            problems.append("%s is not built from docker/Dockerfile" % name)
        problems += ["%s: %s" % (name, w) for w in bad_args(entry[1:] + c.get("command", []), SERVER_FLAGS)]
        for p in c.get("ports", []):
            if int(str(p).rsplit(":", 1)[1]) != port:
                problems.append("%s publishes %s, not the entrypoint's port %d" % (name, p, port))
check("compose: every service's flags exist, its dependencies, volumes and mounted files too",
      not problems, problems)
single = svc["cranedyn"]
check("compose: the single instance keeps its jobs on its volume (--data)",
      flag(single["command"], "--data") == single["volumes"][0].split(":")[1], single)
pg, fleet, proxy = svc["postgres"], svc["fleet"], svc["proxy"]
url = fleet["environment"]["CRANEDYN_DATABASE"]
m = re.match(r"postgresql://([^:@]+):([^@]+)@([^:/]+):5432/(\w+)$", url)
env = pg["environment"]
check("compose: the replicas' CRANEDYN_DATABASE names the postgres service, its user, password and database",
      m and m.group(3) == "postgres" and pg["image"].startswith("postgres:") and
      (m.group(1), m.group(2), m.group(4)) == (env["POSTGRES_USER"], env["POSTGRES_PASSWORD"], env["POSTGRES_DB"]),
      url)
check("compose: several replicas, no port of their own, started once the database is healthy",
      fleet["deploy"]["replicas"] >= 2 and "ports" not in fleet and
      fleet["depends_on"]["postgres"]["condition"] == "service_healthy" and "healthcheck" in pg,
      fleet)
check("compose: the fleet profile has the database, the replicas and the proxy; the single instance is outside it",
      all("fleet" in svc[n].get("profiles", []) for n in ("postgres", "fleet", "proxy")) and "profiles" not in single)
conf_mount = next(v for v in proxy["volumes"] if "nginx" in v)
conf = open(os.path.join("docker", conf_mount.split(":")[0])).read()
listen = int(re.search(r"listen (\d+);", conf).group(1))
check("compose: one port in front of them: nginx's upstream is the replicas on the entrypoint's port",
      re.search(r"server fleet:%d\b" % port, conf) and len(proxy["ports"]) == 1 and
      int(proxy["ports"][0].rsplit(":", 1)[1]) == listen and "fleet" in proxy["depends_on"],
      (proxy["ports"], listen))

kube = [d for d in yaml.safe_load_all(open("deploy/kubernetes.yaml")) if d]
kinds = {d["kind"]: d for d in kube}
dep, service, job = kinds.get("Deployment"), kinds.get("Service"), kinds.get("Job")
check("kubernetes: a Deployment, a Service and a Job", dep and service and job, sorted(kinds))
pod = dep["spec"]["template"]
ctr = pod["spec"]["containers"][0]
labels = pod["metadata"]["labels"]
check("kubernetes: the Deployment's replicas and flags (its args after the image's entrypoint)",
      dep["spec"]["replicas"] >= 2 and not bad_args(entry[1:] + ctr.get("args", []), SERVER_FLAGS)
      and "command" not in ctr, bad_args(entry[1:] + ctr.get("args", []), SERVER_FLAGS))
check("kubernetes: its selector, the Service's and the ports fit its pods",
      dep["spec"]["selector"]["matchLabels"].items() <= labels.items() and
      service["spec"]["selector"].items() <= labels.items() and
      not service["spec"]["selector"].items() <= job["spec"]["template"]["metadata"]["labels"].items() and
      any(p["containerPort"] == port and p["name"] == service["spec"]["ports"][0]["targetPort"]
          for p in ctr["ports"]))
openapi = json.load(open("server/openapi.json"))
probes = [ctr[k]["httpGet"] for k in ("readinessProbe", "livenessProbe")]
check("kubernetes: its probes ask the health route, which needs no token",
      all(p["path"] in openapi["paths"] and openapi["paths"][p["path"]]["get"].get("security") == [] and
          p["port"] in [q["name"] for q in ctr["ports"]] for p in probes), probes)
wctr = job["spec"]["template"]["spec"]["containers"][0]
wcmd = wctr["command"]
check("kubernetes: an Indexed Job of cranesim worker --exit-when-idle, with worker flags only",
      job["spec"]["completionMode"] == "Indexed" and wcmd[:2] == ["cranesim", "worker"] and
      "--exit-when-idle" in wcmd and not bad_args(wcmd[2:], WORKER_FLAGS) and
      job["spec"]["template"]["spec"]["restartPolicy"] in ("OnFailure", "Never"), bad_args(wcmd[2:], WORKER_FLAGS))
dbenv = [e for c in (ctr, wctr) for e in c["env"] if e["name"] == "CRANEDYN_DATABASE"]
check("kubernetes: both read the database URL from the same Secret, run the same image, as the image's user",
      len(dbenv) == 2 and dbenv[0]["valueFrom"] == dbenv[1]["valueFrom"] and
      "secretKeyRef" in dbenv[0]["valueFrom"] and ctr["image"] == wctr["image"] and
      pod["spec"]["securityContext"]["runAsUser"] == uid ==
      job["spec"]["template"]["spec"]["securityContext"]["runAsUser"])
check("kubernetes: the worker's lease and limits are the replicas' (a claim renewed by either lasts as long, "
      "a job's outcome does not depend on where it runs)",
      flag(wcmd, "--lease") == flag(ctr["args"], "--lease") and
      all(flag(wcmd, f) == flag(ctr["args"], f) for f in WORKER_FLAGS if f.startswith("--max-")),
      (wcmd, ctr["args"]))

# the command lines run for real, as far as they can without Docker
env = {k: v for k, v in os.environ.items() if k != "CRANEDYN_DATABASE"}
p = subprocess.run(["build/cranesim", *wcmd[1:]], capture_output=True, text=True, timeout=60, env=env)
check("kubernetes: the Job's command parses: without a database it asks for one",
      p.returncode == 1 and "--database URL (or CRANEDYN_DATABASE) is needed" in p.stderr, p.stderr)
data = os.path.join(tmp, "data")
args = [a for a in entry[1:] + single["command"] + ctr["args"]]
args = [data if a == flag(single["command"], "--data") else "static" if a == flag(entry, "--static") else a
        for a in args]
args[args.index("--port") + 1], args[args.index("--bind") + 1] = "0", "127.0.0.1"
srv = subprocess.Popen([SERVER, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
got = srv.stdout.readline().strip()
health = {}
if got.isdigit():
    import http.client  # noqa: E402
    c = http.client.HTTPConnection("127.0.0.1", int(got), timeout=30)
    c.request("GET", "/api/v1/health")
    health = json.loads(c.getresponse().read())
srv.send_signal(signal.SIGTERM)
rc = srv.wait(timeout=60)
check("the entrypoint with the compose command and the Deployment's args starts (SQLite in place of the database) "
      "and stops cleanly", health.get("store", {}).get("backend") == "sqlite" and health.get("workers") == 2
      and rc == 0, (args, health, rc))

# every crane-server and cranesim worker command line of docs/deploy.md's
# shell blocks
doc_bad = []
blocks = "\n".join(re.findall(r"(?ms)^```sh\n(.*?)^```", open("docs/deploy.md").read()))
for line in re.findall(r"(?m)^(?:build/)?(crane-server .*|cranesim worker .*)$", blocks):
    words = line.split()
    flags = SERVER_FLAGS if words[0] == "crane-server" else WORKER_FLAGS
    doc_bad += ["%s: %s" % (line, w) for w in bad_args(words[1:] if flags is SERVER_FLAGS else words[2:], flags)]
check("docs/deploy.md: its command lines use only flags the binaries have", not doc_bad, doc_bad)

checks.finish()
