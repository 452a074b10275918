"""A fleet on one PostgreSQL store (a throwaway cluster of our own, on a
Unix socket in build/): three instances; 200 simulations posted
round-robin while one instance is kill -9ed in the middle: every accepted
id finishes, and a GET of each from each surviving instance gives the same
bytes; the work is shared (each instance's /metrics counts the runs its own
workers did, and they add up); the database restarted under load: the
instances reconnect and nothing accepted is lost, and both answer the
same bytes as soon as both say a job ended; an instance whose run ends
while the database is away answers it running until its end is stored,
and once fenced (another instance ran it meanwhile) the winner's bytes;
the database stopped:
health says so and new jobs get 503; a study posted to one
instance is served the same by all; a `cranesim worker` started during a
backlog takes a share and stops when the queue is empty; a long run's
progress, read from the store, grows on an instance that does not run it;
the compose file's nginx in front of three instances on one port; a
200-variant study posted to one of three instances is run by the workers
of all of them and by a `cranesim worker` started during it, and its
result is the same bytes from each and as on one in-memory server; a
database of a newer schema is refused."""
import json
import os
import re
import shutil
import signal
import subprocess
import threading
import time

from pg_lib import Cluster
from server_lib import CLI, ROOT, Checks, Server, free_port, metric, short_spec, start_nginx

T = Checks()
ok = T.check
API = "/api/v1"
SAN = os.environ.get("CD_SANITIZED") == "1"
LEASE = "2"  # s: a dead instance's jobs are taken over within about this


def cli_csv(spec):
    """The CSV of `cranesim run --csv` of spec (bytes)."""
    p = os.path.join(ROOT, "build", "pg-spec-%d.json" % os.getpid())
    with open(p, "w") as f:
        json.dump(spec, f)
    o = p + ".csv"
    subprocess.run([CLI, "run", p, "-o", "/dev/null", "--csv", o], check=True, cwd=ROOT,
                   capture_output=True)
    with open(o, "rb") as f:
        b = f.read()
    os.unlink(p)
    os.unlink(o)
    return b


def long_spec(t_end):
    """A run of t_end s with few samples: long to compute, small to store."""
    s = short_spec(t_end)
    s["simulation"]["output_dt"] = 0.1
    return s


def runs(srv):
    t = srv.get("/metrics")[2].decode()
    return sum(float(l.split()[1]) for l in t.splitlines()
               if l.startswith("cranedyn_simulations_total{"))


def wait_all(servers, ids, timeout=180):
    """Every id ended, as seen from every server; {id: bytes per server}."""
    left, seen, deadline = set(ids), {}, time.time() + timeout
    while left and time.time() < deadline:
        for i in list(left):
            docs = [s.get(API + "/simulations/" + i)[2] for s in servers]
            st = [json.loads(d).get("status") for d in docs]
            if all(x in ("done", "failed") for x in st):
                seen[i] = docs
                left.discard(i)
        if left:
            time.sleep(0.2)
    return seen


def where_differ(x, y):
    """Where two answers first differ, with a little of each around it."""
    k = next((i for i in range(min(len(x), len(y))) if x[i] != y[i]), min(len(x), len(y)))
    return "from byte %d (of %d and %d): %r / %r" % (k, len(x), len(y), x[max(0, k - 80):k + 120],
                                                      y[max(0, k - 80):k + 120])


def fleet(pg):
    srv = [Server("--database", pg.url, "--workers", "1", "--lease", LEASE) for _ in range(3)]
    ids, refused, lock, spec_of = [], [], threading.Lock(), {}

    def post(k):
        s = srv[k % 3]
        if s.proc.poll() is not None:
            return
        try:
            spec = short_spec(0.1 + 0.001 * k)
            st, _, body = s.post_json(API + "/simulations?async=1", spec)
        except OSError:
            return  # the killed one: not accepted
        with lock:
            if st == 202:
                ids.append(json.loads(body)["id"])
                spec_of[ids[-1]] = spec
            else:
                refused.append(st)

    t_kill = 0
    for k in range(200):
        post(k)
        if k == 100:
            # kill -9 while it runs one of the long jobs (its lease in the
            # database names its pid): long jobs until it has one
            deadline, long_ids = time.time() + 30, []
            while time.time() < deadline:
                st, _, body = srv[2].post_json(API + "/simulations?async=1",
                                               long_spec(150 + 0.01 * k))
                if st == 202:
                    ids.append(json.loads(body)["id"])
                    long_ids.append(ids[-1])
                k += 1
                held = pg.psql("SELECT count(*) FROM jobs WHERE state = 1 AND owner LIKE '%%:%d:%%'"
                               " AND id IN (%s)" % (srv[2].proc.pid,
                                                    ",".join("'%s'" % i for i in long_ids)))
                if held != "0":
                    break
                time.sleep(0.1)
            srv[2].proc.send_signal(signal.SIGKILL)
            t_kill = time.time()
            srv[2].stop()
    alive = srv[:2]
    ok(len(ids) >= 160 and not refused, "accepted %d (those posted to the killed instance after "
       "its death were not), refused %r" % (len(ids), refused[:5]))
    seen = wait_all(alive, ids)
    ok(len(seen) == len(ids), "every accepted id ended (%d of %d)" % (len(seen), len(ids)))
    done = sum(1 for d in seen.values() if json.loads(d[0])["status"] == "done")
    ok(done == len(ids), "all of them done (%d)" % done)
    same = sum(1 for d in seen.values() if d[0] == d[1])
    ok(same == len(seen), "a GET of each from each surviving instance: the same bytes (%d of %d)"
       % (same, len(seen)))
    # the CSV is made from the stored result by whichever instance is asked
    # (none is stored): the same bytes from each, and cranesim's own CSV
    csvs = [[s.get(API + "/simulations/%s/result.csv" % i) for s in alive] for i in ids[:12]]
    ok(all(c[0][0] == 200 and c[0][2].startswith(b"t_s,") and c[0] == c[1] for c in csvs),
       "the CSV of 12 ids from each surviving instance: 200, the same bytes")
    ok(csvs and ids[0] in spec_of and csvs[0][0][2] == cli_csv(spec_of[ids[0]]),
       "a CSV made from the stored result is cranesim run --csv of its spec")
    r = [runs(s) for s in alive]
    ok(all(x > 10 for x in r), "both surviving instances ran a share: %r" % r)
    ok(sum(r) <= len(ids) + 10 and sum(r) >= len(ids) - 110,
       "their own counts add up to the jobs (%r for %d, the killed one ran the rest)" % (r, len(ids)))
    exp = sum(metric(s, "cranedyn_lease_expiries_total") for s in alive)
    retried = int(pg.psql("SELECT count(*) FROM jobs WHERE attempts > 1"))
    ok(exp >= 1 and retried >= 1, "the killed instance's running job was taken over when its "
       "lease ran out (%g expiries counted, %d jobs with a second attempt)" % (exp, retried))
    return alive


def db_restart(pg, srv):
    ids, codes = [], []
    stop = threading.Event()

    def poster():
        k = 0
        while not stop.is_set():
            s = srv[k % 2]
            try:
                st, _, body = s.post_json(API + "/simulations?async=1", short_spec(0.1 + 0.0003 * k))
                codes.append(st)
                if st == 202:
                    ids.append(json.loads(body)["id"])
            except OSError:
                codes.append(0)
            k += 1
            time.sleep(0.01)

    t = threading.Thread(target=poster)
    t.start()
    deadline = time.time() + 60
    while len(ids) < 10 and time.time() < deadline:
        time.sleep(0.05)
    before = len(ids)
    pg.restart()
    # posting goes on until ten more are accepted after the restart (the
    # instances reconnected): a count of states, not of a time
    deadline = time.time() + 60
    while len(ids) < before + 10 and time.time() < deadline:
        time.sleep(0.05)
    stop.set()
    t.join()
    ok(before >= 10 and len(ids) >= before + 10,
       "jobs accepted before (%d) and after the restart (%d)" % (before, len(ids) - before))
    ok(all(c in (202, 503) for c in codes), "posts during the restart: 202 or 503 only (%r)"
       % sorted(set(codes)))
    # an instance publishes a job's end only once the store has taken it,
    # so both answer the stored bytes as soon as both say it ended: no
    # waiting for them to agree
    seen = wait_all(srv, ids)
    differ = [i for i, d in seen.items() if d[0] != d[1]]
    for i in differ[:3]:
        print("    not the same bytes from both: %s\n      %s" % (i, where_differ(*seen[i])), flush=True)
    ok(len(seen) == len(ids) and not differ,
       "after the database restart every accepted job ended, the same bytes from both as soon as "
       "both say it ended (%d of %d ended, %d differ)" % (len(seen), len(ids), len(differ)))
    h = [json.loads(s.get(API + "/health")[2])["store"] for s in srv]
    ok(all(x["backend"] == "postgresql" and x["reachable"] for x in h), "both reconnected: %r" % h)


def end_in_outage(pg, srv):
    """The database stops while instance A runs a job and stays away past
    A's lease; A, paused (SIGSTOP) once its end write has failed, cannot
    renew, so B takes the job over and ends it first; A's end is then
    fenced. A must never answer the job ended with its own run's bytes
    (its measured times differ from B's): while its end is not committed
    it answers the job running, with its progress, then the stored bytes,
    the same as B's the moment both say it ended."""
    a, b = srv
    stale0 = metric(a, "cranedyn_store_stale_writes_total")
    # B paused while A claims the job, so that A runs it; A paused once it
    # holds it, while the database stops
    b.proc.send_signal(signal.SIGSTOP)
    try:
        st, _, body = a.post_json(API + "/simulations?async=1&fresh=1", long_spec(970))
        jid = json.loads(body)["id"] if st == 202 else ""
        deadline = time.time() + 30
        while time.time() < deadline and pg.psql(
                "SELECT owner LIKE '%%:%d:%%' FROM jobs WHERE id = '%s'" % (a.proc.pid, jid)) != "t":
            time.sleep(0.02)
        a.proc.send_signal(signal.SIGSTOP)
        pg.stop()
        a.proc.send_signal(signal.SIGCONT)
        # its run ends during the outage: the end write fails and is
        # retried (cranedyn_store_ends_owed), or (before the fix) the run
        # was published done at once
        deadline, doc = time.time() + 60, {}
        while time.time() < deadline:
            doc = json.loads(a.get(API + "/simulations/" + jid)[2])
            if doc.get("status") in ("done", "failed") or metric(a, "cranedyn_store_ends_owed") >= 1:
                break
            time.sleep(0.1)
        ok(doc.get("status") == "running" and doc.get("progress") == 1 and "result" not in doc,
           "the run ended on A with the database away: A answers it running (progress %r), its "
           "result unpublished until the store takes its end (%r)" % (doc.get("progress"),
                                                                      doc.get("status")))
        a.proc.send_signal(signal.SIGSTOP)
        pg.start()
    finally:
        b.proc.send_signal(signal.SIGCONT)
    # A's lease has run out: B claims the job (attempt 2) and ends it
    deadline = time.time() + 60
    while time.time() < deadline and pg.psql(
            "SELECT attempts = 2 AND state = 2 FROM jobs WHERE id = '%s'" % jid) != "t":
        time.sleep(0.1)
    won = b.get(API + "/simulations/" + jid)[2]
    ok(json.loads(won)["status"] == "done", "B took the job over and ended it (attempt 2)")
    a.proc.send_signal(signal.SIGCONT)
    # from A's resumption on: whenever both say it ended, the same bytes
    deadline, polls, bad, mine = time.time() + 90, 0, 0, b""
    while time.time() < deadline:
        mine, theirs = a.get(API + "/simulations/" + jid)[2], b.get(API + "/simulations/" + jid)[2]
        ended = [json.loads(d)["status"] in ("done", "failed") for d in (mine, theirs)]
        polls += 1
        if all(ended) and mine != theirs:
            bad += 1
            print("    A and B both say ended, with other bytes:\n      %s"
                  % where_differ(mine, theirs), flush=True)
        if all(ended) and metric(a, "cranedyn_store_ends_owed") == 0:
            break
        time.sleep(0.05)
    ok(bad == 0 and mine == won, "resumed, A answers B's bytes whenever both say the job ended "
       "(%d of %d polls differed), and in the end B's (%s)" % (bad, polls, mine == won))
    ok(metric(a, "cranedyn_store_stale_writes_total") > stale0 and
       metric(a, "cranedyn_store_ends_owed") == 0,
       "A's end was fenced (a stale write), none left owed")


def unreachable(pg, srv):
    """The database stopped: health says so (degraded, not reachable, why),
    new jobs get 503; started again: reachable again, jobs accepted."""
    pg.stop()
    h = json.loads(srv[0].get(API + "/health")[2])
    ok(h["status"] == "degraded" and h["store"]["reachable"] is False and h["store"].get("error"),
       "the database stopped: health degraded, not reachable, with the reason: %r" % h)
    st = srv[1].post_json(API + "/simulations?async=1", short_spec(0.2))[0]
    ok(st == 503, "a new job meanwhile: 503 (%d)" % st)
    pg.start()
    deadline = time.time() + 60
    while time.time() < deadline and not json.loads(srv[0].get(API + "/health")[2])["store"][
            "reachable"]:
        time.sleep(0.1)
    h = json.loads(srv[0].get(API + "/health")[2])
    ok(h["status"] == "ok" and h["store"]["reachable"] is True, "started again: reachable: %r" % h)
    st, _, body = srv[1].post_json(API + "/simulations?async=1", short_spec(0.21))
    seen = wait_all(srv, [json.loads(body)["id"]] if st == 202 else [])
    ok(st == 202 and len(seen) == 1, "and jobs accepted and run again (%d)" % st)


def stale_worker(pg, srv):
    """A paused instance (SIGSTOP) loses its lease; another takes the job
    over (a new attempt); resumed, its late end is fenced: it changes
    nothing, and it then answers with the winner's bytes like the other."""
    # the other two paused while the new one starts and claims the job, so
    # that it runs it whatever the machine's speed (blocking them with long
    # runs failed when a fast machine ended those first); its job as long as
    # --max-steps allows (~1 s), so that it still runs at the pause
    for o in srv:
        o.proc.send_signal(signal.SIGSTOP)
    try:
        a = Server("--database", pg.url, "--workers", "1", "--lease", LEASE)
        st, _, body = a.post_json(API + "/simulations?async=1&fresh=1", long_spec(990))
        jid = json.loads(body)["id"]
        deadline = time.time() + 30
        while time.time() < deadline and pg.psql(
                "SELECT owner LIKE '%%:%d:%%' FROM jobs WHERE id = '%s'" % (a.proc.pid, jid)) != "t":
            time.sleep(0.02)
        a.proc.send_signal(signal.SIGSTOP)
    finally:
        for o in srv:
            o.proc.send_signal(signal.SIGCONT)
    deadline = time.time() + 60
    while time.time() < deadline and pg.psql("SELECT attempts FROM jobs WHERE id = '%s'" % jid) != "2":
        time.sleep(0.1)
    a.proc.send_signal(signal.SIGCONT)
    seen = wait_all([srv[0], srv[1], a], [jid])
    docs = seen.get(jid, [b"", b"", b""])
    ok(pg.psql("SELECT attempts FROM jobs WHERE id = '%s'" % jid) == "2",
       "the paused instance's job was taken over (attempt 2)")
    deadline = time.time() + 30
    while time.time() < deadline and metric(a, "cranedyn_store_stale_writes_total") < 1:
        time.sleep(0.1)
    ok(metric(a, "cranedyn_store_stale_writes_total") >= 1, "its late end was fenced (a stale write)")
    again = a.get(API + "/simulations/" + jid)[2]
    ok(docs[0] == docs[1] and again == docs[0],
       "after it every instance answers the winner's bytes, the resumed one too")
    rc, _ = a.stop()
    ok(rc == 0, "the resumed instance stops cleanly (%d)" % rc)


def study(srv):
    st, _, body = srv[0].post_json(API + "/studies?wait=1", {"builtin": "rigid-vs-flexible"},
                                   timeout=300)
    ok(st == 201, "a study on the fleet (%d)" % st)
    if st != 201:
        return
    sid = json.loads(body)["id"]
    a, b = (s.get(API + "/studies/" + sid)[2] for s in srv)
    ok(a == b and json.loads(a)["status"] == "done", "the study, the same bytes from both")
    c1 = srv[1].get(API + "/studies/%s/images/z.png" % sid)
    c0 = srv[0].get(API + "/studies/%s/images/z.png" % sid)
    ok(c1[0] == 200 and c0[0] == 200 and c1[2][:4] == b"\x89PNG", "its chart from both")


def study_runs(srv):
    return metric(srv, 'cranedyn_work_total{kind="study_run"}')


def result_bytes(doc):
    """The bytes of a study document's "result" member (the comparison)."""
    k = doc.find(b',"result":')
    return doc[k + len(b',"result":'):-1] if k >= 0 else b""


def untimed(b):
    """The bytes with each run's wall-clock figure (summary.engine_ms, which
    differs run to run) set to 0: all the rest is deterministic. Under the
    sanitizers (server_san.sh) the ASan server shares the fleet with the
    plain cranesim worker and CLI, each run's meta.build naming its binary's
    build: that too is set aside there."""
    b = re.sub(rb'"engine_ms":[0-9.eE+-]+', b'"engine_ms":0', b)
    if os.environ.get("CD_SANITIZED"):
        b = re.sub(rb'"build":"[^"]*"', b'"build":""', b)
    return b


def spread_study():
    b = short_spec(20)
    b["simulation"]["output_dt"] = 0.05
    return {"name": "fleet", "base": b, "vary": [
        {"path": "base.sdes[*].z.c", "range": {"from": 5e5, "to": 5e6, "n": 20}},
        {"path": "loads[0].mass", "range": {"from": 100, "to": 1000, "n": 10}}]}


def spread(pg, alive):
    """A 200-variant study posted to one of three instances: each run (200
    variants, 10 rigid twins) is a job of the shared queue, taken by the
    workers of all three and by a cranesim worker that joins during it."""
    srv = alive + [Server("--database", pg.url, "--workers", "1", "--lease", LEASE)]
    before = [study_runs(s) for s in srv]
    st, _, body = srv[0].post_json(API + "/studies", spread_study())
    ok(st == 202, "a 200-variant study accepted by one instance (%d)" % st)
    if st != 202:
        return
    sid = json.loads(body)["id"]
    w = subprocess.Popen([CLI, "worker", "--database", pg.url, "-j", "1", "--lease", LEASE,
                          "--exit-when-idle"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         cwd=ROOT)
    seen_running, last, regress, deadline = set(), [0, 0, 0], 0, time.time() + 300
    while time.time() < deadline:
        docs = [json.loads(s.get(API + "/studies/" + sid)[2]) for s in srv]
        for k, d in enumerate(docs):
            if d["status"] == "running" and d["runs_done"] > 0:
                seen_running.add(k)
            regress += d["runs_done"] < last[k]
            last[k] = d["runs_done"]
        if all(d["status"] in ("done", "failed") for d in docs):
            break
        time.sleep(0.2)
    out, err = w.communicate(timeout=120)
    ran = int(out.decode().strip() or "0") if w.returncode == 0 else -1
    docs = [s.get(API + "/studies/" + sid)[2] for s in srv]
    d0 = json.loads(docs[0])
    ok(d0["status"] == "done" and d0["runs_done"] == 210 and d0["runs_total"] == 210 and
       d0["nvariant"] == 200 and d0["ntwin"] == 10, "the study done: %r" % {
           k: d0.get(k) for k in ("status", "runs_done", "runs_total", "nvariant", "ntwin")})
    ok(len(seen_running) == 3 and regress == 0,
       "its progress seen running from every instance (%r), never going back" % sorted(seen_running))
    ok(docs[0] == docs[1] == docs[2], "GET of the study: the same bytes from the three instances")
    csv = [s.get(API + "/studies/%s/result.csv" % sid)[2] for s in srv]
    ok(csv[0] == csv[1] == csv[2] and csv[0].startswith(b"variant,label,status"),
       "its table, the same from the three")
    mine = [study_runs(s) - b for s, b in zip(srv, before)]
    print("spread study: the instances ran %r of its runs, the cranesim worker %d" % (mine, ran))
    ok(all(x > 0 for x in mine) and ran > 0 and sum(mine) + ran == 210,
       "every instance's workers ran a share (%r) and the cranesim worker %d: %d runs of 210"
       % (mine, ran, sum(mine) + ran))
    ok(w.returncode == 0, "the cranesim worker stopped when the queue was empty (%d): %s"
       % (w.returncode, err.decode()[-300:]))
    mem = Server("--workers", "2")
    st, _, one = mem.post_json(API + "/studies?wait=1", spread_study(), timeout=300)
    mem.stop()
    with open(os.path.join(pg.dir, "study.json"), "w") as f:
        json.dump(spread_study(), f)
    cli = subprocess.run([CLI, "study", os.path.join(pg.dir, "study.json"), "-j", "2"],
                         capture_output=True, cwd=ROOT, timeout=300).stdout
    r = untimed(result_bytes(docs[0]))
    ok(st == 201 and r and r == untimed(result_bytes(one)),
       "its result: the same bytes as the study on one in-memory server, the runs' engine_ms"
       " aside (%d bytes, %d)" % (len(r), len(untimed(result_bytes(one)))))
    ok(r == untimed(cli), "and as cranesim study (%d bytes)" % len(untimed(cli)))
    spread_kill(pg, srv, untimed(result_bytes(one)))
    rc, _ = srv[2].stop()
    ok(rc == 0, "the third instance stops cleanly (%d)" % rc)


def spread_kill(pg, srv, expect):
    """The same study again, a cranesim worker kill -9ed while it runs one
    of its runs: that run is taken again once its lease runs out, and the
    comparison is the same."""
    st, _, body = srv[1].post_json(API + "/studies", spread_study())
    sid = json.loads(body)["id"]
    exp0 = sum(metric(s, "cranedyn_lease_expiries_total") for s in srv)
    w = subprocess.Popen([CLI, "worker", "--database", pg.url, "-j", "1", "--lease", LEASE],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT)
    held, deadline = None, time.time() + 60
    while time.time() < deadline and not held:
        # stopped first, so that the run it holds cannot end meanwhile
        w.send_signal(signal.SIGSTOP)
        held = pg.psql("SELECT id FROM jobs WHERE parent = '%s' AND state = 1 AND owner LIKE"
                       " '%%:%d:%%'" % (sid, w.pid)).strip() or None
        if not held:
            w.send_signal(signal.SIGCONT)
            time.sleep(0.02)
    w.kill()
    w.communicate()
    deadline = time.time() + 300
    while time.time() < deadline:
        d = json.loads(srv[0].get(API + "/studies/" + sid)[2])
        if d["status"] in ("done", "failed"):
            break
        time.sleep(0.2)
    docs = [s.get(API + "/studies/" + sid)[2] for s in srv]
    again = pg.psql("SELECT attempts FROM jobs WHERE id = '%s'" % held) if held else ""
    exp = sum(metric(s, "cranedyn_lease_expiries_total") for s in srv) - exp0
    ok(held and again == "2" and exp >= 1,
       "the run the killed worker held was taken again after its lease (attempts %r, %g lease "
       "expiries)" % (again, exp))
    ok(json.loads(docs[0])["status"] == "done" and docs[0] == docs[1] == docs[2] and
       untimed(result_bytes(docs[0])) == expect,
       "the study still done, the same from the three and as on one server")


def study_wall(pg):
    """--max-study-wall on a spread study: the limit of the instance it was
    posted to (kept with the study) holds wherever its runs run. A is posted
    to with a quarter of the study's time, B has 600 s (the default): the runs claimed after the
    study's limit (from its creation, on the database's clock) end unrun with
    the one-process message, those under way are cut at what the study has
    left, and the study still ends with its comparison, the same bytes from
    both (with its "stopped" note)."""
    b = Server("--database", pg.url, "--workers", "1", "--lease", LEASE)
    base = short_spec(200)
    base["simulation"]["output_dt"] = 1.0
    # the limit a quarter of what the study's 41 runs take on the two
    # instances here, measured (a fixed 2.5 s outlasted the whole study on
    # a quiet machine)
    t0 = time.time()
    b.post_json(API + "/simulations?fresh=1", base)
    limit = "%.3g" % max(0.2, (time.time() - t0) * 41 / 2 / 4)
    a = Server("--database", pg.url, "--workers", "1", "--lease", LEASE, "--max-study-wall", limit,
               "--max-study-bytes", "400000")
    # --max-study-bytes: what a spread study would keep in the store (its
    # runs' specs, its twins' points), refused before anything is committed
    jobs0 = pg.psql("SELECT count(*) FROM jobs")
    st, _, body = a.post_json(API + "/studies", spread_study())
    e = json.loads(body) if st == 422 else {}
    ok(st == 422 and e.get("type", "").endswith("limit-exceeded") and
       "--max-study-bytes 400000" in e.get("detail", "") and
       [x.get("path") for x in e.get("errors", [])] == ["vary"] and
       pg.psql("SELECT count(*) FROM jobs") == jobs0,
       "a 200-variant study over --max-study-bytes 400000 refused with 422 at its post, nothing "
       "committed (%d: %s)" % (st, e.get("detail")))
    study = {"name": "wall", "base": base,
             "vary": [{"path": "base.sdes[*].z.c", "range": {"from": 5e5, "to": 5e6, "n": 40}}]}
    before = study_runs(b)
    st, _, body = a.post_json(API + "/studies", study)
    ok(st == 202, "a study posted with --max-study-wall %s accepted (%d)" % (limit, st))
    sid = json.loads(body)["id"] if st == 202 else ""
    deadline = time.time() + 300
    while sid and time.time() < deadline:
        if json.loads(b.get(API + "/studies/" + sid)[2])["status"] in ("done", "failed"):
            break
        time.sleep(0.2)
    docs = [s.get(API + "/studies/" + sid)[2] for s in (a, b)]
    d = json.loads(docs[0])
    res = d.get("result", {})
    vs = res.get("variants", [])
    cut_msg = "not run: the study went over this server's limit --max-study-wall %s s" % limit
    cut = [v for v in vs if v.get("message") == cut_msg]
    walled = [v for v in vs if v["status"] == "limit" and "max_wall" in v.get("message", "")]
    okay = [v for v in vs if v["status"] == "ok"]
    print("--max-study-wall %s: %d variants ran, %d cut short, %d not run; instance B ran %d runs"
          % (limit, len(okay), len(walled), len(cut), study_runs(b) - before))
    ok(d.get("status") == "done" and d["runs_done"] == d["runs_total"] == 41 and len(vs) == 40 and
       len(cut) >= 1 and len(okay) + len(walled) + len(cut) == 40 and
       all(v["status"] == "limit" and not v.get("result") for v in cut) and
       d["runs_failed"] == len(cut) + len(walled) + sum(t.get("status") != "ok" for t in res.get("rigid_twins", [])),
       "the study ends with its comparison, the runs after its %s s not run with the one-process "
       "message (%r)" % (limit, {k: d.get(k) for k in ("status", "runs_done", "runs_failed")}))
    ok(docs[0] == docs[1] and d.get("stopped") == "stopped by this server's limit --max-study-wall "
       "%s s" % limit, "the same bytes from both instances, with the posting instance's limit in "
       "its \"stopped\" (%r)" % d.get("stopped"))
    # its variants and charts, made on the instance asked from what the
    # stored comparison says: a run cut stays unrun, one that ran is made
    # again alone (deterministic: the same bytes from both, but for its
    # measured engine_ms)
    k_cut = vs.index(cut[-1]) if cut else 0
    k_ok = vs.index(okay[0]) if okay else 0
    vc = [s.get(API + "/studies/%s/variants/%d" % (sid, k_cut)) for s in (a, b)]
    vo = [s.get(API + "/studies/%s/variants/%d" % (sid, k_ok)) for s in (a, b)]
    dc = json.loads(vc[0][2]) if vc[0][0] == 200 else {}
    do = json.loads(vo[0][2]) if vo[0][0] == 200 else {}
    ok(vc[0][2] == vc[1][2] and dc.get("status") == "limit" and dc.get("message") == cut_msg and
       dc.get("result") is None, "a variant not run: its document says so, unrun, the same from "
       "both (%r)" % {k: dc.get(k) for k in ("status", "message")})
    ok(not okay or (untimed(vo[0][2]) == untimed(vo[1][2]) and do.get("status") == "ok" and
                    len(do.get("result", {}).get("t", [])) == 201),
       "a variant that ran: its whole result made again, the same from both, engine_ms aside "
       "(%d bytes)" % len(vo[0][2]))
    ch = [s.get(API + "/studies/%s/images/z.png" % sid) for s in (a, b)]
    ok(not okay or all(c[0] == 200 and c[2][:4] == b"\x89PNG" for c in ch),
       "its overlay chart from both (%r)" % [c[0] for c in ch])
    for s in (a, b):
        rc, _ = s.stop()
        ok(rc == 0, "it stops cleanly (%d)" % rc)


def retention(pg):
    """--keep-bytes on the fleet: a spread study counts with its runs' bytes
    and goes with them (410 for the study, its runs deleted, none of them
    named in the gone table)."""
    s = Server("--database", pg.url, "--workers", "2", "--keep-bytes", "150000",
               "--keep-grace", "1")
    st, _, body = s.post_json(API + "/studies?wait=1", small_study(0), timeout=120)
    sid = json.loads(body)["id"]
    run_ids = pg.psql("SELECT string_agg(quote_literal(id), ',') FROM jobs WHERE parent = '%s'"
                      % sid)
    runs0 = str(run_ids.count(",") + 1 if run_ids else 0)
    for k in range(6):
        s.post_json(API + "/simulations", short_spec(0.3 + 0.01 * k))
    deadline = time.time() + 30
    while time.time() < deadline and s.get(API + "/studies/" + sid)[0] != 410:
        time.sleep(0.2)
    code = s.get(API + "/studies/" + sid)[0]
    left = pg.psql("SELECT count(*) FROM jobs WHERE parent = '%s'" % sid)
    named = pg.psql("SELECT count(*) FROM gone WHERE id IN (%s)" % (run_ids or "''"))
    ok(st == 201 and runs0 == "6" and code == 410 and left == "0" and named == "0",
       "--keep-bytes: the oldest, a spread study, answers 410 and its 6 runs went with it (%d, "
       "%s runs, then %d, %s left)" % (st, runs0, code, left))
    rc, _ = s.stop()
    ok(rc == 0, "it stops cleanly (%d)" % rc)


def small_study(k, t_end=0.3):
    """A study of 4 variants and 2 rigid twins (6 runs), the k-th of its kind."""
    base = short_spec(t_end)
    if t_end > 1:
        base["simulation"]["output_dt"] = 1.0
    return {"base": base, "vary": [
        {"path": "base.sdes[*].z.c", "values": [1e6, 5e5]},
        {"path": "loads[0].mass", "values": [100 + k, 200 + k]}]}


def posted(srv, path, obj, timeout=60):
    """(status, document) of a POST; (0, {}) when no answer came in timeout s."""
    try:
        st, _, body = srv.post_json(path, obj, timeout=timeout)
    except OSError:
        return 0, {}
    try:
        return st, json.loads(body)
    except ValueError:
        return st, {}


def posted_aside(srv, path, obj, timeout):
    """A POST sent from a thread: (the thread, a dict whose "r" is its
    (status, document) once the thread is joined)."""
    answer = {}
    t = threading.Thread(target=lambda: answer.update(r=posted(srv, path, obj, timeout=timeout)))
    t.start()
    return t, answer


def job_named(pg, where, text):
    """The id of the job whose spec holds text (WHERE where), polled for up to 60 s ("" if none)."""
    deadline, jid = time.time() + 60, ""
    while time.time() < deadline and not jid:
        jid = pg.psql("SELECT id FROM jobs WHERE %s AND convert_from(spec, 'UTF8') LIKE '%%%s%%'"
                      % (where, text))
        time.sleep(0.02)
    return jid


def retention_waiters(pg):
    """Retention never takes what a request waits for nor what ended just
    now (--keep-grace, 60 s by default, on the database's clock): with
    --keep-bytes 1 (every finished job is over it) each spread study and
    each simulation posted with ?wait=1 is answered with its document, and
    a GET right after finds it. Before, the first study's request hung (the
    study was removed right after its end, before that request was woken)
    and the server aborted at its stop. A job removed from the store while a
    request waits on it (by hand: the API has no DELETE) answers that
    request 410 at once, saying so."""
    s = Server("--database", pg.url, "--workers", "2", "--keep-bytes", "1")
    got = []
    for k in range(4):
        st, doc = posted(s, API + "/studies?wait=1", small_study(10 + k))
        again = s.get(API + "/studies/" + doc["id"])[0] if "id" in doc else 0
        got.append((st, doc.get("status"), "result" in doc, again))
        if st == 0:
            break
    ok(got == [(201, "done", True, 200)] * 4,
       "--keep-bytes 1: four spread studies posted with ?wait=1, each answered 201 with its "
       "comparison, and found by a GET after (%r)" % got)
    got = []
    for k in range(4):
        st, doc = posted(s, API + "/simulations?wait=1", short_spec(0.33 + 0.01 * k))
        again = s.get(API + "/simulations/" + doc["id"])[0] if "id" in doc else 0
        got.append((st, doc.get("status"), again))
        if st == 0:
            break
    ok(got == [(201, "done", 200)] * 4,
       "--keep-bytes 1: four simulations posted with ?wait=1, each answered 201 done and found "
       "by a GET after (%r)" % got)
    rc, _ = s.stop()
    ok(rc == 0, "it stops cleanly (%d)" % rc)
    # removed by hand while a request waits on it: two runs of many seconds (2e7 steps of 1
    # ms; 4e6 under the sanitizers), found by their t_end: the first runs on this instance
    # (one worker) or another, the second is queued behind it (no news of its removal reaches
    # the instance: the janitor's round reads it gone) or runs on another instance
    s = Server("--database", pg.url, "--workers", "1", "--max-steps", "1e8", "--max-wall", "600")
    spec, second = short_spec(4000.5 if SAN else 20000.5), short_spec(4000.25 if SAN else 20000.25)
    spec["simulation"]["output_dt"] = second["simulation"]["output_dt"] = 10.0
    t, answer = posted_aside(s, API + "/simulations?wait=1", spec, 300)
    jid = job_named(pg, "state = 1 AND kind = 0", spec["simulation"]["t_end"])
    tq, queued = posted_aside(s, API + "/simulations?wait=1", second, 60)
    qid = job_named(pg, "kind = 0", second["simulation"]["t_end"])
    for i in (qid, jid):
        pg.psql("WITH d AS (DELETE FROM jobs WHERE id = '%s' RETURNING id) INSERT INTO gone(id, "
                "removed, reason) SELECT id, extract(epoch from now()), 'removed by hand (the "
                "test)' FROM d" % i)
    for th, got, i, what in ((tq, queued, qid, "queued (or running elsewhere)"),
                                (t, answer, jid, "running")):
        th.join(310)
        st, doc = got.get("r", (0, {}))
        ok(i and st == 410 and doc.get("id") == i and "removed_at" in doc and
           "while this request waited" in doc.get("detail", "") and
           "by hand" in doc.get("detail", ""),
           "a job removed from the store by hand, %s, while a request waits on it: that request "
           "answered 410 saying so (%d %r)" % (what, st, doc.get("detail", str(doc)[:200])))
    rc, _ = s.stop()
    ok(rc == 0, "it stops cleanly (%d)" % rc)


def fleet_retention(pg):
    """Another instance's retention and a request waiting on this one: a
    study posted with ?wait=1 to A, which is then stopped (SIGSTOP) while B
    (--keep-bytes 1) runs it to its end and applies its retention; A,
    continued, reads the news of the end. By default (--keep-grace 60) B
    kept the study: A answers 201 with its comparison (before, B removed it
    and A's request hung). With --keep-grace 0 on B the study is removed:
    A's request is answered 410 at once, saying it was removed while it
    waited."""
    a = Server("--database", pg.url, "--workers", "1", "--lease", LEASE)
    for k, grace in enumerate((None, "0")):
        b = Server("--database", pg.url, "--workers", "2", "--lease", LEASE, "--keep-bytes", "1",
                   *(("--keep-grace", grace) if grace else ()))
        # runs of 9e5 steps: the study lasts past A's stop
        study = small_study(20 + k, 900)
        study["name"] = "waited-%d-%d" % (os.getpid(), k)
        t, answer = posted_aside(a, API + "/studies?wait=1", study, 120)
        sid = job_named(pg, "kind = 1", study["name"])
        a.proc.send_signal(signal.SIGSTOP)
        at_stop = pg.psql("SELECT state FROM jobs WHERE id = '%s'" % sid)
        # B runs it (A's leases run out) and ends it; its retention runs every 2 s
        deadline, ended = time.time() + 120, None
        while time.time() < deadline:
            state = pg.psql("SELECT state FROM jobs WHERE id = '%s'" % sid)
            if state in ("2", "3", "") and ended is None:
                ended = time.time()
            if state == "" or (ended and time.time() - ended > 5):
                break
            time.sleep(0.1)
        a.proc.send_signal(signal.SIGCONT)
        t.join(130)
        st, doc = answer.get("r", (0, {}))
        if grace is None:
            ok(sid and at_stop == "0" and state == "2" and st == 201 and
               doc.get("status") == "done" and "result" in doc,
               "a study waited for on A, run and ended by B (--keep-bytes 1): B kept it within "
               "--keep-grace, A answers 201 with its comparison (%r %r, %d %s)" % (
                   at_stop, state, st, doc.get("status")))
        else:
            again = a.get(API + "/studies/" + sid)[0]
            ok(sid and at_stop == "0" and state == "" and st == 410 and doc.get("id") == sid and
               "while this request waited" in doc.get("detail", "") and again == 410,
               "with --keep-grace 0, B removed it at once: A's waiting request answered 410, "
               "and a GET from A after it too (%r %r, %d %r, %d)" % (
                   at_stop, state, st, doc.get("detail", str(doc)[:200]), again))
        rc, _ = b.stop()
        ok(rc == 0, "B stops cleanly (%d)" % rc)
    rc, _ = a.stop()
    ok(rc == 0, "A stops cleanly (%d)" % rc)


def worker(pg, srv):
    """cranesim worker joins during a backlog, takes a share, and stops
    once the queue is empty."""
    ids = []
    before = sum(runs(s) for s in srv)
    w = None
    for k in range(40):
        st, _, body = srv[k % 2].post_json(API + "/simulations?async=1", long_spec(30 + 0.01 * k))
        if st == 202:
            ids.append(json.loads(body)["id"])
        if k == 10:  # a backlog is there: the worker joins
            w = subprocess.Popen([CLI, "worker", "--database", pg.url, "-j", "1", "--lease",
                                  LEASE, "--exit-when-idle"], stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, cwd=ROOT)
    out, err = w.communicate(timeout=300)
    w.stderr = err
    ran = int(out.decode().strip() or "0") if w.returncode == 0 else -1
    seen = wait_all(srv, ids)
    ok(w.returncode == 0 and len(seen) == len(ids), "the worker stopped when the queue was empty "
       "(%d, %d of %d ended): %s" % (w.returncode, len(seen), len(ids), w.stderr.decode()[-300:]))
    after = sum(runs(s) for s in srv)
    ok(ran > 0 and ran + (after - before) == len(ids),
       "cranesim worker took a share: it ran %d, the instances %d, of %d" % (ran, after - before,
                                                                           len(ids)))


def progress(pg):
    """A long run posted to instance A and run there: while it runs, a GET
    from instance B (which reads the store) shows it running with a
    progress strictly between 0 and 1 that grows from poll to poll; after
    the end, the same bytes from both. The progress is written throttled
    (at most every 0.25 s), not once per step."""
    flags = ("--database", pg.url, "--workers", "1", "--max-steps", "1e7", "--max-wall", "600")
    a = Server(*flags)
    # 4e6 steps of 1 ms: seconds of work (1e6 under the sanitizers, about 9 times slower)
    spec = short_spec(1000 if SAN else 4000)
    spec["simulation"]["output_dt"] = 1.0
    t0 = time.time()
    st, _, body = a.post_json(API + "/simulations?async=1&fresh=1", spec)
    ok(st == 202, "a long run accepted by A (%d)" % st)
    jid = json.loads(body)["id"]
    deadline = time.time() + 60
    while time.time() < deadline and pg.psql(
            "SELECT owner LIKE '%%:%d:%%' FROM jobs WHERE id = '%s'" % (a.proc.pid, jid)) != "t":
        time.sleep(0.05)
    b = Server(*flags)  # started once A runs it: B only reads it
    seen_a, seen_b, doc, during = [], [], {}, None
    names = ("store_queue_depth", "store_jobs_running", "job_attempts_total", "store_bytes")
    deadline = time.time() + 600
    while time.time() < deadline:
        for srv, seen in ((a, seen_a), (b, seen_b)):
            doc = json.loads(srv.get(API + "/simulations/" + jid)[2])
            seen.append((time.time(), doc["status"], doc["progress"]))
        if doc["status"] in ("done", "failed"):
            break
        if during is None:  # the store's metrics, from either instance, while it runs
            during = [{k: metric(srv, "cranedyn_" + k) for k in names} for srv in (a, b)]
        time.sleep(0.2)
    elapsed = time.time() - t0
    running = [p for _, st, p in seen_b if st == "running"]
    inside = [p for p in running if 0 < p < 1]
    ok(len(set(inside)) >= 2, "B shows the run on A running, its progress strictly between 0 and "
       "1, at %d different values (%d polls while running: %r)" % (len(set(inside)), len(running),
                                                                  running[:12]))
    ok(all(x <= y for x, y in zip(running, running[1:])) and running and running[0] < running[-1],
       "the progress B shows grows from poll to poll (%r ... %r)" % (running[:3], running[-3:]))
    ok(all(st in ("queued", "running", "done") for _, st, _ in seen_b),
       "B never shows another state: %r" % sorted(set(st for _, st, _ in seen_b)))
    # how stale B's figure was: since when A had shown more than it
    lags = [t - min(ta for ta, _, pa in seen_a if pa > p) for t, st, p in seen_b
            if st == "running" and any(pa > p for _, _, pa in seen_a)]
    da, db = (srv.get(API + "/simulations/" + jid)[2] for srv in (a, b))
    ok(da == db and json.loads(da)["status"] == "done" and json.loads(da)["progress"] == 1,
       "after the end: done, the same bytes from A and B")
    after = [{k: metric(srv, "cranedyn_" + k) for k in names} for srv in (a, b)]
    ok(during and all(m["store_queue_depth"] == 0 and m["store_jobs_running"] == 1 for m in during)
       and during[0]["store_bytes"] == during[1]["store_bytes"] > 0,
       "while it runs, the metrics of A and B: none queued, one running, the same store bytes: "
       "%r" % during)
    ok(all(m["store_jobs_running"] == 0 for m in after) and after[0]["store_bytes"] ==
       after[1]["store_bytes"] > during[0]["store_bytes"] and after[0]["job_attempts_total"] == 1
       and after[1]["job_attempts_total"] == 0, "after it: none running, the same store bytes, "
       "grown by its result; the attempt counted by A, which ran it: %r" % after)
    writes = metric(a, "cranedyn_store_progress_writes_total")
    ok(2 <= writes <= elapsed / 0.25 + 2, "A wrote the progress %d times in %.1f s (at most every "
       "0.25 s), not once a step" % (writes, elapsed))
    ok(metric(b, "cranedyn_store_progress_writes_total") == 0, "B, which ran nothing, wrote none")
    print("progress: %d polls of B while running, B behind A by at most %.2f s (median %.2f s), "
          "%d progress writes in %.1f s" % (
              len(running), max(lags) if lags else 0,
              sorted(lags)[len(lags) // 2] if lags else 0, writes, elapsed))
    for srv in (a, b):
        rc, _ = srv.stop()
        ok(rc == 0, "clean stop (%d)" % rc)


def one_port(pg):
    """docker/compose.yaml's fleet behind one port, without Docker: nginx
    with docker/nginx-fleet.conf (its upstream `fleet:8080`, which Docker's
    DNS resolves to every replica, written as the three instances here),
    three instances on one database. Jobs posted through it run, every GET
    through it of each gives the same bytes; one instance kill -9ed: every
    GET through it still answers, the same."""
    conf = open(os.path.join(ROOT, "docker", "nginx-fleet.conf")).read()
    srv = [Server("--database", pg.url, "--workers", "1", "--lease", LEASE) for _ in range(3)]
    port = free_port()
    line = re.search(r"(?m)^(\s*)server fleet:8080( [^;]*);$", conf)
    ok(line and re.search(r"(?m)^\s*listen 8081;$", conf), "the fleet's nginx config: an upstream of "
       "the replicas on port 8080, listening on 8081")
    site = conf.replace(line.group(0), "\n".join("%sserver 127.0.0.1:%d%s;" % (line.group(1), s.port,
                                                                             line.group(2))
                                                for s in srv))
    site = re.sub(r"(?m)^(\s*)listen 8081;$", r"\1listen 127.0.0.1:%d;" % port, site)
    prefix = os.path.join(ROOT, "build", "nginx-fleet-%d" % os.getpid())
    ng = start_nginx(prefix, site, port)
    front = Server.__new__(Server)  # the Server's HTTP helpers, towards nginx
    front.port = port
    ids = []
    for k in range(12):
        st, _, body = front.post_json(API + "/simulations?async=1", short_spec(0.2 + 0.001 * k))
        if st == 202:
            ids.append(json.loads(body)["id"])
    ok(len(ids) == 12, "12 jobs posted through the one port (%d accepted)" % len(ids))
    done = wait_all([front, front, front], ids)
    ok(len(done) == len(ids) and all(len(set(d)) == 1 for d in done.values()),
       "each ended; three GETs of each through the one port: the same bytes (%d of %d)" % (
           len(done), len(ids)))
    srv[0].proc.send_signal(signal.SIGKILL)
    srv[0].stop()
    again = [front.get(API + "/simulations/" + i) for i in ids for _ in range(2)]
    ok(all(a[0] == 200 for a in again) and all(a[2] == done[i][0] for a, i in
                                                zip(again, [i for i in ids for _ in range(2)])),
       "one replica kill -9ed: every GET through the one port still 200 with the same bytes "
       "(%r)" % sorted(set(a[0] for a in again)))
    ng.send_signal(signal.SIGQUIT)
    ng.wait(10)
    shutil.rmtree(prefix, ignore_errors=True)
    for s in srv[1:]:
        rc, _ = s.stop()
        ok(rc == 0, "clean stop (%d)" % rc)


with Cluster("fleet") as pg:
    t0 = time.time()
    alive = fleet(pg)
    t1 = time.time()
    db_restart(pg, alive)
    end_in_outage(pg, alive)
    unreachable(pg, alive)
    t2 = time.time()
    worker(pg, alive)
    stale_worker(pg, alive)
    t3 = time.time()
    study(alive)
    t4 = time.time()
    spread(pg, alive)
    study_wall(pg)
    retention(pg)
    retention_waiters(pg)
    fleet_retention(pg)
    print("fleet %.1f s, database restart %.1f s, worker %.1f s, study %.1f s, spread study"
          " %.1f s" % (t1 - t0, t2 - t1, t3 - t2, t4 - t3, time.time() - t4))
    for s in alive:
        rc, _ = s.stop()
        ok(rc == 0, "clean stop (%d)" % rc)
    progress(pg)
    one_port(pg)
    pg.psql("UPDATE cranedyn_schema SET version = 99")
    r = subprocess.run([os.path.join(ROOT, os.environ.get("CD_SERVER_BIN", "build/crane-server")),
                        "--port", "0", "--database", pg.url], capture_output=True, timeout=60)
    err = r.stderr.decode()
    ok(r.returncode == 1 and "newer" in err and "99" in err, "a newer schema refused: %r" % err)
T.finish()
