"""``imuguard demo``: the core on a real (simulated) flight, in a few seconds.

A 125 g quadrotor flies a closed-loop attitude manoeuvre (truth from :mod:`imuguard._flight`).
Sensors at the paper's Table I rates with noise feed the SVSF; at ``attack_start`` a gyro
resonance (a sinusoid on the pitch-rate gyro, as in Son et al. 2015) corrupts what the
estimator sees. The demo reports what the core measures: the residual and the chattering of
q rising, and roll/pitch rebuilt from the 50 Hz positions and the heading alone.

The flight generator's controller uses the true state, so the attack corrupts only the
estimator's view here; closed-loop attacks are the simulator's business (``imuguard.sim``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Optional

import numpy as np

from .._flight import closed_loop
from ..estimator import MASK, Svsf, table1_masks
from ..recovery import recover_attitude
from ..vehicle import VehicleParams

DT = 1e-3


@dataclass(frozen=True)
class DemoConfig:
    duration: float = 10.0  # s
    seed: int = 0
    attack_start: float = 6.0  # s
    attack_amplitude: float = 3.0  # rad/s
    attack_freq: float = 25.0  # Hz (aliased)
    gyro_sigma: float = 0.003  # rad/s
    attitude_sigma: float = 0.002  # rad
    heading_sigma: float = 0.005  # rad
    position_sigma: float = 5e-4  # m


def run(cfg: DemoConfig = DemoConfig()) -> Dict[str, object]:
    params = VehicleParams.example_125g()
    n = int(round(cfg.duration / DT))
    xs, us = closed_loop(params, n)
    t = (np.arange(n) + 1) * DT
    rng = np.random.default_rng(cfg.seed)
    sig = np.array(
        [cfg.position_sigma] * 3 + [0.0] * 3 + [cfg.attitude_sigma] * 2 + [cfg.heading_sigma]
        + [cfg.gyro_sigma] * 3
    )
    z = xs + sig * rng.standard_normal(xs.shape)
    on = t >= cfg.attack_start
    z[on, 10] += cfg.attack_amplitude * np.sin(2 * np.pi * cfg.attack_freq * (t[on] - cfg.attack_start))
    masks = table1_masks(n)
    out = Svsf(params).run(us, z, masks)

    # Roll and pitch from the 50 Hz positions and the 100 Hz heading only.
    pos_k = np.flatnonzero(masks & MASK["position"])
    yaw_k = np.flatnonzero(masks & MASK["yaw"])
    yaw_at = z[yaw_k[np.searchsorted(yaw_k, pos_k, side="right") - 1], 8]
    rec = recover_attitude(t[pos_k], z[pos_k, :3], yaw_at)
    v = rec["valid"]
    k_ref = np.clip(np.round(rec["t_ref"][v] / DT).astype(int) - 1, 0, n - 1)
    err_roll = rec["roll"][v] - xs[k_ref, 6]
    err_pitch = rec["pitch"][v] - xs[k_ref, 7]

    nominal = (t > 1.0) & ~on
    chq = np.abs(out["ch"][:, 2])
    thresh = 3.0 * chq[nominal].max()
    over = np.flatnonzero(on & (chq > thresh))
    rq = out["residual"][:, 10]
    est_err = out["x_post"][nominal] - xs[nominal]
    summary = {
        "duration": cfg.duration,
        "attack": {
            "kind": "gyro-resonance",
            "axis": "q",
            "amplitude_rad_s": cfg.attack_amplitude,
            "freq_hz": cfg.attack_freq,
            "start": cfg.attack_start,
        },
        "svsf_rms_error_nominal": {
            "position_m": float(np.sqrt(np.mean(est_err[:, :3] ** 2))),
            "velocity_m_s": float(np.sqrt(np.mean(est_err[:, 3:6] ** 2))),
            "attitude_deg": float(np.rad2deg(np.sqrt(np.mean(est_err[:, 6:9] ** 2)))),
            "rates_rad_s": float(np.sqrt(np.mean(est_err[:, 9:] ** 2))),
        },
        "residual_q_ratio_attack_to_nominal": float(rq[on].mean() / max(rq[nominal].mean(), 1e-30)),
        "ch_q_max_nominal": float(chq[nominal].max()),
        "ch_q_max_attack": float(chq[on].max()) if on.any() else 0.0,
        "ch_q_first_above_3x_nominal_s": float(t[over[0]] - cfg.attack_start) if over.size else None,
        "attitude_recovery": {
            "roll_rms_deg": float(np.rad2deg(np.sqrt(np.mean(err_roll**2)))),
            "pitch_rms_deg": float(np.rad2deg(np.sqrt(np.mean(err_pitch**2)))),
            "valid_fraction": float(v.mean()),
            "lag_s": float(np.median(t[pos_k][v] - rec["t_ref"][v])),
        },
    }
    arrays = dict(t=t, xs=xs, z=z, out=out, rec=rec, pos_t=t[pos_k], thresh=thresh, on=on)
    return {"summary": summary, "arrays": arrays}


def plot(result: Dict[str, object], path: str) -> None:
    """Write the demo figure as a PNG (no window is opened)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a = result["arrays"]
    s = result["summary"]
    t, xs, z, out, rec = a["t"], a["xs"], a["z"], a["out"], a["rec"]
    t0 = s["attack"]["start"]
    fig, ax = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    v = rec["valid"]
    ax[0].plot(t, np.rad2deg(xs[:, 6]), "k-", lw=1, label="roll (truth)")
    ax[0].plot(t, np.rad2deg(xs[:, 7]), "0.5", lw=1, label="pitch (truth)")
    ax[0].plot(rec["t_ref"][v], np.rad2deg(rec["roll"][v]), "C0.", ms=3, label="roll from position + heading")
    ax[0].plot(rec["t_ref"][v], np.rad2deg(rec["pitch"][v]), "C1.", ms=3, label="pitch from position + heading")
    ax[0].set_ylabel("angle (deg)")
    ax[0].set_title(
        "Attitude recovered without the IMU: RMS roll %.2f deg, pitch %.2f deg (lag %.0f ms)"
        % (s["attitude_recovery"]["roll_rms_deg"], s["attitude_recovery"]["pitch_rms_deg"],
           1e3 * s["attitude_recovery"]["lag_s"])
    )
    ax[0].legend(loc="upper left", fontsize=8, ncol=2)
    ax[1].plot(t, z[:, 10], "C3-", lw=0.5, label="gyro q (measured)")
    ax[1].plot(t, xs[:, 10], "k-", lw=1, label="q (truth)")
    ax[1].set_ylabel("pitch rate (rad/s)")
    ax[1].legend(loc="upper left", fontsize=8)
    ax[2].semilogy(t, np.maximum(out["residual"][:, 10], 1e-12), "C3-", lw=1, label="r_q")
    ax[2].semilogy(t, np.maximum(out["residual"][:, 7], 1e-12), "C0-", lw=1, label="r_theta")
    ax[2].set_ylabel("residual (eq. 5)")
    ax[2].legend(loc="upper left", fontsize=8)
    ax[3].plot(t, out["ch"][:, 2], "C2-", lw=0.8, label="CH_q (eq. 6)")
    for sgn in (1, -1):
        ax[3].axhline(sgn * a["thresh"], color="0.5", ls="--", lw=0.8)
    ax[3].set_ylabel("chattering (rad/s per tick)")
    ax[3].set_xlabel("time (s)")
    ax[3].legend(loc="upper left", fontsize=8)
    for axis in ax[1:]:
        axis.axvspan(t0, t[-1], color="C3", alpha=0.08, lw=0)
    ax[1].text(t0, ax[1].get_ylim()[1] * 0.9, "  gyro resonance attack", color="C3", va="top", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def format_summary(s: Dict[str, object]) -> str:
    r = s["attitude_recovery"]
    e = s["svsf_rms_error_nominal"]
    first: Optional[float] = s["ch_q_first_above_3x_nominal_s"]
    lines = [
        "imuguard demo: 125 g quadrotor, %.0f s, paper Table I sensor rates" % s["duration"],
        "  SVSF estimate vs truth (nominal): position %.1f mm, velocity %.0f mm/s, attitude %.2f deg, rates %.3f rad/s RMS"
        % (1e3 * e["position_m"], 1e3 * e["velocity_m_s"], e["attitude_deg"], e["rates_rad_s"]),
        "  attack: %.1f rad/s at %.0f Hz on the q gyro from t = %.1f s"
        % (s["attack"]["amplitude_rad_s"], s["attack"]["freq_hz"], s["attack"]["start"]),
        "  residual r_q during the attack: %.0fx its nominal mean" % s["residual_q_ratio_attack_to_nominal"],
        "  chattering |CH_q|: nominal max %.2e, under attack max %.2e%s"
        % (s["ch_q_max_nominal"], s["ch_q_max_attack"],
           "" if first is None else ", above 3x nominal %.0f ms after onset" % (1e3 * first)),
        "  roll/pitch from position + heading only: RMS %.2f / %.2f deg, %.0f %% valid, lag %.0f ms"
        % (r["roll_rms_deg"], r["pitch_rms_deg"], 100 * r["valid_fraction"], 1e3 * r["lag_s"]),
    ]
    return "\n".join(lines)
