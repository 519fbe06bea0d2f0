"""The slow-attack grid (docs/fdi.md, "Slow attacks"): per attack family, the worst
displacement of the vehicle before the right sensor is isolated (over the whole 40 s after
the onset when it never is), and every wrong isolation.

    python scripts/slow_attacks.py [--runs 3] [--preset default] [--vehicle paper] [--json]
    python scripts/slow_attacks.py --stealth [--runs 5]

Flies the `slow` suite (python/imuguard/sim/suites/slow.toml: eight families, five or six
magnitudes each, hover and figure-8, 62 s flights, onset at 22 s (after the INS step test settles) as a campaign: truth mass and
inertia within +-10 % of the model, `--runs` seeds per case. The displacement is the largest
distance from the reference between the onset and the isolation. The acceptance is at most
0.5 m per family, and no wrong isolation anywhere on the grid.

With `--stealth`: the `stealth-ramps` suite instead, the white-box attacker sized against
every test (the ramps in their ramped form, `rise=20`), 82 s hover flights, onset at 22 s; per case the size
found and the displacement 10 s and 60 s after the onset (median and largest over the runs),
and how many runs were still detected.
"""
from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict

from imuguard.campaigns import CampaignConfig, run_campaign

LIMIT = 0.5  # m, the bound on the displacement before the right isolation


def table(rows):
    """Per family: worst displacement (m) and where, right / wrong / none counts."""
    fam = defaultdict(lambda: {"worst": 0.0, "at": "", "right": 0, "wrong": [], "none": 0, "runs": 0,
                               "lost_after": 0})
    for r in rows:
        f = fam[r["family"]]
        f["runs"] += 1
        iso = r["isolated"] or "none"
        if iso == r["expect"]:
            f["right"] += 1
        elif iso == "none":
            f["none"] += 1
        else:
            f["wrong"].append(f"{r['case']}#{r['run']}:{iso}@{r['isolation_time'] - r['attack_start']:.2f}s")
        # A wrong isolation hands the vehicle to the wrong fallback: the displacement counts
        # over the rest of the flight then (the isolation did not stop the attack).
        d = r["position_error_max"] if iso not in ("none", r["expect"]) else r["displacement"]
        # Lost before the right isolation (or without one): no bound at all. A vehicle lost
        # after the right isolation is counted apart (the isolation stopped the attack's
        # effect on the guard, not on what the flight software still uses).
        right_first = iso == r["expect"] and (r["crash_time"] is None or r["isolation_time"] <= r["crash_time"])
        if r["crashed"] and not right_first:
            d = float("inf")
        if r["crashed"] and right_first:
            f["lost_after"] += 1
        if d is not None and d > f["worst"]:
            f["worst"], f["at"] = d, f"{r['case']}#{r['run']}"
    return dict(fam)


def magnitudes(rows):
    """Per family and magnitude: right / none / wrong counts, the right isolations' delays after
    the onset (s) and the worst displacement (m, as in `table`)."""
    out = defaultdict(lambda: {"right": 0, "none": 0, "wrong": 0, "delays": [], "worst": 0.0})
    for r in rows:
        m = out[(r["family"], r["magnitude"])]
        iso = r["isolated"] or "none"
        if iso == r["expect"]:
            m["right"] += 1
            m["delays"].append(r["isolation_time"] - r["attack_start"])
        elif iso == "none":
            m["none"] += 1
        else:
            m["wrong"] += 1
        one = table([r])[r["family"]]
        m["worst"] = max(m["worst"], one["worst"])
    return dict(sorted(out.items(), key=lambda kv: (kv[0][0], float(kv[0][1]))))


def stealth(a) -> int:
    res = run_campaign(CampaignConfig(suite="stealth-ramps", runs=a.runs, presets=(a.preset,), vehicle=a.vehicle,
                                      seed=a.seed), progress=sys.stderr.isatty())
    out = {}
    for name, size in res.stealth.items():
        rows = [r for r in res.rows if r["case"] == name]
        d10 = sorted(r["displacement_10s"] for r in rows if r["displacement_10s"] is not None)
        d60 = sorted(r["displacement_60s"] for r in rows if r["displacement_60s"] is not None)
        out[name] = {"magnitude": size.magnitude, "note": size.note, "runs": len(rows),
                     "detected": sum(1 for r in rows if r["first_detection_time"] is not None),
                     "isolated": sorted({r["isolated"] or "none" for r in rows}),
                     "d10_median": d10[len(d10) // 2] if d10 else None, "d10_max": d10[-1] if d10 else None,
                     "d60_median": d60[len(d60) // 2] if d60 else None, "d60_max": d60[-1] if d60 else None}
    if a.json:
        print(json.dumps(out, indent=1))
        return 0
    print("| case | size | detected | displacement 10 s, median (max) | 60 s, median (max) |")
    print("|---|---|---|---|---|")
    for k, v in out.items():
        f = lambda x: "-" if x is None else f"{x:.2f} m"
        print(f"| {k} | {v['magnitude']:g} | {v['detected']}/{v['runs']} | {f(v['d10_median'])} ({f(v['d10_max'])}) | "
              f"{f(v['d60_median'])} ({f(v['d60_max'])}) |" + (f" {v['note']}" if v["note"] else ""))
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--preset", default="default")
    ap.add_argument("--vehicle", default="paper")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--stealth", action="store_true", help="the stealthy attacker's suite")
    a = ap.parse_args(argv)
    if a.stealth:
        return stealth(a)
    res = run_campaign(CampaignConfig(suite="slow", runs=a.runs, presets=(a.preset,), vehicle=a.vehicle,
                                      seed=a.seed), progress=sys.stderr.isatty())
    fam = table(res.rows)
    if a.json:
        print(json.dumps(fam, indent=1, default=str))
    else:
        print("| family | runs | right | none | wrong | worst displacement before the right isolation | at | "
              "lost after the right isolation |")
        print("|---|---|---|---|---|---|---|---|")
        for k, f in fam.items():
            print(f"| {k} | {f['runs']} | {f['right']} | {f['none']} | {len(f['wrong'])} | "
                  f"{f['worst']:.2f} m | {f['at']} | {f['lost_after']} |")
        for k, f in fam.items():
            for w in f["wrong"]:
                print(f"wrong: {w}")
        print()
        print("| family | magnitude | right / none / wrong | right isolation after the onset | worst displacement |")
        print("|---|---|---|---|---|")
        for (fam_name, mag), m in magnitudes(res.rows).items():
            d = m["delays"]
            delay = f"{min(d):.2f}-{max(d):.2f} s" if d else "-"
            print(f"| {fam_name} | {float(mag):g} | {m['right']} / {m['none']} / {m['wrong']} | {delay} | {m['worst']:.2f} m |")
    ok = all(f["worst"] <= LIMIT and not f["wrong"] for f in fam.values())
    print(f"acceptance: {'holds' if ok else 'fails'} (worst <= {LIMIT} m, no wrong isolation)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
