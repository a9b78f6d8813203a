#!/usr/bin/env python3
"""Steady TCT force of `fraglam run` result JSONs: the mean of force_n over the curve points in
the second half of the travel (docs/fidelity.md, sections 8.3, 10.4, 11), per file, then mean,
sample sd and the deviation from the paper's ~300 N."""
import json, sys, statistics as st
vals = []
for p in sys.argv[1:]:
    r = json.load(open(p))
    c = r["curve"] if "curve" in r else r["curves"]
    d, f = c["displacement_mm"], c["force_n"]
    half = 0.5 * d[-1]
    seg = [y for x, y in zip(d, f) if x >= half]
    vals.append(st.mean(seg))
    print(f"{p}: {vals[-1]:.1f} N ({len(seg)} points)")
if len(vals) > 1:
    m, s = st.mean(vals), st.stdev(vals)
    print(f"mean {m:.1f} sd {s:.1f} N; vs 300 N {100 * (m / 300 - 1):+.1f} %")
