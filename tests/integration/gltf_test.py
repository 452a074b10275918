"""The animated 3D scene as glTF binary, from the service (GET
/simulations/{id}/scene.glb, plain and exaggerated) and from `cranesim
animate -o scene.glb`, through the Khronos glTF validator: no errors, no
warnings; a node per body and point, one animation."""
import json
import os
import struct
import subprocess

import openapi_check  # noqa: E402
from server_lib import CLI, OUT, ROOT, Checks, Server, short_spec

C = Checks()
ok = C.check
OPENAPI = openapi_check.install(C)  # every answer against server/openapi.json
VALIDATE = os.path.join(ROOT, "tests", "gltf", "validate.mjs")


def glb_json(b):
    """The JSON chunk of a GLB."""
    n = struct.unpack("<I", b[12:16])[0]
    return json.loads(b[20:20 + n])


def validate(path):
    out = subprocess.run(["node", VALIDATE, path], capture_output=True, text=True, timeout=120)
    try:
        return json.loads(out.stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        return {"numErrors": -1, "bad": [out.stderr[-300:]]}


spec = short_spec(2.0)
os.makedirs(OUT, exist_ok=True)
srv = Server("--workers", "2")
try:
    st, _, body = srv.post_json("/api/v1/simulations", spec)
    ok(st == 201, "run accepted (%s)" % st)
    sid = json.loads(body)["id"]
    for q in ("", "?exaggerate=20"):
        st, h, glb = srv.get("/api/v1/simulations/%s/scene.glb%s" % (sid, q))
        ok(st == 200 and h.get("content-type") == "model/gltf-binary" and glb[:4] == b"glTF",
           "scene.glb%s: %s %s" % (q, st, h.get("content-type")))
        path = os.path.join(OUT, "scene%s.glb" % ("-x20" if q else ""))
        with open(path, "wb") as f:
            f.write(glb)
        r = validate(path)
        ok(r["numErrors"] == 0 and r["numWarnings"] == 0, "validator on scene.glb%s: %s" % (q, r))
        # root, ground, base, the chain links, loads, supports, points
        want = 3 + len(spec["links"]) + len(spec["loads"]) + len(spec["base"]["sdes"]) + len(spec["points"])
        doc = glb_json(glb)
        names = [n.get("name") for n in doc["nodes"]]
        ok(len(names) == want and r.get("animations") == 1,
           "nodes %d (want %d), animations %s" % (len(names), want, r.get("animations")))
        ok(all("point " + p["name"] in names for p in spec["points"]) and "base" in names,
           "named nodes of the base and every tracked point")
    st, _, body = srv.get("/api/v1/simulations/%s/scene.glb?fps=3" % sid)
    doc = json.loads(body) if body else {}
    ok(st == 400 and [e["path"] for e in doc.get("errors", [])] == ["query.fps"],
       "scene.glb takes exaggerate only: %s %s" % (st, doc.get("errors")))
finally:
    srv.stop()

spec_path = os.path.join(OUT, "gltf-spec.json")
with open(spec_path, "w") as f:
    json.dump(spec, f)
glb = os.path.join(OUT, "cli-scene.glb")
p = subprocess.run([CLI, "animate", spec_path, "-o", glb, "--exaggerate", "5"], capture_output=True,
                   text=True, timeout=300)
ok(p.returncode == 0 and os.path.exists(glb), "cranesim animate -o scene.glb (%s %s)" % (p.returncode, p.stderr[-200:]))
if os.path.exists(glb):
    r = validate(glb)
    ok(r["numErrors"] == 0 and r["numWarnings"] == 0, "validator on cranesim's glb: %s" % r)
C.finish()
