"""Videos over real HTTP: the manoeuvre as MP4 (H.264, index first) and
WebM (VP9), frame count read from the MP4's sample table, kept and served
again with the same bytes and ETag, progress with async=1 and in the
simulation's status, every bad option reported at once, mode clips, and
the --max-wall limit stopping a video."""
import json
import struct
import time

import openapi_check  # noqa: E402
from server_lib import Checks, Server, short_spec

C = Checks()
ok = C.check
OPENAPI = openapi_check.install(C)  # every answer against server/openapi.json


def boxes(b, start=0, end=None):
    """Top-level MP4 boxes of b[start:end] as (type, payload start, payload end)."""
    end = len(b) if end is None else end
    out, pos = [], start
    while pos + 8 <= end:
        size, kind = struct.unpack(">I4s", b[pos:pos + 8])
        if size < 8:
            break
        out.append((kind.decode("latin1"), pos + 8, pos + size))
        pos += size
    return out


def child(b, parent, kind):
    for k, s, e in boxes(b, parent[1], parent[2]):
        if k == kind:
            return (k, s, e)
    return None


def mp4_samples(b):
    """Video samples (frames) of the first track: moov/trak/mdia/minf/stbl/stsz."""
    top = boxes(b)
    moov = [x for x in top if x[0] == "moov"][0]
    node = child(b, moov, "trak")
    for k in ("mdia", "minf", "stbl", "stsz"):
        node = child(b, node, k)
    # stsz: version/flags (4), sample_size (4), sample_count (4)
    return struct.unpack(">I", b[node[1] + 8:node[1] + 12])[0]


def post_run(srv, t_end):
    st, h, body = srv.post_json("/api/v1/simulations", short_spec(t_end))
    ok(st == 201, "run accepted (%s)" % st)
    return json.loads(body)["id"]


def videos_drawn(srv):
    """Videos the workers drew (the cranedyn_work_total counter)."""
    for line in srv.get("/metrics")[2].decode().splitlines():
        if line.startswith('cranedyn_work_total{kind="video"} '):
            return int(line.split()[1])
    return None


def videos_of_a_run(srv):
    sid = post_run(srv, 2.0)
    base = "/api/v1/simulations/%s" % sid
    st, h, mp4 = srv.get(base + "/animation.mp4", timeout=300)
    ok(st == 200 and h.get("content-type") == "video/mp4", "mp4: %s %s" % (st, h.get("content-type")))
    kinds = [k for k, _, _ in boxes(mp4)]
    ok(kinds[:1] == ["ftyp"] and "moov" in kinds and kinds.index("moov") < kinds.index("mdat"),
       "ftyp first and the index before the data (+faststart): %s" % kinds)
    n = mp4_samples(mp4)
    ok(n == 51, "2 s at 25 fps, both ends: 51 frames (%d)" % n)
    ok(b"avc1" in mp4[:4096] or b"avc1" in mp4, "H.264 sample entry (avc1)")
    etag = h.get("etag")
    drawn = videos_drawn(srv)
    st, h2, again = srv.get(base + "/animation.mp4")
    ok(st == 200 and again == mp4 and h2.get("etag") == etag, "kept: the same bytes and ETag")
    ok(videos_drawn(srv) == drawn, "served again from the kept bytes: no video drawn (%s)" % drawn)
    # byte ranges (what a browser's video element asks for to seek)
    st, h4, part = srv.get(base + "/animation.mp4", headers={"Range": "bytes=0-99"})
    ok(st == 206 and part == mp4[:100] and h4.get("content-range") == "bytes 0-99/%d" % len(mp4)
       and h4.get("accept-ranges") == "bytes", "Range 0-99: 206 (%s %s)" % (st, h4.get("content-range")))
    st, _, tail = srv.get(base + "/animation.mp4", headers={"Range": "bytes=-50"})
    ok(st == 206 and tail == mp4[-50:], "Range -50: the last 50 bytes (%s)" % st)
    st, _, _ = srv.get(base + "/animation.mp4", headers={"Range": "bytes=%d-" % len(mp4)})
    ok(st == 416, "Range beyond the end: 416 (%s)" % st)
    # equal options in another spelling are the same video
    st, h3, same = srv.get(base + "/animation.mp4?fps=25&size=960x720&view=iso&exaggerate=1")
    ok(st == 200 and h3.get("etag") == etag, "defaults spelt out: the same video")
    st, h, webm = srv.get(base + "/animation.webm?size=320x240&fps=10", timeout=300)
    ok(st == 200 and h.get("content-type") == "video/webm" and webm[:4] == b"\x1a\x45\xdf\xa3",
       "webm: EBML header (%s %s)" % (st, h.get("content-type")))
    ok(b"V_VP9" in webm[:4096], "VP9 codec id in the WebM header")
    # async: 202 with progress while it is drawn, then the video
    q = base + "/animation.mp4?size=640x480&exaggerate=50&forces=1&trail=1&async=1"
    st, h, body = srv.get(q)
    seen = []
    for _ in range(3000):
        if st != 202:
            break
        doc = json.loads(body)
        seen.append((doc["frames_done"], doc["frames"]))
        time.sleep(0.05)
        st, h, body = srv.get(q)
    ok(st == 200 and h.get("content-type") == "video/mp4", "async video arrives (%s)" % st)
    ok(all(f == 51 for _, f in seen) and [d for d, _ in seen] == sorted(d for d, _ in seen),
       "progress: frames done rise, of 51 (%s)" % seen[-3:])
    st, _, body = srv.get(base)
    vids = json.loads(body).get("videos", [])
    ok(len(vids) == 3 and all(v["state"] == "done" and v["frames_done"] == v["frames"] for v in vids),
       "status lists the 3 videos, done: %s" % [(v["state"], v["frames"]) for v in vids])
    ok(any("exaggerate=50" in v["url"] and "forces=1" in v["url"] for v in vids), "urls name the options")
    # every bad option at once, with its path
    st, h, body = srv.get(base + "/animation.mp4?fps=0&size=7x7&bogus=1&view=sideways")
    doc = json.loads(body) if body else {}
    paths = sorted(e["path"] for e in doc.get("errors", []))
    ok(st == 400 and paths == ["query.bogus", "query.fps", "query.size", "query.view"],
       "400 with every bad option: %s %s" % (st, paths))
    st, _, _ = srv.get("/api/v1/simulations/%s/animation.mp4" % ("0" * 32))
    ok(st == 404, "unknown id: 404 (%s)" % st)
    # a mode clip
    st, h, clip = srv.get(base + "/modes/1.mp4?size=480x360", timeout=300)
    ok(st == 200 and h.get("content-type") == "video/mp4" and mp4_samples(clip) == 50,
       "mode 1 clip: 2 s at 25 fps, one period (%s, %s frames)" % (st, mp4_samples(clip) if st == 200 else "-"))
    st, _, _ = srv.get(base + "/modes/99.mp4")
    ok(st == 404, "mode 99: 404 (%s)" % st)


def max_wall_stops_a_video():
    srv = Server("--workers", "1", "--max-wall", "0.5")
    try:
        sid = post_run(srv, 0.2)
        # 0.2 s at 60 fps, 20 times slower: 241 frames, far more than 0.5 s of drawing
        st, h, body = srv.get("/api/v1/simulations/%s/animation.mp4?fps=60&speed=0.05&size=1920x1080" % sid,
                              timeout=300)
        doc = json.loads(body) if body else {}
        ok(st == 422 and doc.get("type", "").endswith("limit-exceeded"),
           "--max-wall stops the video: %s %s" % (st, doc.get("detail")))
    finally:
        srv.stop()


srv = Server("--workers", "2")
try:
    videos_of_a_run(srv)
finally:
    rc, err = srv.stop()
    ok(rc == 0, "server exits cleanly (%s)" % rc)
max_wall_stops_a_video()
C.finish()
