#!/usr/bin/env python3
"""Copy the presets' calibrated [detector] tables into the Rust constants that mirror them
(the C ABI's paper defaults, the core's closed-loop test, xtask's hexa sequence), after
`imuguard calibrate VEHICLE --write`. Tests compare each copy with its table.

    python3 scripts/sync_detector_constants.py          # rewrite, then run cargo fmt
    python3 scripts/sync_detector_constants.py --check  # exit 1 if a copy is stale
"""

from __future__ import annotations

import argparse
import re
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def table(vehicle: str) -> dict:
    return tomllib.loads((ROOT / "python/imuguard/vehicles/presets" / f"{vehicle}.toml").read_text())["detector"]


def arr(xs) -> str:
    return "[" + ", ".join(f"{float(x):.6g}" for x in xs) + "]"


def edits() -> dict:
    p, h = table("paper"), table("hexa")
    hd = lambda t: arr([t["heading_drift_nominal"], t["heading_drift_threshold"]])  # noqa: E731
    num = lambda x: f"{float(x):.6g}"  # noqa: E731
    return {
        "crates/imuguard_capi/src/lib.rs": [
            (r"(const PAPER_NOMINAL: \[f32; IMUGUARD_GROUPS\] = )\[[^\]]*\]", arr(p["nominal"])),
            (r"(const PAPER_THRESHOLD: \[f32; IMUGUARD_GROUPS\] = )\[[^\]]*\]", arr(p["threshold"])),
            (r"(const PAPER_CHATTER_BAND: \[f32; 3\] = )\[[^\]]*\]", arr(p["chatter_band"])),
            (r"(const PAPER_HEADING_DRIFT: \[f32; 2\] = )\[[^\]]*\]", hd(p)),
        ],
        "crates/imuguard_core/tests/guard_loop.rs": [
            (r"(const NOMINAL: \[f32; 5\] = )\[[^\]]*\]", arr(p["nominal"])),
            (r"(const THRESHOLD: \[f32; 5\] = )\[[^\]]*\]", arr(p["threshold"])),
            (r"(chatter_band: )\[[^\]]*\]", arr(p["chatter_band"])),
            (r"(const HEADING_DRIFT: \[f32; 2\] = )\[[^\]]*\]", hd(p)),
            (r"(const INS_GAIN: \[f32; 4\] = )\[[^\]]*\]", arr(p["ins_gain"])),
            (r"(const INS_VAR: f32 = )[0-9.e+-]+", num(p["ins_innovation_var"])),
            (r"(const INS_FIX_DT: f32 = )[0-9.e+-]+", num(p["ins_fix_dt"])),
            (r"(const INS_THRESHOLD: \[f32; 2\] = )\[[^\]]*\]", arr(p["ins_threshold"])),
        ],
        "xtask/src/vectors.rs": [
            (r"(pub const HEXA_NOMINAL: \[f32; 5\] = )\[[^\]]*\]", arr(h["nominal"])),
            (r"(pub const HEXA_THRESHOLD: \[f32; 5\] = )\[[^\]]*\]", arr(h["threshold"])),
            (r"(pub const HEXA_HEADING_DRIFT: \[f32; 2\] = )\[[^\]]*\]", hd(h)),
            (r"(pub const HEXA_CHATTER_BAND: \[f32; 3\] = )\[[^\]]*\]", arr(h["chatter_band"])),
        ],
    }


def values(text: str) -> list:
    return [float(x) for x in re.findall(r"[-+]?[0-9]*\.?[0-9]+(?:e[-+]?[0-9]+)?", text)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="report stale copies, change nothing")
    a = ap.parse_args(argv)
    stale = []
    for rel, subs in edits().items():
        path = ROOT / rel
        text = path.read_text()
        new = text
        for pat, val in subs:
            m = re.search(pat, new, re.S)
            if m is None:
                print(f"{rel}: no match for {pat}", file=sys.stderr)
                return 2
            old = new[m.start():m.end()][len(m.group(1)):]
            if [round(v, 12) for v in values(old)] != [round(v, 12) for v in values(val)]:
                stale.append(f"{rel}: {m.group(1).strip()} {old.split()[0] if old else ''}...")
                new = new[:m.start()] + m.group(1) + val + new[m.end():]
        if new != text and not a.check:
            path.write_text(new)
    for s in stale:
        print(("stale: " if a.check else "updated: ") + s)
    return 1 if (a.check and stale) else 0


if __name__ == "__main__":
    sys.exit(main())
