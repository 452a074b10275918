"""The durable store (--data DIR, SQLite): what a server accepted survives
kill -9. 20 asynchronous jobs accepted, kill -9 at once, a restart on the
same folder: all 20 finish, each result equal to `cranesim run` of its
spec; a result, its CSV and a picture, a study and a report made before
the crash are served the same after it. Content addressing (a repeated
spec is answered from the store unless ?fresh=1), retention (410 Gone with
when and why, 404 for an id that never existed), --max-attempts, a
truncated, foreign or newer database refused at start with a clear
message, a long run's progress kept across kill -9, and a full disk: 507 to new jobs, none of the accepted lost."""
import json
import os
import re
import shutil
import signal
import sqlite3
import subprocess
import time

from server_lib import CLI, OUT, ROOT, Checks, Server, metric, short_spec

T = Checks()
ok = T.check
SAN = os.environ.get("CD_SANITIZED") == "1"
API = "/api/v1"


def folder(name):
    d = os.path.join(OUT, "store-%s-%d" % (name, os.getpid()))
    shutil.rmtree(d, ignore_errors=True)
    return d


def wait_done(srv, ids, timeout=240):
    """Polls every id until it has ended; {id: document}."""
    docs, deadline = {}, time.time() + timeout
    while time.time() < deadline and len(docs) < len(ids):
        for i in ids:
            if i in docs:
                continue
            st, _, body = srv.get(API + "/simulations/" + i)
            if st == 200:
                d = json.loads(body)
                if d["status"] in ("done", "failed"):
                    docs[i] = d
        time.sleep(0.1)
    return docs


def physics(result):
    """A result without its measured field (summary.engine_ms: the wall
    time of the run, different on every run) and the name of the build
    (meta.build: the ASan server and the CLI may be built at different
    commits)."""
    r = json.loads(json.dumps(result))
    r.get("summary", {}).pop("engine_ms", None)
    r.get("meta", {}).pop("build", None)
    return r


def cli_result(spec, csv=False):
    """The result of `cranesim run` of spec (parsed JSON), or its CSV
    (bytes, of --csv)."""
    p = os.path.join(OUT, "store-spec-%d.json" % os.getpid())
    o = p + ".out"
    with open(p, "w") as f:
        json.dump(spec, f)
    args = ["-o", "/dev/null", "--csv", o] if csv else ["-o", o]
    subprocess.run([CLI, "run", p] + args, check=True, cwd=ROOT, capture_output=True)
    with open(o, "rb") as f:
        r = f.read() if csv else json.load(f)
    os.unlink(p)
    os.unlink(o)
    return r


def start_fails(data, why):
    """The server refuses to start on data: exit status 1 (not a signal) and
    a message naming the file and the reason."""
    p = subprocess.run([os.path.join(ROOT, os.environ.get("CD_SERVER_BIN", "build/crane-server")),
                        "--port", "0", "--data", data], cwd=ROOT, capture_output=True, timeout=60)
    err = p.stderr.decode()
    ok(p.returncode == 1, "%s: exit status 1, not %d (%s)" % (why, p.returncode, err.strip()))
    ok("cranedyn.db" in err or data in err, "%s: the message names the file: %r" % (why, err.strip()))
    return err


def crash_and_restart():
    d = folder("crash")
    srv = Server("--data", d, "--workers", "2")
    # made before the crash: a finished run, its picture, CSV, a study, a report
    first = short_spec(0.4)
    st, _, body = srv.post_json(API + "/simulations", first)
    ok(st == 201, "sync run 201 (%d)" % st)
    done = json.loads(body)
    sid = done["id"]
    png = srv.get(API + "/simulations/%s/images/final.png" % sid)
    ok(png[0] == 200 and png[2][:4] == b"\x89PNG", "a picture drawn before the crash")
    csv = srv.get(API + "/simulations/%s/result.csv" % sid)
    ok(csv[0] == 200 and csv[2] == cli_result(first, csv=True),
       "the CSV before the crash: cranesim run --csv of its spec")
    rep = srv.post_json(API + "/reports?format=html", {"simulation": sid})
    ok(rep[0] == 200 and b"<html" in rep[2][:400].lower(), "a report before the crash (%d)" % rep[0])
    st, _, body = srv.post_json(API + "/studies?wait=1", {"builtin": "rigid-vs-flexible"},
                                timeout=300)
    ok(st == 201, "a study before the crash (%d)" % st)
    study = json.loads(body) if st == 201 else {}
    chart = srv.get(API + "/studies/%s/images/z.png" % study.get("id", "x"))
    ok(chart[0] == 200, "a study chart before the crash (%d)" % chart[0])
    var1 = srv.get(API + "/studies/%s/variants/1" % study.get("id", "x"))
    ok(var1[0] == 200, "a study's variant document before the crash (%d)" % var1[0])
    # 20 asynchronous jobs, then kill -9 at once
    specs, ids = [], []
    for k in range(20):
        s = short_spec(0.25 + 0.01 * k)
        st, _, body = srv.post_json(API + "/simulations?async=1", s)
        if ok(st == 202, "async job %d accepted (%d)" % (k, st)):
            ids.append(json.loads(body)["id"])
            specs.append(s)
    srv.proc.send_signal(signal.SIGKILL)
    srv.stop()
    srv = Server("--data", d, "--workers", "2")
    docs = wait_done(srv, ids)
    ok(len(docs) == 20, "all 20 accepted jobs ended after the restart (%d)" % len(docs))
    same = 0
    for i, s in zip(ids, specs):
        if i in docs and docs[i]["status"] == "done" and physics(docs[i]["result"]) == physics(cli_result(s)):
            same += 1
    ok(same == 20, "each of the 20 equals cranesim run of its spec (%d of 20)" % same)
    # what was made before the crash, served after it
    st, _, body = srv.get(API + "/simulations/" + sid)
    ok(st == 200 and json.loads(body)["result"] == done["result"], "the run before the crash")
    p2 = srv.get(API + "/simulations/%s/images/final.png" % sid)
    ok(p2[0] == 200 and p2[2] == png[2], "its picture, the same bytes")
    c2 = srv.get(API + "/simulations/%s/result.csv" % sid)
    ok(c2[0] == 200 and c2[2] == csv[2], "its CSV, the same bytes")
    c3 = srv.get(API + "/simulations/%s/result.csv" % ids[0])
    ok(c3[0] == 200 and c3[2] == cli_result(specs[0], csv=True),
       "the CSV of a job run after the restart, made from its stored result: cranesim's")
    r2 = srv.post_json(API + "/reports?format=html", {"simulation": sid})
    ok(r2[0] == 200 and r2[2] == rep[2], "its report, the same bytes")
    p3 = srv.get(API + "/simulations/%s/images/trajectory.png" % sid)
    ok(p3[0] == 200 and p3[2][:4] == b"\x89PNG", "a picture not drawn before: drawn after (%d)" % p3[0])
    if study:
        st, _, body = srv.get(API + "/studies/" + study["id"])
        ok(st == 200 and json.loads(body).get("result") == study["result"],
           "the study before the crash (%d)" % st)
        ch2 = srv.get(API + "/studies/%s/images/z.png" % study["id"])
        ok(ch2[0] == 200 and ch2[2] == chart[2], "its chart, the same bytes (%d)" % ch2[0])
        # made again from the stored comparison: the variant alone, the
        # overlaid runs alone (each run's measured engine_ms aside)
        v2 = srv.get(API + "/studies/%s/variants/1" % study["id"])
        untimed = lambda b: re.sub(rb'"engine_ms":[0-9.eE+-]+', b'"engine_ms":0', b)  # noqa: E731
        ok(v2[0] == 200 and untimed(v2[2]) == untimed(var1[2]),
           "its variant document, made again alone: the same bytes, engine_ms aside (%d)" % v2[0])
        ch3 = srv.get(API + "/studies/%s/images/drives.png" % study["id"])
        ok(ch3[0] == 200 and ch3[2][:4] == b"\x89PNG", "a chart not drawn before: drawn after (%d)" % ch3[0])
    m = srv.get("/metrics")[2].decode()
    ok("cranedyn_store_bytes" in m and "cranedyn_job_attempts_total" in m, "store metrics listed")
    h = json.loads(srv.get(API + "/health")[2])
    ok(h["store"]["backend"] == "sqlite" and h["store"]["reachable"] is True,
       "health names the backend, reachable: %r" % h["store"])
    # content addressing: the same spec answered from the store, unless ?fresh=1
    st, _, body = srv.post_json(API + "/simulations", first)
    ok(st == 201 and json.loads(body)["id"] == sid, "a repeated spec answered from the store")
    st, _, body = srv.post_json(API + "/simulations?fresh=1", first)
    ok(st == 201 and json.loads(body)["id"] != sid and physics(json.loads(body)["result"]) == physics(done["result"]),
       "?fresh=1 runs it again: a new id, the same result")
    st, _, _ = srv.get(API + "/simulations/" + "0" * 32)
    ok(st == 404, "an id that never existed: 404 (%d)" % st)
    rc, log = srv.stop()
    ok(rc == 0, "clean stop (%d)" % rc)
    return d, ids[0]


def max_attempts(d, some_id):
    """A job left running by as many dead processes as --max-attempts
    allows (the rows a crash leaves, written here) fails with a reason."""
    db = sqlite3.connect(os.path.join(d, "cranedyn.db"))
    db.execute("UPDATE jobs SET state = 1, attempts = 2 WHERE id = ?", (some_id,))
    db.execute("DELETE FROM blobs WHERE job = ?", (some_id,))
    db.commit()
    db.close()
    srv = Server("--data", d, "--max-attempts", "2")
    st, _, body = srv.get(API + "/simulations/" + some_id)
    doc = json.loads(body) if st == 200 else {}
    ok(doc.get("status") == "failed" and "2 attempts" in doc.get("failure", {}).get("message", ""),
       "a job whose attempts are used up fails with the reason: %r" % doc.get("failure"))
    ok("cranedyn_jobs_given_up_total 1" in srv.get("/metrics")[2].decode(), "counted as given up")
    srv.stop()


def progress_restart():
    """A long run's progress is written to the store each 5 % (not once a
    step): killed -9 in the middle, the restarted server shows it queued
    again (or running) with at least the progress the store had, then
    runs it to the end."""
    d = folder("progress")
    flags = ("--data", d, "--workers", "1", "--max-steps", "1e7", "--max-wall", "600")
    srv = Server(*flags)
    # 4e6 steps of 1 ms: seconds of work (1e6 under the sanitizers, about 9 times slower)
    spec = short_spec(1000 if SAN else 4000)
    spec["simulation"]["output_dt"] = 1.0
    st, _, body = srv.post_json(API + "/simulations?async=1", spec)
    ok(st == 202, "a long run accepted (%d)" % st)
    jid = json.loads(body)["id"]
    db = sqlite3.connect(os.path.join(d, "cranedyn.db"))
    stored, deadline = 0.0, time.time() + 300
    while time.time() < deadline and not stored > 0.1:
        row = db.execute("SELECT state, progress FROM jobs WHERE id = ?", (jid,)).fetchone()
        stored = row[1] if row and row[0] == 1 else 0.0
        time.sleep(0.05)
    # the writes before the progress: the bound below holds however far the
    # run gets between the two requests (counted just after the write the
    # file shows: waited for)
    writes, deadline = 0, time.time() + 30
    while writes < 1 and time.time() < deadline:
        writes = metric(srv, "cranedyn_store_progress_writes_total")
        time.sleep(0.01)
    seen = json.loads(srv.get(API + "/simulations/" + jid)[2])
    m = {k: metric(srv, "cranedyn_" + k) for k in ("store_queue_depth", "store_jobs_running",
                                                    "job_attempts_total", "store_bytes")}
    ok(m["store_queue_depth"] == 0 and m["store_jobs_running"] == 1 and
       m["job_attempts_total"] == 1 and m["store_bytes"] >= len(json.dumps(spec)),
       "its metrics: none queued, one running, one attempt, the spec's bytes kept: %r" % m)
    # (the API prints numbers with 15 significant digits)
    ok(seen["status"] == "running" and float("%.15g" % stored) <= seen["progress"] < 1,
       "running: the store has its progress (%.3f; the server shows %.3f)" % (stored,
                                                                             seen["progress"]))
    ok(1 <= writes <= seen["progress"] / 0.05 + 1,
       "written once each 5 %% at most (%d writes at %.3f), not once a step" % (writes,
                                                                               seen["progress"]))
    srv.proc.send_signal(signal.SIGKILL)
    srv.stop()
    stored = db.execute("SELECT progress FROM jobs WHERE id = ?", (jid,)).fetchone()[0]
    db.close()
    srv = Server(*flags)
    doc = json.loads(srv.get(API + "/simulations/" + jid)[2])
    ok(doc["status"] in ("queued", "running") and doc["progress"] >= float("%.15g" % stored) > 0,
       "after kill -9 and a restart: %s again, at progress %r (the store had %r)" % (
           doc["status"], doc["progress"], stored))
    ok(metric(srv, "cranedyn_lease_expiries_total") == 1,
       "the restart counted the job it found running as a lease expiry")
    docs = wait_done(srv, [jid], timeout=600)
    ok(docs.get(jid, {}).get("status") == "done" and docs[jid]["progress"] == 1,
       "then run to the end (%r)" % docs.get(jid, {}).get("status"))
    after = {k: metric(srv, "cranedyn_" + k) for k in ("store_queue_depth", "store_jobs_running",
                                                        "job_attempts_total", "store_bytes")}
    ok(after["store_queue_depth"] == 0 and after["store_jobs_running"] == 0 and
       after["job_attempts_total"] == 1 and after["store_bytes"] > m["store_bytes"],
       "after it: none queued or running, its second attempt counted, its result's bytes "
       "kept: %r" % after)
    rc, _ = srv.stop()
    ok(rc == 0, "clean stop (%d)" % rc)


def retention():
    d = folder("keep")
    srv = Server("--data", d, "--keep-bytes", "200000", "--keep-grace", "1")
    ids = []
    for k in range(4):
        st, _, body = srv.post_json(API + "/simulations", short_spec(0.3 + 0.05 * k))
        ids.append(json.loads(body)["id"])
    deadline, st = time.time() + 60, 200
    while time.time() < deadline and st != 410:
        st, _, body = srv.get(API + "/simulations/" + ids[0])
        time.sleep(0.2)
    doc = json.loads(body)
    ok(st == 410 and "removed_at" in doc and "--keep-bytes" in doc.get("detail", ""),
       "the oldest result removed by --keep-bytes answers 410 with when and why: %d %r" % (st, doc))
    st, _, _ = srv.get(API + "/simulations/" + ids[-1])
    ok(st == 200, "the newest is kept (%d)" % st)
    srv.stop()


def retention_grace():
    """--keep-bytes 1 (every finished result is over it): each simulation
    posted with ?wait=1 is answered 201 with its result, and GETs of it
    for the next 5 s (past two rounds of retention, every 2 s) still find
    it: a job that ended less than --keep-grace (60 s by default) ago is
    never removed."""
    srv = Server("--data", folder("grace"), "--keep-bytes", "1")
    got = []
    for k in range(3):
        st, _, body = srv.post_json(API + "/simulations?wait=1", short_spec(0.31 + 0.01 * k))
        doc = json.loads(body)
        got.append((st, doc.get("status"), "result" in doc))
    seen, until = set(), time.time() + 5
    while time.time() < until:
        seen.add(srv.get(API + "/simulations/" + doc["id"])[0])
        time.sleep(0.2)
    ok(got == [(201, "done", True)] * 3 and seen == {200},
       "--keep-bytes 1: each simulation posted with ?wait=1 answered 201 with its result, and "
       "found by every GET for 5 s after (%r, %r)" % (got, seen))
    rc, _ = srv.stop()
    ok(rc == 0, "clean stop (%d)" % rc)


def refused_files():
    d = folder("foreign")
    os.makedirs(d)
    with open(os.path.join(d, "cranedyn.db"), "wb") as f:
        f.write(b"these are not the bytes of a database\n" * 200)
    start_fails(d, "a foreign file")
    # a cranedyn database cut short
    d = folder("trunc")
    srv = Server("--data", d)
    for k in range(3):
        srv.post_json(API + "/simulations", short_spec(0.3 + 0.05 * k))
    srv.stop()
    p = os.path.join(d, "cranedyn.db")
    size = os.path.getsize(p)
    with open(p, "r+b") as f:
        f.truncate(size // 2)
    err = start_fails(d, "a truncated database")
    ok("damaged" in err or "foreign" in err, "says it is damaged: %r" % err.strip())
    # another application's SQLite database
    d = folder("other")
    os.makedirs(d)
    db = sqlite3.connect(os.path.join(d, "cranedyn.db"))
    db.execute("CREATE TABLE t(x)")
    db.commit()
    db.close()
    err = start_fails(d, "another application's database")
    ok("another application" in err, "says whose: %r" % err.strip())
    # one server a folder
    d = folder("busy")
    first = Server("--data", d)
    err = start_fails(d, "a folder in use")
    ok("in use by another crane-server (pid %d)" % first.proc.pid in err, "says by whom: %r" % err)
    first.stop()
    # a newer schema
    d = folder("newer")
    Server("--data", d).stop()
    db = sqlite3.connect(os.path.join(d, "cranedyn.db"))
    db.execute("PRAGMA user_version = 99")
    db.commit()
    db.close()
    err = start_fails(d, "a newer schema")
    ok("newer" in err and "99" in err, "says it is newer: %r" % err.strip())


def full_disk():
    """A 4 MiB tmpfs (or, where mounting is not allowed, a file size limit):
    new jobs get 507 once it is full; every accepted job still ends, and a
    restart on the same folder (with room again) serves all of them."""
    d = folder("full")
    os.makedirs(d)
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", d],
                             capture_output=True).returncode == 0
    wrap = () if mounted else ("prlimit", "--fsize=4194304", "--")
    try:
        srv = Server("--data", d, "--workers", "2", wrap=wrap)
        accepted, refused, other = [], 0, 0
        for k in range(200):
            st, _, body = srv.post_json(API + "/simulations?async=1", short_spec(0.2 + 0.002 * k))
            if st == 202:
                accepted.append(json.loads(body)["id"])
            elif st in (507, 503):
                refused += 1
                if refused >= 5:
                    break
            else:
                other += 1
        ok(refused >= 5 and other == 0, "a full disk: 507/503 to new jobs (%d refused, %d other, %d "
           "accepted, %s)" % (refused, other, len(accepted), "tmpfs" if mounted else "prlimit"))
        docs = wait_done(srv, accepted)
        ok(len(docs) == len(accepted) and all(x["status"] == "done" for x in docs.values()),
           "every accepted job ends on the full disk (%d of %d)" % (len(docs), len(accepted)))
        rc, _ = srv.stop()
        ok(rc == 0, "clean stop on a full disk (%d)" % rc)
        if mounted:
            subprocess.run(["mount", "-o", "remount,size=64m", d], check=True)
        srv = Server("--data", d, "--workers", "2")
        docs = wait_done(srv, accepted)
        ok(len(docs) == len(accepted) and all(x["status"] == "done" for x in docs.values()),
           "none of the accepted lost after a restart with room (%d of %d)" % (len(docs),
                                                                              len(accepted)))
        srv.stop()
    finally:
        if mounted:
            subprocess.run(["umount", d])


d, some = crash_and_restart()
max_attempts(d, some)
progress_restart()
retention()
retention_grace()
refused_files()
full_disk()
T.finish()
