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

    python scripts/ins_consistency.py
"""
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


def discrepancy(attack, scenario, window, seed=0, gust=0.0, mass=1.0):
    """The statistic's largest value over 2-20 s and within 2 s after a 5 s onset."""
    r = simulate(SimConfig(duration=20, scenario=scenario, attacks=[attack] if attack else [], record_every=1,
                           seed=seed, gust_sigma=gust, mass_scale=np.array([mass]),
                           inertia_scale=np.array([[mass] * 3])))
    log, t = r.log, r.t
    f = log["fused"][:, 0]
    a = np.einsum("tij,tj->ti", rot(f[:, 0], f[:, 1], f[:, 2]), log["accel"][:, 0]) + np.array([0, 0, G])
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
    d = np.linalg.norm(((vp[w:] - vp[:-w]) - (vi[w:] - vi[:-w]))[:, 0:2], axis=1)
    td = tm[w:]
    return np.nanmax(d[td > 2]), np.nanmax(d[(td > 5) & (td < 7)])


def main() -> None:
    for window in (0.3, 1.0):
        for scenario in ("hover", "figure8"):
            nominal = [discrepancy(None, scenario, window, seed=s, gust=0.5, mass=m)[0] for s, m in ((1, 0.9), (2, 1.1))]
            drift = {v: discrepancy(f"position-drift:axis=x,rate={v},start=5", scenario, window)[1]
                     for v in (0.03, 0.1, 0.3)}
            bias = {b: discrepancy(f"accel-bias:axis=x,value={b},start=5", scenario, window)[1] for b in (0.3, 1.0)}
            print(f"W = {window} s, {scenario}: nominal max {max(nominal):.3f} m/s; position drift "
                  + ", ".join(f"{k} m/s: {v:.3f}" for k, v in drift.items()) + "; accelerometer bias "
                  + ", ".join(f"{k} m/s^2: {v:.3f}" for k, v in bias.items()))


if __name__ == "__main__":
    main()
