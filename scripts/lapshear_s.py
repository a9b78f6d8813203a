#!/usr/bin/env python3
"""The smooth-wall strength factor s from the single-face lap-shear probe (docs/fidelity.md 11).

Input: the JSON of `fraglam interface-probe --lap-shear` (stdout), one file for the bumpy row
(s = 1, Table 2) and one per smooth-wall strength factor s (spec
`"interface":{"tensile_strength_mpa":8 s,"cohesion_mpa":6 s}`), all on the same packing seeds.
Per seed i the work of separation G (`per_area_n_mm[5]`, (W - dSE) / A, N/mm).

s* solves  mean_i G_smooth,i(s*) = mean_i G_bumpy,i  (the smooth mean curve linear between the
measured s). Its uncertainty, three ways (t quantile with n - 1 degrees of freedom, 95 %):
  unpaired: se(s*) = sqrt(se_bumpy^2 + se_smooth(s*)^2) / slope, the two means independent;
  paired:   D_i(s) = G_smooth,i(s) - G_bumpy,i on the same packing seed (the seed's packing
            enters both), se(s*) = sd_i D_i(s*) / sqrt(n) / slope (the delta method);
  inverted: the set of s where the 95 % interval of mean_i D_i(s) contains 0 (Fieller-type:
            no linearisation of the curve), per-seed curves linear between the measured s.
Whether s differs from 1: the paired t test of D_i(1) (the smooth wall as it is against the
bumpy row) and whether the intervals contain 1.

Usage: lapshear_s.py [--first N] BUMPY.json S1=SMOOTH1.json S2=SMOOTH2.json ...
(--first N: only the first N seeds of every file, e.g. to show how the interval narrows.)
"""
import json
import math
import sys

# Two-sided 95 % Student t quantiles, t_{0.975, df}.
T975 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306,
        9: 2.262, 10: 2.228, 11: 2.201, 12: 2.179, 13: 2.160, 14: 2.145, 15: 2.131,
        16: 2.120, 17: 2.110, 18: 2.101, 19: 2.093, 20: 2.086, 21: 2.080, 22: 2.074,
        23: 2.069, 24: 2.064, 25: 2.060, 26: 2.056, 27: 2.052, 28: 2.048, 29: 2.045, 30: 2.042}


def t975(df):
    """The quantile at the nearest whole df below (conservative); 30's beyond the table."""
    return T975[min(30, max(1, int(df)))]


def load(path, face):
    with open(path) as f:
        d = json.load(f)
    return [acc["per_area_n_mm"][5] for acc in d[face]["per_seed"]]


def mean(x):
    return sum(x) / len(x)


def sd(x):
    m = mean(x)
    return math.sqrt(sum((v - m) ** 2 for v in x) / (len(x) - 1))


def interp(ss, ys, s):
    """Linear in s between the measured points (extrapolated from the end segments)."""
    k = 0
    while k < len(ss) - 2 and s > ss[k + 1]:
        k += 1
    w = (s - ss[k]) / (ss[k + 1] - ss[k])
    return ys[k] + w * (ys[k + 1] - ys[k])


def main(argv):
    first = None
    if argv[1] == "--first":
        first, argv = int(argv[2]), argv[:1] + argv[3:]
    gb = load(argv[1], "bumpy")[:first]
    curves = []
    for a in argv[2:]:
        s, path = a.split("=", 1)
        curves.append((float(s), load(path, "smooth")[:first]))
    curves.sort()
    n = len(gb)
    if any(len(g) != n for _, g in curves):
        sys.exit("every file must hold the same seeds")
    t = t975(n - 1)
    ss = [s for s, _ in curves]
    print(f"n = {n} seeds, t_0.975,{n - 1} = {t}")
    mb, sb = mean(gb), sd(gb)
    seb = sb / math.sqrt(n)
    print(f"bumpy G: {' '.join(f'{g:.2f}' for g in gb)}")
    print(f"  mean {mb:.3f} sd {sb:.3f} se {seb:.3f} 95 % [{mb - t * seb:.3f}, {mb + t * seb:.3f}]")
    for s, g in curves:
        d = [x - y for x, y in zip(g, gb)]
        print(f"smooth s={s:.2f}: {' '.join(f'{x:.2f}' for x in g)}  mean {mean(g):.3f} sd {sd(g):.3f}"
              f" se {sd(g) / math.sqrt(n):.3f}; paired D mean {mean(d):+.3f} se {sd(d) / math.sqrt(n):.3f}")
    per_seed = list(zip(*[g for _, g in curves]))  # per seed: G at each s
    mcurve = [mean(g) for _, g in curves]
    # s* on the mean curve (it rises monotonically in every measurement so far; checked here).
    if any(b <= a for a, b in zip(mcurve, mcurve[1:])):
        print("warning: the smooth mean curve is not monotone in s")
    lo, hi = ss[0] - 0.5, ss[-1] + 0.5
    f = lambda s: interp(ss, mcurve, s) - mb
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if f(mid) > 0:
            hi = mid
        else:
            lo = mid
    s_star = 0.5 * (lo + hi)
    h = 1e-4
    slope = (interp(ss, mcurve, s_star + h) - interp(ss, mcurve, s_star - h)) / (2 * h)
    gs = [interp(ss, list(p), s_star) for p in per_seed]
    se_s_curve = sd(gs) / math.sqrt(n)
    d_star = [x - y for x, y in zip(gs, gb)]
    se_unp = math.sqrt(seb ** 2 + se_s_curve ** 2) / slope
    se_pair = sd(d_star) / math.sqrt(n) / slope
    inside = ss[0] <= s_star <= ss[-1]
    print(f"s* = {s_star:.3f} ({'interpolated' if inside else 'EXTRAPOLATED'}),"
          f" slope dG/ds {slope:.2f} N/mm, smooth G(s*) sd {sd(gs):.3f}")
    print(f"  unpaired: se {se_unp:.3f}, 95 % [{s_star - t * se_unp:.3f}, {s_star + t * se_unp:.3f}]")
    print(f"  paired:   se {se_pair:.3f}, 95 % [{s_star - t * se_pair:.3f}, {s_star + t * se_pair:.3f}]"
          f"  (seed correlation of G_bumpy and G_smooth(s*): {corr(gb, gs):+.2f})")
    # Inverted paired interval on a fine grid inside the measured range (no extrapolation).
    acc = []
    k = 0
    while True:
        s = ss[0] + k * 0.001
        if s > ss[-1] + 1e-12:
            break
        d = [interp(ss, list(p), s) - b for p, b in zip(per_seed, gb)]
        m, e = mean(d), sd(d) / math.sqrt(n)
        if abs(m) <= t * e:
            acc.append(s)
        k += 1
    if acc:
        edge = lambda v: " (range edge: open)" if abs(v - ss[0]) < 1e-9 or abs(v - ss[-1]) < 1e-9 else ""
        print(f"  inverted: 95 % [{acc[0]:.3f}{edge(acc[0])}, {acc[-1]:.3f}{edge(acc[-1])}]")
    else:
        print("  inverted: empty inside the measured range")
    if 1.0 in ss:
        g1 = curves[ss.index(1.0)][1]
        d1 = [x - y for x, y in zip(g1, gb)]
        tt = mean(d1) / (sd(d1) / math.sqrt(n))
        print(f"s = 1 against the bumpy row (paired): D mean {mean(d1):+.3f} N/mm, t = {tt:.2f}"
              f" (|t| > {t} rejects s = 1 at 5 %)")
        # Welch (unpaired): the two interfaces' packings are not the same packing, so the
        # seed pairing may carry no information; this is the test if it carries none.
        v1, vb = sd(g1) ** 2 / n, sd(gb) ** 2 / n
        tw = (mean(g1) - mb) / math.sqrt(v1 + vb)
        dfw = (v1 + vb) ** 2 / (v1 ** 2 / (n - 1) + vb ** 2 / (n - 1))
        tq = t975(dfw)
        print(f"s = 1 against the bumpy row (Welch): t = {tw:.2f}, df {dfw:.1f}"
              f" (|t| > {tq} rejects s = 1 at 5 %)")


def corr(x, y):
    mx, my = mean(x), mean(y)
    num = sum((a - mx) * (b - my) for a, b in zip(x, y))
    den = math.sqrt(sum((a - mx) ** 2 for a in x) * sum((b - my) ** 2 for b in y))
    return num / den if den > 0 else float("nan")


if __name__ == "__main__":
    main(sys.argv)
