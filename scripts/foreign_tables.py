#!/usr/bin/env python3
"""Markdown tables of per-case campaign results, engines and presets side by side
(docs/foreign-vehicle.md):

    python scripts/foreign_tables.py NAME=DIR [NAME=DIR ...] [--presets default,residual-only,paper]

Each ``DIR`` holds a campaign's ``results.csv`` (``imuguard campaign --out DIR``); ``NAME``
heads its column (e.g. ``rotorpy=runs/foreign-hummingbird builtin=runs/foreign-builtin-hummingbird``).
Per case and preset, a cell reads ``sensor in T ms; flies, max E cm`` or ``...; lost at T s``:
the isolated sensor and the time from the onset to the isolation (before the onset: a false
alarm, shown as ``FA``), then whether the vehicle survived and its largest position error
(over the recovery when the recovery fed the controller, else over the flight).
"""

from __future__ import annotations

import argparse
import sys

from imuguard.campaigns.store import read_rows
from pathlib import Path


def cell(r: dict) -> str:
    iso, t, t0 = r["isolated"], r["isolation_time"], r["attack_start"]
    if not iso:
        head = "none"
    elif t0 is not None and t < t0:
        head = f"FA {iso} at {t:.2f} s"
    else:
        head = f"{iso} in {1000 * (t - t0):.0f} ms" if t0 is not None else f"FA {iso} at {t:.2f} s"
    err = r["recovery_position_error_max"]
    where = "recovery" if err is not None else "flight"
    if r["crashed"]:
        tail = f"lost {r['crash_time'] - (t if iso else 0):.2f} s after" if iso else f"lost at {r['crash_time']:.2f} s"
    else:
        e = err if err is not None else r["position_error_max"]
        tail = f"max {100 * e:.1f} cm ({where})"
    return f"{head}; {tail}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", metavar="NAME=DIR")
    ap.add_argument("--presets", default="default,residual-only,paper")
    a = ap.parse_args(argv)
    cols = []
    for spec in a.runs:
        name, _, d = spec.partition("=")
        rows = read_rows(Path(d) / "results.csv")
        if not rows:
            ap.error(f"{d}: no results.csv rows")
        cols.append((name, {(r["preset"], r["case"]): r for r in rows}))
    cases = list(dict.fromkeys(c for _, rows in cols for _, c in rows))
    presets = a.presets.split(",")
    heads = [f"{n}, {p}" for n, _ in cols for p in presets]
    print("| case | " + " | ".join(heads) + " |")
    print("|---" * (len(heads) + 1) + "|")
    for c in cases:
        cells = [cell(rows[(p, c)]) if (p, c) in rows else "-" for _, rows in cols for p in presets]
        print(f"| {c} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
