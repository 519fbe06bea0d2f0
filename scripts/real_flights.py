#!/usr/bin/env python3
"""The guard on every shared real flight: judged share, isolations, attitude-recovery error,
and attacks injected at random judged times (issue 16's acceptance table, docs/logs.md).

    python scripts/real_flights.py [--data ../shared/data] [--n 20] [--seed 16] [--json OUT.json]
        [--only SUBSTRING]

For each log under ``--data`` (.ulg, .bin, .log, and the Phantom 4 CSVs): ``imuguard replay``
self-calibrated (the first half of its nominal stretch calibrates, the rest is judged), and,
for vehicles with several flights (the same autopilot board: ArduPilot's boot message with
the board serial), calibrated on the vehicle's other flights (``imuguard calibrate
--from-logs``, leave one out) and judged whole; then
``--n`` injections of each of ``imuguard.logs.injections.DEFAULT_ATTACKS`` (a 3 rad/s, 7 Hz
gyro resonance expected "imu"; a 5 m position jump expected "position") at random judged
times, each judged correct when the first isolation names the right sensor within 1 s.
Takes 1-3 s per replay (about 2 min per judged flight at --n 20 on one core).
Exit status 1 when a flight isolates a sensor with nothing injected.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from imuguard.logs import read_log
from imuguard.logs.injections import DEFAULT_ATTACKS, inject_at_random
from imuguard.logs.replay import ReplayConfig

SUFFIXES = (".ulg", ".bin", ".log")
CSV_NAMES = ("GT.csv",)


def logs_under(root: Path, only: str | None):
    files = [p for p in sorted(root.rglob("*")) if p.suffix.lower() in SUFFIXES or p.name in CSV_NAMES]
    return [p for p in files if only is None or only in str(p)]


def one(path: Path, n: int, seed: int, cfg: ReplayConfig = ReplayConfig()) -> dict:
    return inject_at_random(read_log(path), cfg, DEFAULT_ATTACKS, n=n, seed=seed)


def fleets(paths):
    """Logs of the same vehicle (the same board serial), groups of two or more."""
    groups = {}
    for p in paths:
        if p.suffix.lower() in (".bin", ".log"):
            board = read_log(p).meta.get("board")
            if board:
                groups.setdefault(board, []).append(p)
    return [g for g in groups.values() if len(g) > 1]


def leave_one_out(group, n: int, seed: int, tmp: Path) -> dict:
    """Each flight of ``group`` judged with a vehicle file calibrated on the others."""
    from imuguard.logs.fleet import calibrate_from_logs, write_vehicle

    out = {}
    for p in group:
        others = [read_log(q) for q in group if q != p]
        params, det, _ = calibrate_from_logs(others)
        vf = write_vehicle(tmp / f"{p.stem}-fleet.toml", "f450", params, det)
        out[str(p)] = one(p, n, seed, ReplayConfig(vehicle=vf))
    return out


def row(root: Path, r: dict) -> str:
    c = r["clean"]
    rel = str(Path(r["log"]).relative_to(root))
    att = c["attitude_held_out_deg"]
    att_s = f"{att[0]:.2f} / {att[1]:.2f}" if att and att[0] is not None else "-"
    cells = [f"`{rel}`", f"{c['judged_s']:.1f} s ({100 * c['judged_fraction']:.0f} %)",
             str(c["isolated"] or "none") if not c["skipped"] else f"not judged: {c['skipped']}", att_s]
    for template, _ in DEFAULT_ATTACKS:
        rate = r["rates"][template]
        if not rate["n"]:
            cells.append("-")
            continue
        delays = sorted(x["delay_s"] for x in r["injections"]
                        if x["spec"].startswith(template.split(":")[0] + ":") and x["outcome"] == "correct")
        med = f", median {1000 * delays[len(delays) // 2]:.0f} ms" if delays else ""
        cells.append(f"{rate['correct'] * rate['n']:.0f}/{rate['n']}{med}"
                     + "".join(f", {k} {rate[k] * rate['n']:.0f}" for k in ("earlier", "wrong", "missed") if rate[k]))
    return "| " + " | ".join(cells) + " |"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(Path(__file__).resolve().parents[1].parent / "shared" / "data"),
                    help="folder of real flight logs (default ../shared/data)")
    ap.add_argument("--n", type=int, default=20, help="injections of each attack per flight (default 20)")
    ap.add_argument("--seed", type=int, default=16, help="seed of the injection times (default 16)")
    ap.add_argument("--only", help="only logs whose path contains this")
    ap.add_argument("--json", metavar="OUT.json", help="write every result here")
    args = ap.parse_args(argv)
    root = Path(args.data)
    if not root.is_dir():
        ap.error(f"--data {root}: no such folder")
    files = logs_under(root, args.only)
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        tqdm = None
    results = []
    it = tqdm(files, desc="flights, self-calibrated", file=sys.stderr) if tqdm else files
    for p in it:
        results.append(one(p, args.n, args.seed))
    import tempfile

    fleet = {}
    with tempfile.TemporaryDirectory() as tmp:
        for group in fleets(files):
            fleet.update(leave_one_out(group, args.n, args.seed, Path(tmp)))
    head = ["log", "judged", "isolation, nothing injected", "attitude RMS roll / pitch, held out (deg)"] + \
        [f"`{t.split(':')[0]}` -> {e} within 1 s" for t, e in DEFAULT_ATTACKS]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in results:
        print(row(root, r))
    if fleet:
        print("\nCalibrated on the vehicle's other flights (leave one out), judged whole:\n")
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for r in fleet.values():
            print(row(root, r))
    if args.json:
        Path(args.json).write_text(json.dumps({"self": results, "fleet": list(fleet.values())}, indent=1, default=float))
    return 1 if any(r["clean"]["isolated"] for r in results + list(fleet.values())) else 0


if __name__ == "__main__":
    sys.exit(main())
