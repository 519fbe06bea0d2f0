"""How well the IMU and the position sensor agree on velocity, in the simulator's flights:
the groundwork for a velocity-level consistency test (docs/fdi.md, "Slow attacks"; not a
detector the guard ships).

For each flight the accelerometer's specific force is rotated to NED with the flight
software's fused attitude and heading (ZYX Euler, FRD body), gravity added, and integrated;
the position fixes (their 25 ms delay removed) give velocity by a local linear fit over five
fixes. The statistic is the horizontal norm of the difference of the two velocity changes
over a window `W`. It prints the largest value in nominal flight (two vehicles with mass and
inertia -10 % and +10 %, 0.5 m/s gusts) beside the largest within 2 s after the onset of a
position drift and of an accelerometer bias.

With `--attitude raw`, the guard's own attitude instead (the prototype of the next step, not
shipped): the gyro integrated from the fused attitude at 1 s, its bias learned as the slope of
the fused-minus-integrated attitude over 1-4 s and removed, the integration restarted at 4 s.
Its tilt error then grows only with what the learning left and the bias's random walk, and is
nearly constant over seconds; the statistic becomes the second difference of the velocity
discrepancy over `W` (a constant tilt error makes the discrepancy a ramp, which it removes; a
drift's onset is a step, which it keeps).

    python scripts/ins_consistency.py [--attitude {fused,raw}]
"""
import argparse

import numpy as np

from imuguard.sim import SimConfig, simulate

G = 9.80665


def rot(r, p, y):
    """R body (FRD) to world (NED) of ZYX Euler angles, batched."""
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    R = np.zeros(r.shape + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 0, 2] = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
    R[..., 1, 0], R[..., 1, 1], R[..., 1, 2] = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
    R[..., 2, 0], R[..., 2, 1], R[..., 2, 2] = -sp, cp * sr, cp * cr
    return R


def qmul(a, b):
    """Hamilton product of scalar-first quaternions."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def euler_q(r, p, y):
    """Body-to-NED quaternion (scalar first) of ZYX Euler angles."""
    cr, sr, cp, sp, cy, sy = (np.cos(r / 2), np.sin(r / 2), np.cos(p / 2), np.sin(p / 2), np.cos(y / 2),
                              np.sin(y / 2))
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy])


def integrate(q0, gyro, bias, dt=1e-3):
    """Body-to-NED quaternions from `q0` integrating `gyro - bias` (FRD body rates, rad/s)."""
    out = np.empty((len(gyro), 4))
    q = q0.copy()
    for k, w in enumerate(gyro - bias):
        out[k] = q
        a = np.linalg.norm(w) * dt
        ax = w / np.linalg.norm(w) if a > 0 else w
        q = qmul(q, np.concatenate([[np.cos(a / 2)], np.sin(a / 2) * ax]))
        q /= np.linalg.norm(q)
    return out


def qrot(q):
    """R body to world of scalar-first quaternions, batched."""
    w, x, y, z = q.T
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def raw_attitude(t, fused, gyro, t0=1.0, t1=4.0):
    """R body to world from the gyro alone: the bias learned over [t0, t1] against the fused
    attitude, then integrated from the fused attitude at t1 (before t1: the fused one)."""
    k0, k1 = np.searchsorted(t, t0), np.searchsorted(t, t1)
    q = integrate(euler_q(*fused[k0]), gyro[k0:k1], np.zeros(3))
    # The fused-minus-integrated attitude as a small body-frame rotation vector, its slope.
    qf = np.array([euler_q(*f) for f in fused[k0:k1]])
    conj = q * np.array([1, -1, -1, -1])
    e = np.array([2 * qmul(c, f)[1:] * np.sign(qmul(c, f)[0]) for c, f in zip(conj, qf)])
    tt = t[k0:k1] - t[k0]
    slope = np.array([np.polyfit(tt, e[:, j], 1)[0] for j in range(3)])
    R = rot(fused[:, 0], fused[:, 1], fused[:, 2])
    R[k1:] = qrot(integrate(euler_q(*fused[k1]), gyro[k1:], -slope))
    return R


def discrepancy(attack, scenario, window, seed=0, gust=0.0, mass=1.0, attitude="fused", order=2):
    """The statistic's largest value over 2-20 s (5-20 s with the raw attitude) and within
    2 s after a 5 s onset."""
    r = simulate(SimConfig(duration=20, scenario=scenario, attacks=[attack] if attack else [], record_every=1,
                           seed=seed, gust_sigma=gust, mass_scale=np.array([mass]),
                           inertia_scale=np.array([[mass] * 3])))
    log, t = r.log, r.t
    f = log["fused"][:, 0]
    R = rot(f[:, 0], f[:, 1], f[:, 2]) if attitude == "fused" else raw_attitude(t, f, log["gyro"][:, 0])
    a = np.einsum("tij,tj->ti", R, log["accel"][:, 0]) + np.array([0, 0, G])
    v_ins = np.cumsum(a, axis=0) * 1e-3
    fresh = log["position_fresh"][:, 0]
    p, tp = log["position"][fresh, 0], t[fresh] - 0.025
    n = 5
    vp = np.full((len(p), 3), np.nan)
    tm = np.full(len(p), np.nan)
    for k in range(n, len(p)):
        tt = tp[k - n:k]
        vp[k] = np.polyfit(tt - tt.mean(), p[k - n:k], 1)[0]
        tm[k] = tt.mean()
    ok = np.isfinite(tm)
    vi = np.full((len(p), 3), np.nan)
    vi[ok] = np.array([np.interp(tm[ok], t, v_ins[:, j]) for j in range(3)]).T
    w = int(window * 50)
    if attitude == "fused":
        d = np.linalg.norm(((vp[w:] - vp[:-w]) - (vi[w:] - vi[:-w]))[:, 0:2], axis=1)
        td, start = tm[w:], 2.0
    else:
        x = (vp - vi)[:, 0:2]
        for _ in range(order):
            x = x[w:] - x[:-w]
        d = np.linalg.norm(x, axis=1)
        td, start = tm[order * w:], 5.0
    return np.nanmax(d[td > start]), np.nanmax(d[(td > 5) & (td < 7 + window)])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--attitude", choices=("fused", "raw"), default="fused",
                    help="the attitude the accelerometer is rotated with (default fused)")
    ap.add_argument("--order", type=int, default=2, choices=(2, 3),
                    help="with --attitude raw: the difference's order (3 also removes a tilt error growing linearly)")
    ap.add_argument("--windows", default="0.3,1.0", help="comma-separated windows W, s")
    a = ap.parse_args()
    at = a.attitude
    for window in (float(w) for w in a.windows.split(",")):
        for scenario in ("hover", "figure8"):
            nominal = [discrepancy(None, scenario, window, seed=s, gust=0.5, mass=m, attitude=at, order=a.order)[0]
                       for s, m in ((1, 0.9), (2, 1.1))]
            drift = {v: discrepancy(f"position-drift:axis=x,rate={v},start=5", scenario, window, attitude=at,
                                     order=a.order)[1]
                     for v in (0.03, 0.1, 0.3)}
            bias = {b: discrepancy(f"accel-bias:axis=x,value={b},start=5", scenario, window, attitude=at,
                                    order=a.order)[1]
                    for b in (0.3, 1.0)}
            print(f"W = {window} s, {scenario}: nominal max {max(nominal):.3f} m/s; position drift "
                  + ", ".join(f"{k} m/s: {v:.3f}" for k, v in drift.items()) + "; accelerometer bias "
                  + ", ".join(f"{k} m/s^2: {v:.3f}" for k, v in bias.items()))


if __name__ == "__main__":
    main()
