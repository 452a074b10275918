"""Writes tests/engine/chain-N.json: a chain of N links (revolute with
quarter-turn DH angles, every 16th prismatic, every 8th free on a spring,
the others driven by slow cycloidal profiles) on the reference crane's
flexible base; a chain of more than 64 links keeps the 64-link chain's
total mass (lighter links), so that its springs still hold it. Usage:
python3 tests/engine/make_chain.py N..."""
import json, sys

ref = json.load(open("data/paper-crane.json"))
for n in map(int, sys.argv[1:]):
    links = []
    k = min(1.0, 64 / n)  # mass scale
    for i in range(n):
        prism = i % 16 == 9
        L = {"name": f"L{i + 1}", "joint": "prismatic" if prism else "revolute",
             "dh": {"a": 0.0 if i == 0 else 0.12, "alpha": [0, 90, 0, -90][i % 4],
                    "d": 0.1 if prism else 0.05, "theta": 0},
             "mass": 12.0 * k, "com": [0.06, 0, 0],
             "inertia": [0.02 * k, 0.03 * k, 0.03 * k, 0, 0, 0]}
        if i % 8 == 7:
            L["initial"] = {"q": 0, "qd": 0}
            L["spring"] = {"c": 800.0, "b": 4.0, "q0": 0}
        elif prism:
            L["drive"] = {"profile": "cycloidal", "from": 0.0, "to": 0.02, "t0": 0.1, "t1": 1.9}
        else:
            frm = 3.0 * (i % 3 - 1)
            L["drive"] = {"profile": "cycloidal", "from": frm, "to": frm + 2.0,
                          "t0": 0.1 + 0.002 * i, "t1": 1.8 + 0.002 * i}
        links.append(L)
    spec = {"name": f"chain of {n} links on the reference crane's base", "gravity": 9.81,
            "base": ref["base"], "links": links,
            "points": [{"name": "tip", "link": f"L{n}", "at": [0.12, 0, 0]},
                       {"name": "mid", "link": f"L{n // 2}", "at": [0.06, 0, 0]}],
            "simulation": {"t_end": 2.0, "dt": 0.001, "output_dt": 0.01,
                           "initial_state": "equilibrium"}}
    with open(f"tests/engine/chain-{n}.json", "w") as f:
        json.dump(spec, f, indent=1)
