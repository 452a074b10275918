#!/usr/bin/env python3
"""The paper's table 3: how far each tracked point of the reference crane
moves from where it would be on a rigid base, over the whole manoeuvre
(the built-in study "rigid-vs-flexible"; docs/studies.md).

    python3 table3_rigid_vs_flexible.py [--url http://127.0.0.1:8080] [--json]
"""
from _common import client_from_args, emit_json, progress

client, args = client_from_args(__doc__.splitlines()[0])
study = client.study("rigid-vs-flexible", progress=None if args.json else progress)
dev = study.deviations()["flexible"]  # m, per point, and "max"
if args.json:
    emit_json({"study": study.name, "deviation_from_rigid_m": dev})
else:
    print(study.name)
    print("%-6s %14s" % ("point", "deviation, mm"))
    for point, m in dev.items():
        if point != "max":
            print("%-6s %14.2f" % (point, 1000 * m))
    print("%-6s %14.2f" % ("max", 1000 * dev["max"]))
