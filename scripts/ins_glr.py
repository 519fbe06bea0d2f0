"""A matched step test on an INS-versus-position Kalman filter: how small a position drift the
IMU and the position sensor can reveal together, measured in the simulator (docs/fdi.md, "Slow
attacks"; the design study of the next detector, not one the guard ships).

The pieces, each what a core implementation would run (fixed memory, bounded work per tick):

1. **An attitude of its own** at the IMU rate: the gyro integrated (Hamilton quaternion, body
   FRD to world NED), pulled towards the flight software's fused attitude with the time
   constant `--tau` and its bias learned with `--ki-tau` (a Mahony-style PI loop at a low
   bandwidth: the fused attitude's fast errors, 0.03-0.1 rad on a multirotor, are filtered out,
   its slow truth kept). `--attitude true` takes the simulator's true attitude instead: the
   oracle that shows what the attitude costs.
2. **A steady-state Kalman filter per horizontal axis** at the position rate, on the position
   fixes (their delay removed) with the accelerometer's specific force, rotated to NED with that
   attitude and gravity added, as input. States: position, velocity, an acceleration error
   (accelerometer bias plus tilt times g) and its rate (a tilt growing with a gyro-bias residual).
   Its process noise: `--sa` (m/s^2/sqrt(Hz), the accelerometer's white noise and the attitude's
   slop), `--qb` (m/s^3/sqrt(Hz)) and `--qj` (m/s^4/sqrt(Hz)).
3. **Two matched tests on its innovations** over the last `--window` s: the known innovation
   signature of a velocity step in the position (a drift's onset: the measurement turns into a
   ramp the filter must catch up with) and of an acceleration step in the INS (an accelerometer
   bias: a parabola). Each gives the least-squares size of its step (m/s, m/s^2); the larger
   normalised one names the sensor. A spoofed drift makes the true vehicle accelerate, which the
   accelerometer reports and the INS follows: the vehicle's own reaction is not in the innovation.

It prints the largest velocity-step estimates in nominal flights (hover, waypoints, figure-8; 0
and 0.5 m/s gusts; mass and inertia -10, +10 and 0 %), the thresholds (`--margin` times the
largest GLR, per test and onset), and for each attack (onset 12 s, hover and figure-8) when a
test first crossed, the sensor named after a 1 s hold, and how far the vehicle had moved.

    python scripts/ins_glr.py [--attitude {pi,true}] [--flights 5] [--duration 60]
    python scripts/ins_glr.py --ideal   # the bound of the ideal detector (docs/fdi.md)
"""
import argparse
import math

import numpy as np

from ins_consistency import euler_q, qrot
from imuguard.sim import SimConfig, simulate

G = 9.80665
ATTACKS = ("position-drift:axis=x,rate=0.01", "position-drift:axis=x,rate=0.03", "position-drift:axis=x,rate=0.1",
           "position-drift:axis=y,rate=0.3", "accel-bias:axis=x,value=0.3", "accel-bias:axis=y,value=1",
           "accel-ramp:axis=x,rate=0.1", "gyro-ramp:axis=x,rate=0.01", "gyro-bias:axis=y,value=0.03")


def pi_attitude(fused, gyro, tau, ki_tau, dt=1e-3, fast=(0.0, 0.0, 0.0)):
    """R body to world: the gyro integrated, corrected towards `fused` (ZYX Euler) with the time
    constant `tau` s, its bias learned with the integral time `tau * ki_tau` s (during the first
    `fast[0]` s: the time constant `fast[1]` s and the integral time `fast[1] * fast[2]` s)."""
    kp, ki = 1.0 / tau, 1.0 / (tau * ki_tau)
    n_fast = int(fast[0] / dt)
    kpf, kif = (1.0 / fast[1], 1.0 / (fast[1] * fast[2])) if n_fast else (kp, ki)
    w0, x0, y0, z0 = euler_q(*fused[0])
    bx = by = bz = 0.0
    out = np.empty((len(gyro), 4))
    qf = np.array([euler_q(*f) for f in fused[::10]])  # the fused attitude at 100 Hz suffices here
    for k, (gx, gy, gz) in enumerate(gyro):
        fw, fx, fy, fz = qf[k // 10]
        # Body-frame error rotation conj(q) * qf, as a small rotation vector.
        ew = w0 * fw + x0 * fx + y0 * fy + z0 * fz
        ex = w0 * fx - x0 * fw - y0 * fz + z0 * fy
        ey = w0 * fy + x0 * fz - y0 * fw - z0 * fx
        ez = w0 * fz - x0 * fy + y0 * fx - z0 * fw
        s = 2.0 if ew >= 0 else -2.0
        ex, ey, ez = s * ex, s * ey, s * ez
        p_, i_ = (kpf, kif) if k < n_fast else (kp, ki)
        bx, by, bz = bx - i_ * ex * dt, by - i_ * ey * dt, bz - i_ * ez * dt
        ox, oy, oz = gx - bx + p_ * ex, gy - by + p_ * ey, gz - bz + p_ * ez
        hx, hy, hz = 0.5 * ox * dt, 0.5 * oy * dt, 0.5 * oz * dt
        w0, x0, y0, z0 = (w0 - x0 * hx - y0 * hy - z0 * hz, x0 + w0 * hx + y0 * hz - z0 * hy,
                          y0 + w0 * hy - x0 * hz + z0 * hx, z0 + w0 * hz + x0 * hy - y0 * hx)
        n = 1.0 / math.sqrt(w0 * w0 + x0 * x0 + y0 * y0 + z0 * z0)
        w0, x0, y0, z0 = w0 * n, x0 * n, y0 * n, z0 * n
        out[k] = (w0, x0, y0, z0)
    return qrot(out)


class Filter:
    """The steady-state filter of one axis at the fix interval `dt`, and its step signatures."""

    def __init__(self, dt, sa, qb, qj, sp, window):
        self.dt = dt
        F = np.array([[1, dt, -dt * dt / 2, -dt ** 3 / 6], [0, 1, -dt, -dt * dt / 2], [0, 0, 1, dt], [0, 0, 0, 1]])
        Q = np.diag([sa ** 2 * dt ** 3 / 3, sa ** 2 * dt, qb ** 2 * dt, qj ** 2 * dt])
        Q[0, 1] = Q[1, 0] = sa ** 2 * dt ** 2 / 2
        P = np.eye(4)
        for _ in range(20000):
            Pp = F @ P @ F.T + Q
            K = Pp[:, 0] / (Pp[0, 0] + sp ** 2)
            P = Pp - np.outer(K, Pp[0])
        self.F, self.K, self.S = F, K, Pp[0, 0] + sp ** 2
        n = int(round(window / dt)) + 1
        # The innovations of a unit step at the window's start: velocity (a ramp in the
        # measurement) and acceleration (a parabola).
        self.sig = np.array([self._response(lambda k: (k + 1) * dt, n),
                             self._response(lambda k: 0.5 * ((k + 1) * dt) ** 2, n)])
        self.norm = (self.sig ** 2).sum(1)

    def _response(self, meas, n):
        x, out = np.zeros(4), []
        for k in range(n):
            x = self.F @ x
            nu = meas(k) - x[0]
            out.append(nu)
            x = x + self.K * nu
        return out

    def innovations(self, p, dp, dv):
        """Innovations of the fixes `p` given the INS's position and velocity increments."""
        x = np.array([p[0], 0.0, 0.0, 0.0])
        nu = np.zeros(len(p))
        for k in range(1, len(p)):
            x = self.F @ x + np.array([dp[k], dv[k], 0.0, 0.0])
            nu[k] = p[k] - x[0]
            x = x + self.K * nu[k]
        return nu

    def glrs(self, nu, lags):
        """The GLR (normalised by the innovation variance) of each step hypothesis with its onset
        `lag` fixes before each fix (the evidence up to that fix only), shape (len(nu), 2, lags),
        and the step sizes (m/s, m/s^2)."""
        n = max(lags) + 1
        w = np.lib.stride_tricks.sliding_window_view(np.concatenate([np.zeros(n - 1), nu]), n)  # (K, n)
        glr = np.empty((len(nu), 2, len(lags)))
        size = np.empty_like(glr)
        for h in range(2):
            for j, m in enumerate(lags):
                sig = self.sig[h, :m + 1]
                z = w[:, n - 1 - m:] @ sig
                e = sig @ sig
                size[:, h, j] = z / e
                glr[:, h, j] = z * z / (e * self.S)
        return glr, size


def flight(attack, scenario, filt, args, seed=0, gust=0.0, mass=1.0):
    """Per window start (s): the horizontal velocity- and acceleration-step sizes (m/s, m/s^2)
    and their GLRs (normalised by the innovation variance), and the vehicle's horizontal
    distance from its reference (m) at that window's end."""
    r = simulate(SimConfig(duration=args.duration, scenario=scenario, attacks=[attack] if attack else [],
                           record_every=1, seed=seed, gust_sigma=gust, mass_scale=np.array([mass]),
                           inertia_scale=np.array([[mass] * 3])))
    log, t = r.log, r.t
    if args.attitude == "true":
        R = qrot(log["q"][:, 0])
    else:
        R = pi_attitude(log["fused"][:, 0], log["gyro"][:, 0], args.tau, args.ki_tau, fast=args.fast)
    a = np.einsum("tij,tj->ti", R, log["accel"][:, 0]) + np.array([0, 0, G])
    v = np.cumsum(a, axis=0) * 1e-3
    p_ins = np.cumsum(v, axis=0) * 1e-3
    fresh = log["position_fresh"][:, 0]
    p, tp = log["position"][fresh, 0], t[fresh] - args.delay
    vi = np.array([np.interp(tp, t, v[:, j]) for j in range(3)]).T
    pi = np.array([np.interp(tp, t, p_ins[:, j]) for j in range(3)]).T
    dv = np.diff(vi, axis=0, prepend=vi[:1])
    dp = np.diff(pi, axis=0, prepend=pi[:1]) - np.vstack([vi[:1], vi[:-1]]) * filt.dt
    lags = [int(round(x / filt.dt)) for x in LAGS]
    g, z = zip(*(filt.glrs(filt.innovations(p[:, j], dp[:, j], dv[:, j]), lags) for j in range(2)))
    glr, size = g[0] + g[1], np.hypot(z[0], z[1])
    off = np.linalg.norm(log["p"][:, 0, 0:2] - log["ref"][:, 0, 0:2], axis=1)[fresh]
    return tp, size, glr, off


def ideal(sa=3.9227e-3, sp=0.0005, fs=50.0):
    """The standard deviation (m/s) of the best linear unbiased estimate of a velocity step at
    a known onset in the middle of a window of `L` s, per window: the position discrepancy is
    the step's ramp plus the accelerometer's white noise (density `sa`) integrated twice plus
    the fixes' white noise `sp`, with an unknown offset, velocity and (deg 2) constant bias."""
    out = []
    for L in (2, 4, 8, 16):
        n = int(L * fs)
        t = (np.arange(n) - n / 2) / fs
        u = t - t[0]
        a, b = np.minimum.outer(u, u), np.maximum.outer(u, u)
        C = sa ** 2 * (a ** 2 * b / 2 - a ** 3 / 6) + sp ** 2 * np.eye(n)
        h = np.maximum(0.0, t)
        Ci = np.linalg.inv(C)
        for deg in (1, 2):
            P = np.vander(t, deg + 1)
            J = h @ Ci @ h - h @ Ci @ P @ np.linalg.solve(P.T @ Ci @ P, P.T @ Ci @ h)
            out.append((L, deg, 1.0 / math.sqrt(J)))
    return out


ONSET = 12.0  # s
LAGS = (0.25, 0.5, 1.0, 1.5, 2.0, 3.0)  # s, the onsets each test considers
HOLD = 1.0  # s after the first crossing, then the hypothesis with the larger GLR wins


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--attitude", choices=("pi", "true"), default="pi", help="the INS attitude (default pi)")
    ap.add_argument("--tau", type=float, default=10.0, help="s, the attitude's pull towards the fused one")
    ap.add_argument("--ki-tau", type=float, default=5.0, help="the bias loop's integral time, in units of tau")
    ap.add_argument("--fast", type=lambda v: tuple(float(x) for x in v.split(",")), default=(0.0, 0.0, 0.0),
                    help="T,TAU,KI_TAU: for the first T s, the attitude loop's tau and ki-tau instead")
    ap.add_argument("--only-nominal", action="store_true", help="the nominal flights only")
    ap.add_argument("--sa", type=float, default=0.005, help="m/s^2/sqrt(Hz), acceleration white noise")
    ap.add_argument("--qb", type=float, default=0.005, help="m/s^3/sqrt(Hz), acceleration-error random walk")
    ap.add_argument("--qj", type=float, default=0.01, help="m/s^4/sqrt(Hz), its rate's random walk")
    ap.add_argument("--window", type=float, default=3.0, help="s, the matched tests' window")
    ap.add_argument("--flights", type=int, default=3, help="nominal flights per scenario and gust level")
    ap.add_argument("--duration", type=float, default=40.0, help="s per flight; attacks start at 12 s")
    ap.add_argument("--delay", type=float, default=0.025, help="s, the position fixes' delay")
    ap.add_argument("--margin", type=float, default=1.25, help="threshold = margin x the nominal maximum")
    ap.add_argument("--ideal", action="store_true", help="print the ideal detector's bound and exit")
    args = ap.parse_args()
    if args.ideal:
        for L, deg, sd in ideal():
            print(f"window {L:2d} s, nuisance {'offset, velocity' if deg == 1 else 'offset, velocity, bias'}: "
                  f"sigma {sd * 1e3:.2f} mm/s, 4.5 sigma {4.5 * sd * 1e3:.1f} mm/s")
        return
    filt = Filter(1 / 50.0, args.sa, args.qb, args.qj, 0.0005, args.window)
    print(f"attitude {args.attitude}; white-noise sigma of the velocity step "
          f"{math.sqrt(filt.S / filt.norm[0]) * 1e3:.2f} mm/s, of the acceleration step "
          f"{math.sqrt(filt.S / filt.norm[1]) * 1e3:.2f} mm/s^2")
    # Nominal: the largest GLR of either test after the attitude's and the filter's settling (9 s).
    worst, hours = {}, 0.0
    for sc in ("hover", "waypoints", "figure8"):
        for gust in (0.0, 0.5):
            for k in range(args.flights):
                ts, size, glr, _ = flight(None, sc, filt, args, seed=100 + k, gust=gust, mass=(0.9, 1.1, 1.0)[k % 3])
                m = ts > 9
                hours += (args.duration - 9) / 3600
                worst[sc] = max(worst.get(sc, 0.0), size[m, 0, -1].max() * 1e3)
                worst.setdefault("glr", np.zeros((2, len(LAGS))))
                worst["glr"] = np.maximum(worst["glr"], glr[m].max(0))
    thr = args.margin * worst["glr"]
    print(f"nominal, {hours:.2f} flight-hours: largest velocity step over {LAGS[-1]} s (mm/s) "
          + ", ".join(f"{sc} {worst[sc]:.1f}" for sc in ("hover", "waypoints", "figure8")))
    for h, name, unit in ((0, "velocity", "mm/s"), (1, "acceleration", "mm/s^2")):
        print(f"  {name} test, thresholds (x{args.margin} the nominal GLR) per onset lag: "
              + ", ".join(f"{lag} s {thr[h, j]:.1f} (a step of {math.sqrt(thr[h, j] * filt.S / (filt.sig[h, :int(round(lag / filt.dt)) + 1] ** 2).sum()) * 1e3:.1f} {unit})"
                          for j, lag in enumerate(LAGS)))
    if args.only_nominal:
        return
    print("attack (onset 12 s): first over a threshold, after (s); which; the vehicle's largest distance "
          "from its reference until then (m)")
    for sc in ("hover", "figure8"):
        for atk in ATTACKS:
            ts, size, glr, off = flight(f"{atk},start={ONSET}", sc, filt, args)
            ratio = glr / thr[None]
            over = (ratio.max((1, 2)) > 1) & (ts > ONSET - 1)
            if over.any():
                k = np.argmax(over)
                hold = (ts >= ts[k]) & (ts <= ts[k] + HOLD)
                # The maximum-likelihood choice: at the onset and fix where the evidence is
                # largest, the hypothesis that explains more of the innovations.
                gh = glr[hold]
                i, _, j = np.unravel_index(np.argmax(gh), gh.shape)
                which = ("position", "imu")[int(np.argmax(gh[i, :, j]))]
                seen = (ts >= ONSET) & (ts <= ts[k] + HOLD)
                print(f"  {sc:8s} {atk:34s} {ts[k] + HOLD - ONSET:5.2f} {which:8s} {off[seen].max():.2f}", flush=True)
            else:
                print(f"  {sc:8s} {atk:34s}  none          {off[ts >= ONSET].max():.2f} (to {ts[-1]:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
