#!/usr/bin/env python3
"""Sweeps the stiffness c of every support element (x, y and z scaled
together from the reference crane's) over a geometric range and plots, per
stiffness, the largest deviation of the grab from the rigid base (m), the
largest tilt of the base (deg) and the peak boom moment (N m). With
matplotlib installed it writes sweep.png, else sweep.csv (always
sweep.csv with --csv).

    python3 sde_stiffness_sweep.py [--url ...] [--from 0.2] [--to 10] [--n 7] [--out DIR] [--json]
"""
import csv
import os

from _common import client_from_args, emit_json, progress


def options(p):
    p.add_argument("--from", dest="lo", type=float, default=0.2, help="smallest factor on the reference stiffness")
    p.add_argument("--to", dest="hi", type=float, default=10.0, help="largest factor")
    p.add_argument("--n", type=int, default=7, help="number of stiffnesses")
    p.add_argument("--out", default=".", help="folder for sweep.png / sweep.csv")
    p.add_argument("--csv", action="store_true", help="write sweep.csv even when matplotlib is installed")


client, args = client_from_args(__doc__.splitlines()[0], options)
spec = client.example("reference")
# one variant per factor: each element's c is the reference's times the factor
factors = [args.lo * (args.hi / args.lo) ** (i / max(1, args.n - 1)) for i in range(args.n)]
variants = []
for f in factors:
    changes = {}
    for k, sde in enumerate(spec["base"]["sdes"]):
        for axis in "xyz":
            if axis in sde:
                changes["base.sdes[%d].%s.c" % (k, axis)] = sde[axis]["c"] * f
    variants.append({"label": "x%.4g" % f, "set": changes})
study = client.study({"name": "SDE stiffness sweep", "base": spec, "vary": [{"label": "stiffness", "variants": variants}]},
                     progress=None if args.json else progress)
rows = []
for f, v in zip(factors, study.variants):
    s = v["result"]["summary"]
    rows.append({"factor": f, "c_z_N_per_m": spec["base"]["sdes"][0]["z"]["c"] * f,
                 "deviation_max_m": v["deviation_from_rigid"]["max"], "deviation_Pk1_m": v["deviation_from_rigid"]["Pk1"],
                 "max_tilt_deg": s["max_tilt"], "boom_peak_Nm": s["drives"]["boom"]["peak"]})
os.makedirs(args.out, exist_ok=True)
try:
    if args.csv:
        raise ImportError
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(6, 8))
    cz = [r["c_z_N_per_m"] for r in rows]
    for a, key, label in zip(ax, ("deviation_max_m", "max_tilt_deg", "boom_peak_Nm"),
                             ("deviation from rigid, m", "largest tilt, deg", "peak boom moment, N m")):
        a.semilogx(cz, [r[key] for r in rows], "o-")
        a.set_ylabel(label)
        a.grid(True, which="both", alpha=0.3)
    ax[-1].set_xlabel("c_z of each support, N/m (x, y scaled alike)")
    fig.suptitle("Reference crane: support stiffness sweep")
    out = os.path.join(args.out, "sweep.png")
    fig.savefig(out, dpi=100)
except ImportError:
    out = os.path.join(args.out, "sweep.csv")
    with open(out, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
if args.json:
    emit_json({"study_id": study.id, "file": out, "rows": rows})
else:
    print("%10s %12s %14s %10s %14s" % ("factor", "c_z, N/m", "deviation, mm", "tilt, deg", "boom peak, N m"))
    for r in rows:
        print("%10.4g %12.4g %14.2f %10.4f %14.1f" % (r["factor"], r["c_z_N_per_m"], 1000 * r["deviation_max_m"],
                                                      r["max_tilt_deg"], r["boom_peak_Nm"]))
    print("wrote", out)
