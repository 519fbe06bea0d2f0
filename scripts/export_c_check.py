#!/usr/bin/env python3
"""The C library on a recorded RotorPy flight, with the header `imuguard export-c` writes, tick by
tick against the Python guard (issue 15, item 6). One JSON line; exit 1 on any difference.

    cargo rustc --release -p imuguard_capi --crate-type staticlib   # target/release/libimuguard.a
    python3 scripts/export_c_check.py [--vehicle hummingbird] [--seconds 8]

The flight: RotorPy's vehicle, hovering, the paper's resonance attack from 5 s (so the
comparison covers warm-up, monitoring, the isolation and the recovery). Its guard frames are
recorded (imuguard.rotorpy.engine, record_frames). Then:
- Python: `_core.Guard.run` on those frames, with the vehicle file's default guard;
- C: a small driver (`imuguard_init` with the exported `IMUGUARD_*_PARAMS` / `_CONFIG`, then
  `imuguard_step` per frame) compiled against include/imuguard.h and the static library.
Both must give the same feedback (f32, bit for bit), feedback source, state and isolated sensor.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DRIVER = r"""
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include "vehicle.h"

static uint32_t to_us(double t) {
    double us = round(t * 1e6);
    if (!isfinite(us)) return 0;
    us = fmod(us, 4294967296.0);
    if (us < 0) us += 4294967296.0;
    return (uint32_t)us;
}

int main(int argc, char **argv) {
    if (argc != 4) return 2;
    long rows = atol(argv[1]);
    FILE *in = fopen(argv[2], "rb"), *out = fopen(argv[3], "wb");
    if (!in || !out) return 2;
    ImuguardStorage s;
    if (imuguard_init(&s, &PARAMS, &CONFIG) != IMUGUARD_OK) return 3;
    double f[WIDTH];
    for (long k = 0; k < rows; k++) {
        if (fread(f, sizeof(double), WIDTH, in) != WIDTH) return 4;
        ImuguardFrame fr;
        fr.t_us = to_us(f[T]);
        for (int i = 0; i < 3; i++) {
            fr.gyro[i] = (float)f[GYRO + i];
            fr.accel[i] = (float)f[ACCEL + i];
            fr.attitude[i] = (float)f[ATT + i];
            fr.position[i] = (float)f[POS + i];
        }
        fr.heading = (float)f[HEAD];
        fr.position_time_us = to_us(f[POST]);
        double b = f[FRESHC];
        fr.fresh = (isfinite(b) && b >= 0 && b <= 255) ? (uint8_t)b : 0;
        for (int i = 0; i < 4; i++) fr.u_prev[i] = (float)f[UPREV + i];
        ImuguardOutput o;
        if (imuguard_step(&s, &fr, &o) < 0) return 5;
        float row[9] = {o.feedback.attitude[0], o.feedback.attitude[1], o.feedback.attitude[2],
                        o.feedback.rates[0], o.feedback.rates[1], o.feedback.rates[2],
                        (float)o.source, (float)o.state, (float)o.isolated};
        fwrite(row, sizeof(float), 9, out);
    }
    fclose(in);
    fclose(out);
    return 0;
}
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="hummingbird", choices=("crazyflie", "hummingbird"))
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--lib", default=str(ROOT / "target" / "release" / "libimuguard.a"))
    a = ap.parse_args(argv)
    from imuguard.c_export import c_header, c_tag
    from imuguard.cli.args import vehicle
    from imuguard.guard import GuardConfig, make_guard
    from imuguard.layout import DIAG, FEEDBACK, FRAME
    from imuguard.rotorpy.engine import simulate_rotorpy
    from imuguard.sim import SimConfig
    from imuguard.vehicles import load_preset

    if not Path(a.lib).is_file():
        print(json.dumps({"ok": False, "error": f"{a.lib} missing: cargo rustc --release -p imuguard_capi "
                          "--crate-type staticlib"}))
        return 1
    preset = load_preset(vehicle(a.vehicle))
    guard = GuardConfig.preset("default", preset)
    frames: list = []
    simulate_rotorpy(SimConfig(vehicle=preset, duration=a.seconds, guard=guard, seed=11,
                               attacks=["gyro-resonance:amplitude=3,freq=25,accel=5,start=5"]), record_frames=frames)
    fr = np.ascontiguousarray(np.array(frames, dtype=np.float64))
    diag, fb = make_guard([preset.model_params()], guard, preset.sensors["attitude"]["rate_hz"]).run(fr)
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        tag = "IMUGUARD_" + c_tag(preset)
        (d / "vehicle.h").write_text(
            c_header(preset) + f"\n#define PARAMS {tag}_PARAMS\n#define CONFIG {tag}_CONFIG\n"
            + "".join(f"#define {k} {v}\n" for k, v in (
                ("WIDTH", FRAME.width), ("T", FRAME.t), ("GYRO", FRAME.gyro.start), ("ACCEL", FRAME.accel.start),
                ("ATT", FRAME.attitude.start), ("HEAD", FRAME.heading), ("POS", FRAME.position.start),
                ("POST", FRAME.position_time), ("UPREV", FRAME.u_prev.start), ("FRESHC", FRAME.fresh))))
        (d / "driver.c").write_text(DRIVER)
        exe = d / "driver"
        cc = os.environ.get("CC", "cc")
        subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", f"-I{ROOT / 'include'}", f"-I{d}",
                        str(d / "driver.c"), a.lib, "-lm", "-lpthread", "-ldl", "-o", str(exe)], check=True)
        fr.tofile(d / "frames.bin")
        r = subprocess.run([str(exe), str(len(fr)), str(d / "frames.bin"), str(d / "out.bin")])
        if r.returncode != 0:
            print(json.dumps({"ok": False, "error": f"driver exit {r.returncode}"}))
            return 1
        c = np.fromfile(d / "out.bin", dtype=np.float32).reshape(-1, 9).astype(np.float64)
    py = np.concatenate([fb[:, FEEDBACK.attitude], fb[:, FEEDBACK.rates],
                         diag[:, [DIAG.source, DIAG.state, DIAG.isolated]]], axis=1)
    diff = np.abs(c - py)
    mismatches = int((diff != 0).any(axis=1).sum())
    iso = np.flatnonzero(py[:, 8] == 1)
    out = {"vehicle": a.vehicle, "ticks": int(len(fr)), "max_abs_diff": float(diff.max()),
           "mismatched_ticks": mismatches, "isolated_imu_at_tick": int(iso[0]) + 1 if iso.size else None,
           "ok": mismatches == 0 and iso.size > 0}
    print(json.dumps(out))
    return 0 if out["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
