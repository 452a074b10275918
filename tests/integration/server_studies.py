"""Studies, natural frequencies and reports over real HTTP: a 3 x 2 study
whose 6 variants equal 6 single runs of the same specs, progress rising to
1, invalid studies with their paths, --max-variants, built-ins, overlay
charts, modes equal to `cranesim modes`, PDF and HTML reports."""
import csv
import io
import json
import os
import re
import shutil
import subprocess
import tempfile
import time

import openapi_check
from server_lib import CLI, OUT, Checks, Server, short_spec

C = Checks()
ok = C.check
OPENAPI = openapi_check.install(C)  # every answer is checked against its schema


def study_3x2(t_end):
    """c_z of every SDE by the load's point, on a short run."""
    return {"name": "3x2", "base": short_spec(t_end),
            "vary": [{"path": "base.sdes[*].z.c", "values": [5e6, 1e6, 5e5], "label": "c_z"},
                     {"path": "loads[0].point", "values": ["P1", "P2"]}]}


def untimed(summary):
    """A summary without its wall-clock figure (engine_ms differs run to run)."""
    return {k: v for k, v in summary.items() if k != "engine_ms"}


def wait_study(srv, loc, seen):
    """Polls a study until it ends (bounded by a deadline, not a count of
    polls); records every progress seen."""
    deadline = time.time() + 300
    while True:
        st, _, b = srv.get(loc)
        doc = json.loads(b)
        seen.append(doc["progress"])
        if doc["status"] in ("done", "failed") or time.time() > deadline:
            return doc
        time.sleep(0.02)


def grid_equals_single_runs(srv):
    """6 variants over HTTP = 6 POST /simulations of their specs, exactly."""
    st, h, b = srv.post_json("/api/v1/studies", study_3x2(0.3))
    ok(st == 202 and "location" in h, "study accepted (%s)" % st)
    doc = json.loads(b)
    ok(doc["runs_total"] == doc["nvariant"] + doc["ntwin"] and doc["nvariant"] == 6,
       "6 variants and their twins (%s + %s)" % (doc.get("nvariant"), doc.get("ntwin")))
    seen = [doc["progress"]]
    doc = wait_study(srv, h["location"], seen)
    ok(doc["status"] == "done", "study done (%s)" % doc["status"])
    ok(seen == sorted(seen) and seen[-1] == 1.0, "progress rises to 1 (%s)" % seen[:3])
    ok(doc["runs_done"] == doc["runs_total"] and doc["runs_failed"] == 0, "every run done, none failed")
    res = doc["result"]
    ok(len(res["variants"]) == 6 and all(v["status"] == "ok" for v in res["variants"]),
       "comparison has 6 ok variants")
    labels = [v["label"] for v in res["variants"]]
    ok(len(set(labels)) == 6, "6 distinct labels %s" % labels)
    ok(all("deviation_from_rigid" in v for v in res["variants"]), "deviation from the rigid twin per variant")
    for k in range(6):
        st, _, b = srv.get("%s/variants/%d" % (h["location"], k))
        var = json.loads(b) if st == 200 else {}
        ok(st == 200 and var.get("label") == labels[k], "variant %d served (%s)" % (k, st))
        if st != 200:
            continue
        st, _, b = srv.post_json("/api/v1/simulations", var["spec"])
        single = json.loads(b)
        ok(st == 201, "single run of variant %d" % k)
        a, v = single["result"], var["result"]
        series = [key for key in a if key not in ("summary", "meta")]
        ok(len(series) >= 6 and all(a[key] == v[key] for key in series),
           "variant %d series %s identical to the single run" % (k, series))
        ok(untimed(a["summary"]) == untimed(res["variants"][k]["result"]["summary"]) == untimed(v["summary"]),
           "variant %d summary in the comparison identical to the single run" % k)
        ok(a["meta"]["spec_hash"] == v["meta"]["spec_hash"] == res["variants"][k]["result"]["meta"]["spec_hash"],
           "variant %d has the single run's spec hash" % k)
    st, _, _ = srv.get("%s/variants/6" % h["location"])
    ok(st == 404, "variant past the end is 404 (%s)" % st)
    for name in ("z", "drives", "supports", "base"):
        st, hh, b = srv.get("%s/images/%s.png" % (h["location"], name))
        ok(st == 200 and b[:8] == b"\x89PNG\r\n\x1a\n", "overlay chart %s (%s)" % (name, st))
    ok(doc["overlay"]["runs"] == 6 and "note" not in doc["overlay"], "6 runs overlaid, no note")
    st, _, _ = srv.get("%s/images/initial.png" % h["location"])
    ok(st == 404, "unknown chart is 404")
    return h["location"].rsplit("/", 1)[1]


def flat(o, prefix=""):
    """The number and boolean leaves of a summary by dotted name."""
    out = {}
    for k, v in o.items():
        key = prefix + ("." if prefix else "") + k
        if isinstance(v, dict):
            out.update(flat(v, key))
        elif isinstance(v, (int, float)):
            out[key] = float(v)
    return out


def study_csv(srv, study_id):
    """result.csv: one row per variant with its parameters and every summary
    figure (units in the header), equal to the comparison's numbers."""
    loc = "/api/v1/studies/%s" % study_id
    st, _, b = srv.get(loc)
    doc = json.loads(b)
    ok(doc["links"].get("csv") == loc + "/result.csv", "the study links its CSV (%s)" % doc["links"].get("csv"))
    st, h, b = srv.get(loc + "/result.csv")
    ok(st == 200 and h.get("content-type", "").startswith("text/csv"), "CSV served (%s %s)" % (st, h.get("content-type")))
    rows = list(csv.reader(io.StringIO(b.decode())))
    head = rows[0]
    variants = doc["result"]["variants"]
    ok(len(rows) == 1 + len(variants) == 7, "a header and one row per variant (%d)" % len(rows))
    ok(head[:5] == ["variant", "label", "status", "base.sdes[*].z.c", "loads[0].point"], "parameter columns %s" % head[:5])
    units = {re.sub(r" \(.*\)$", "", x): re.search(r"\((.*)\)$", x).group(1) for x in head[5:]}
    ok(units.get("drives.boom.peak") == "N m" and units.get("drives.telescope.peak") == "N"
       and units.get("sdes.E1.z.min") == "N" and units.get("max_tilt") == "deg"
       and units.get("drives.boom.t") == "s" and units.get("deviation_from_rigid.P1") == "m"
       and units.get("point_excursion.P1") == "m", "units in the header")
    for k, v in enumerate(variants):
        row = dict(zip(head, rows[k + 1]))
        ok(row["label"] == v["label"] and row["status"] == v["status"], "row %d label and status" % k)
        ok(float(row["base.sdes[*].z.c"]) == v["changes"]["base.sdes[*].z.c"] and row["loads[0].point"] == v["changes"]["loads[0].point"],
           "row %d parameters" % k)
        want = flat(v["result"]["summary"])
        want.update(flat(v["deviation_from_rigid"], "deviation_from_rigid"))
        got = {re.sub(r" \(.*\)$", "", c): float(x) for c, x in row.items() if c not in head[:5] and x != ""}
        ok(got == want, "row %d: every summary figure, to the last bit (%d of %d)" % (k, len(got), len(want)))
    st, _, _ = srv.get("/api/v1/studies/%s/result.csv" % ("0" * 32))
    ok(st == 404, "CSV of an unknown study is 404 (%s)" % st)


def invalid_studies(srv):
    """422 with every path; 400 with line and column; the limit; built-ins."""
    bad = {"base": short_spec(0.3), "vary": [{"path": "base.sdes[*].z.c", "values": [1e6, -5]}]}
    st, h, b = srv.post_json("/api/v1/studies", bad)
    p = json.loads(b)
    ok(st == 422 and h["content-type"] == "application/problem+json", "invalid study is 422 (%s)" % st)
    paths = [e["path"] for e in p.get("errors", [])]
    ok(any(x.startswith("variants[1]") for x in paths), "error paths name the variant: %s" % paths[:4])
    ok(not any(x.startswith("variants[0]") for x in paths), "the good variant has no error")
    st, _, b = srv.post_json("/api/v1/studies", '{"base": "reference",\n "vary": [}')
    p = json.loads(b)
    ok(st == 400 and p.get("line") == 2, "malformed study is 400 with its line (%s %s)" % (st, p.get("line")))
    big = {"base": short_spec(0.3), "vary": [{"path": "loads[0].mass", "range": {"from": 100, "to": 200, "n": 5}}]}
    st, _, b = srv.post_json("/api/v1/studies", big)
    p = json.loads(b)
    ok(st == 422 and "--max-variants 4" in p.get("detail", ""), "over --max-variants is 422 naming it (%s)" % st)
    st, _, b = srv.post_json("/api/v1/studies", {"builtin": "no-such-study"})
    p = json.loads(b)
    ok(st == 422 and "rigid-vs-flexible" in json.dumps(p), "unknown built-in is 422 listing them (%s)" % st)


def builtin_study(srv):
    """The paper's table 3 as a built-in, synchronously with ?wait=1."""
    st, h, b = srv.post_json("/api/v1/studies?builtin=rigid-vs-flexible&wait=1", "")
    doc = json.loads(b)
    ok(st == 201 and doc["status"] == "done" and doc["progress"] == 1.0, "built-in study with wait=1 is 201 (%s)" % st)
    ok(doc["result"]["nvariant"] == doc["nvariant"] >= 2, "built-in has its variants")


def modes(srv, tmp):
    """GET /modes equals `cranesim modes` for the same spec; pictures."""
    spec = short_spec(0.2)
    st, h, b = srv.post_json("/api/v1/simulations", spec)
    sid = json.loads(b)["id"]
    st, _, b = srv.get("/api/v1/simulations/%s/modes" % sid)
    ok(st == 200, "modes answered (%s)" % st)
    doc = json.loads(b)
    path = os.path.join(tmp, "spec.json")
    with open(path, "w") as f:
        json.dump(spec, f)
    out = subprocess.run([CLI, "modes", path], capture_output=True, text=True).stdout
    cli = [float(x) for x in re.findall(r"mode \d+: ([0-9.]+) Hz", out)]
    ok(len(cli) > 0 and len(cli) == len(doc["frequencies_hz"]), "as many modes as the CLI (%d)" % len(cli))
    # the CLI prints 5 decimals: the service's doubles rounded the same way
    ok(["%.5f" % f for f in doc["frequencies_hz"]] == ["%.5f" % f for f in cli],
       "frequencies equal cranesim modes")
    ok(doc["frequencies_hz"] == sorted(doc["frequencies_hz"]), "ascending")
    m0 = doc["modes"][0]
    ok(m0["frequency_hz"] == doc["frequencies_hz"][0] and max(abs(v) for v in m0["shape"].values()) == 1.0,
       "mode shape scaled to a largest entry of 1")
    st, _, b = srv.get(m0["picture"])
    ok(st == 200 and b[:8] == b"\x89PNG\r\n\x1a\n", "mode 1 picture (%s)" % st)
    for bad in ("0", "%d" % (len(cli) + 1), "x"):
        st, _, _ = srv.get("/api/v1/simulations/%s/modes/%s.png" % (sid, bad))
        ok(st == 404, "mode %s is 404 (%s)" % (bad, st))
    st, _, _ = srv.get("/api/v1/simulations/%s/modes" % ("0" * 32))
    ok(st == 404, "modes of an unknown id is 404")
    return sid, json.loads(json.dumps(spec))


def reports(srv, tmp, sid, study_id):
    """PDF that poppler reads with the spec hash; HTML without external URLs."""
    spec = short_spec(0.2)
    st, h, b = srv.post_json("/api/v1/validate", spec)
    hash_hex = json.loads(b)["hash"]
    st, h, b = srv.post_json("/api/v1/reports", spec, timeout=300)
    ok(st == 200 and h.get("content-type") == "application/pdf", "PDF report (%s %s)" % (st, h.get("content-type")))
    ok("attachment" in h.get("content-disposition", "") and ".pdf" in h.get("content-disposition", ""),
       "Content-Disposition names a PDF file")
    pdf = os.path.join(tmp, "r.pdf")
    with open(pdf, "wb") as f:
        f.write(b)
    info = subprocess.run(["pdfinfo", pdf], capture_output=True, text=True)
    ok(info.returncode == 0 and re.search(r"Pages:\s+[1-9]", info.stdout), "pdfinfo accepts it")
    text = subprocess.run(["pdftotext", "-layout", pdf, "-"], capture_output=True, text=True).stdout
    flat = re.sub(r"\s+", "", text)
    ok(hash_hex in flat, "the PDF states the spec hash")
    st, h, b = srv.post_json("/api/v1/reports?format=html", {"simulation": sid}, timeout=300)
    html = b.decode("utf-8", "replace")
    ok(st == 200 and h.get("content-type", "").startswith("text/html"), "HTML report of a stored run (%s)" % st)
    ok("<html" in html.lower() and "data:image/png;base64," in html, "HTML with inline images")
    urls = re.findall(r"""(?:src|href)\s*=\s*["']?\s*(?:https?:)?//""", html, re.I) + \
        re.findall(r"url\(\s*['\"]?(?:https?:)?//", html, re.I)
    ok(not urls, "no external URLs in the HTML (%s)" % urls[:3])
    st, h, b = srv.post_json("/api/v1/reports", {"study_id": study_id}, timeout=300)
    ok(st == 200 and b[:5] == b"%PDF-", "PDF report of a stored study (%s)" % st)
    st, h, b = srv.post_json("/api/v1/reports?format=html", {"study": study_3x2(0.1)}, timeout=300)
    html = b.decode("utf-8", "replace")
    ok(st == 200 and h.get("content-type", "").startswith("text/html") and "c_z=1e+06, point=P2" in html,
       "HTML report of a study in the body, with its variants (%s)" % st)
    st, _, b = srv.post_json("/api/v1/reports", {"study": {"base": short_spec(0.1), "vary": [
        {"path": "loads[0].mass", "values": [-1]}]}})
    ok(st == 422 and any(e["path"].startswith("variants[0]") for e in json.loads(b).get("errors", [])),
       "report of an invalid study is 422 with its paths (%s)" % st)
    st, _, _ = srv.post_json("/api/v1/reports", {"simulation": "f" * 32})
    ok(st == 404, "report of an unknown simulation is 404 (%s)" % st)
    st, _, _ = srv.post_json("/api/v1/reports?format=docx", spec)
    ok(st == 400, "unknown format is 400 (%s)" % st)
    st, _, b = srv.post_json("/api/v1/reports", '{"links": [}')
    ok(st == 400 and "line" in json.loads(b), "malformed report body is 400 with line (%s)" % st)


def queue_full(srv):
    """With the one worker busy and the one queue slot taken, the new routes
    answer 503 with Retry-After instead of waiting."""
    # 600,000 steps: seconds of engine time, so the worker is still busy and
    # the slot still taken when the routes below are asked (a state that
    # lasts, rather than one a fast run could end before the checks)
    long_run = short_spec(600.0)
    long_run["simulation"]["output_dt"] = 1.0
    st1, h1, b1 = srv.post_json("/api/v1/simulations?async=1", long_run)
    # the second once the worker has taken the first (else both wait for the
    # one slot, and the second is refused): a state, however loaded the machine
    deadline = time.time() + 60
    while time.time() < deadline and json.loads(srv.get("/api/v1/health")[2])["queue"]["running"] < 1:
        time.sleep(0.005)
    st2, h2, b2 = srv.post_json("/api/v1/simulations?async=1", long_run)
    ok(st1 == 202 and st2 == 202, "worker busy and queue full (%s %s)" % (st1, st2))
    sid = json.loads(b1)["id"]
    for what, (st, h, _) in (
            ("study", srv.post_json("/api/v1/studies", study_3x2(0.1))),
            ("report", srv.post_json("/api/v1/reports", short_spec(0.1))),
            ("modes", srv.get("/api/v1/simulations/%s/modes" % sid))):
        ok(st == 503 and h.get("retry-after") == "1", "%s with a full queue is 503 + Retry-After (%s)" % (what, st))
    for b in (b1, b2):
        loc = "/api/v1/simulations/" + json.loads(b)["id"]
        deadline = time.time() + 300
        while time.time() < deadline:
            if json.loads(srv.get(loc)[2])["status"] in ("done", "failed"):
                break
            time.sleep(0.05)
    st, _, _ = srv.get("/api/v1/simulations/%s/modes" % sid)
    ok(st == 200, "modes once the queue has room (%s)" % st)


def metrics(srv):
    """The new routes and their jobs are counted."""
    st, _, b = srv.get("/metrics")
    t = b.decode()
    for route in ("studies", "study", "study_image", "study_variant", "modes", "mode_image", "reports"):
        ok('route="%s"' % route in t, "metrics count route %s" % route)
    m = re.search(r'cranedyn_work_total\{kind="study_run"\} (\d+)', t)
    ok(m and int(m.group(1)) >= 6, "study runs counted")
    m = re.search(r'cranedyn_work_total\{kind="report"\} (\d+)', t)
    ok(m and int(m.group(1)) >= 3, "reports counted")


def study_bytes():
    """--max-study-bytes counts the series a study holds, not every run's
    (the runs give theirs up once compared): 110 runs of ~15 KB of series
    each fit in the room of 40; a limit below one run's series refuses
    every run, naming the limit."""
    one = 31 * (1 + 2 * 12 + 3 * 5 + 4 + 3 * 4 + 6) * 8  # 31 samples of the reference crane
    grid = {"name": "10x10", "base": short_spec(0.3),
            "vary": [{"path": "base.sdes[*].z.c", "range": {"from": 5e5, "to": 5e6, "n": 10}},
                     {"path": "loads[0].mass", "range": {"from": 100, "to": 1000, "n": 10}}]}
    for limit, all_run in ((40 * one, True), (one // 2, False)):
        srv = Server("--workers", "2", "--max-study-bytes", str(limit))
        try:
            st, h, b = srv.post_json("/api/v1/studies", grid)
            doc = wait_study(srv, h["location"], []) if st == 202 else {}
            res = doc.get("result", {})
            runs = res.get("variants", []) + res.get("rigid_twins", [])
            limited = [r for r in runs if r.get("status") == "limit"]
            if all_run:
                ok(len(runs) == 110 and not limited and doc.get("runs_failed") == 0,
                   "--max-study-bytes of 40 runs' series: all 110 runs run (%d limited)" % len(limited))
            else:
                ok(len(runs) == 110 and len(limited) == 110
                   and all("--max-study-bytes %d" % limit in r.get("message", "") for r in limited),
                   "--max-study-bytes under one run's series: every run refused naming it (%d)" % len(limited))
        finally:
            srv.stop()


def main():
    tmp = tempfile.mkdtemp(dir=OUT if os.path.isdir(OUT) else None)
    srv = Server("--workers", "2", "--max-variants", "4", "--queue", "64")
    srv_big = Server("--workers", "2")
    srv_one = Server("--workers", "1", "--queue", "1")
    try:
        queue_full(srv_one)
        invalid_studies(srv)
        study_id = grid_equals_single_runs(srv_big)
        study_csv(srv_big, study_id)
        builtin_study(srv_big)
        sid, _ = modes(srv_big, tmp)
        reports(srv_big, tmp, sid, study_id)
        metrics(srv_big)
        study_bytes()
        ok(srv.healthy() and srv_big.healthy(), "servers still healthy")
    finally:
        srv_one.stop()
        rc1, _ = srv.stop()
        rc2, log = srv_big.stop()
        ok(rc1 == 0 and rc2 == 0, "graceful exits (%s, %s)" % (rc1, rc2))
        shutil.rmtree(tmp, ignore_errors=True)
    OPENAPI.summary()
    C.finish()


if __name__ == "__main__":
    main()
