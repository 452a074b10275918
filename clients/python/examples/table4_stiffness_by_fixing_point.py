#!/usr/bin/env python3
"""The paper's table 4: the deviation of the grab's points from the rigid
base for three vertical support stiffnesses c_z (5e6, 1e6, 5e5 N/m) with
the load fixed at P1 or at P2 (the built-in study
"stiffness-by-fixing-point"; docs/studies.md).

    python3 table4_stiffness_by_fixing_point.py [--url http://127.0.0.1:8080] [--json]
"""
from _common import client_from_args, emit_json, progress

client, args = client_from_args(__doc__.splitlines()[0])
study = client.study("stiffness-by-fixing-point", progress=None if args.json else progress)
rows = []
for v in study.variants:
    rows.append({"label": v["label"], "c_z_N_per_m": v["changes"]["base.sdes[*].z.c"],
                 "load_at": v["changes"]["loads[0].point"], "deviation_from_rigid_m": v["deviation_from_rigid"]})
if args.json:
    emit_json({"study": study.name, "rows": rows})
else:
    print(study.name)
    points = [p for p in rows[0]["deviation_from_rigid_m"] if p != "max"]
    print("%12s %7s " % ("c_z, N/m", "load at") + " ".join("%8s" % p for p in points) + "   (deviation, mm)")
    for r in rows:
        d = r["deviation_from_rigid_m"]
        print("%12.4g %7s " % (r["c_z_N_per_m"], r["load_at"]) + " ".join("%8.2f" % (1000 * d[p]) for p in points))
