"""``imuguard demo``: one attacked flight with the guard in the loop, in a few seconds.

The simulator (:mod:`imuguard.sim`) flies the paper's 125 g quadrotor along the ``figure8``
scenario with its sensor suite (MPU-6050-class IMU at 1 kHz, fused roll/pitch at 400 Hz,
compass at 100 Hz, motion capture at 50 Hz with 25 ms delay) and the ``default`` guard in the
loop. From ``attack_start`` a gyro resonance from the attack library (:mod:`imuguard.attacks`,
``gyro-resonance`` on the pitch-rate gyro, as in Son et al. 2015) corrupts the gyro the flight
software reads. The demo reports:

- what the SVSF measures on the sensor streams the flight software saw (an SVSF with the
  guard's settings, run over the recorded streams): its estimate against the truth before the
  attack, the residual of q (eq. 5) and the chattering CH_q (eq. 6) rising at the onset;
- roll/pitch rebuilt from the position fixes and the heading alone, over the whole flight;
- what the guard in the loop decided: when it isolated the IMU, and how the flight held while
  its recovery fed the controller.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Optional

import numpy as np

from ..attacks import make
from ..attitude import recover_attitude
from ..estimator import MASK, Svsf, table1_masks
from ..guard import GuardConfig
from ..layout import FEEDBACK
from ..sim import SimConfig, simulate
from ..sim.runner import DT, euler_of
from ..vehicles import load_preset


@dataclass(frozen=True)
class DemoConfig:
    duration: float = 10.0  # s
    seed: int = 0
    attack_start: float = 6.0  # s
    attack_amplitude: float = 3.0  # rad/s
    attack_freq: float = 25.0  # Hz (aliased)
    vehicle: str = "paper"  # preset
    scenario: str = "figure8"  # imuguard.sim.scenarios
    guard: str = "default"  # GuardConfig preset


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.angle(np.exp(1j * a))


def _after(t: Optional[float], onset: float) -> Optional[float]:
    return None if t is None else t - onset


def _svsf_on_streams(preset, guard: GuardConfig, log: Dict[str, np.ndarray]) -> Dict[str, np.ndarray]:
    """The SVSF with the guard's settings over the recorded streams of vehicle 0 (one row per
    tick): gyro every tick, fused roll/pitch at the attitude rate, heading and position when
    fresh; the motor commands are those sent the tick before."""
    n = log["gyro"].shape[0]
    z = np.zeros((n, 12))
    z[:, 0:3] = log["position"][:, 0]
    z[:, 6:8] = log["fused"][:, 0, 0:2]
    z[:, 8] = log["heading"][:, 0]
    z[:, 9:12] = log["gyro"][:, 0]
    masks = table1_masks(n) & (MASK["rates"] | MASK["roll_pitch"])
    masks[log["heading_fresh"][:, 0]] |= MASK["yaw"]
    masks[log["position_fresh"][:, 0]] |= MASK["position"]
    u = np.vstack([log["u"][:1, 0], log["u"][:-1, 0]])
    return Svsf(preset.model_params(), guard.svsf).run(u, z, masks)


def run(cfg: DemoConfig = DemoConfig()) -> Dict[str, object]:
    preset = load_preset(cfg.vehicle)
    attack = make("gyro-resonance", axis="y", amplitude=cfg.attack_amplitude, freq=cfg.attack_freq,
                  start=cfg.attack_start)
    # The chattering estimator runs although the default detector does not read it: the demo shows it.
    guard = GuardConfig.preset(cfg.guard, preset, chattering=True)
    res = simulate(SimConfig(vehicle=preset, scenario=cfg.scenario, duration=cfg.duration, seed=cfg.seed,
                             attacks=[attack], guard=guard, record_every=1))
    log, t = res.log, res.t
    n = t.size
    euler = euler_of(log["q"][:, 0])
    xs = np.hstack([log["p"][:, 0], np.gradient(log["p"][:, 0], DT, axis=0), euler, log["omega"][:, 0]])
    out = _svsf_on_streams(preset, guard, log)

    # Roll and pitch from the 50 Hz position fixes (each at its own time, the transport delay
    # before it arrives) and the 100 Hz heading only.
    delay = preset.sensors["position"]["delay_s"]
    pos_k = np.flatnonzero(log["position_fresh"][:, 0])
    yaw_k = np.flatnonzero(log["heading_fresh"][:, 0])
    yaw_at = log["heading"][yaw_k[np.maximum(np.searchsorted(yaw_k, pos_k, side="right") - 1, 0)], 0]
    rec = recover_attitude(t[pos_k] - delay, log["position"][pos_k, 0], yaw_at)
    v = rec["valid"]
    k_ref = np.clip(np.round(rec["t_ref"][v] / DT).astype(int) - 1, 0, n - 1)
    err_roll = rec["roll"][v] - euler[k_ref, 0]
    err_pitch = rec["pitch"][v] - euler[k_ref, 1]

    on = t >= cfg.attack_start
    nominal = (t > min(1.0, cfg.attack_start / 2)) & ~on
    chq = np.abs(out["ch"][:, 2])
    thresh = 3.0 * chq[nominal].max()
    over = np.flatnonzero(on & (chq > thresh))
    rq = out["residual"][:, 10]
    est_err = out["x_post"][nominal] - xs[nominal]
    est_err[:, 6:9] = _wrap(est_err[:, 6:9])
    s = res.summary()
    onset = cfg.attack_start
    summary = {
        "duration": cfg.duration,
        "vehicle": s["vehicle"],
        "scenario": cfg.scenario,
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
        "ch_q_first_above_3x_nominal_s": float(t[over[0]] - onset) if over.size else None,
        "attitude_recovery": {
            "roll_rms_deg": float(np.rad2deg(np.sqrt(np.mean(err_roll**2)))),
            "pitch_rms_deg": float(np.rad2deg(np.sqrt(np.mean(err_pitch**2)))),
            "valid_fraction": float(v.mean()),
            "lag_s": float(np.median(t[pos_k][v] - rec["t_ref"][v])),
        },
        "guard": {
            "preset": cfg.guard,
            "first_detection_after_onset_s": _after(s["first_detection_time"], onset),
            "isolated": s["isolated"],
            "isolation_after_onset_s": _after(s["isolation_time"], onset),
            "false_alarm": s["false_alarm"],
            "crashed": s["crashed"],
            "crash_time": s["crash_time"],
            "recovery": s["recovery"],
        },
    }
    arrays = dict(t=t, xs=xs, gyro=log["gyro"][:, 0], feedback=log["feedback"][:, 0], out=out, rec=rec,
                  thresh=thresh, on=on, isolation_time=s["isolation_time"])
    return {"summary": summary, "arrays": arrays}


def plot(result: Dict[str, object], path: str) -> None:
    """Write the demo figure as a PNG (no window is opened)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a = result["arrays"]
    s = result["summary"]
    t, xs, out, rec, fb = a["t"], a["xs"], a["out"], a["rec"], a["feedback"]
    t0 = s["attack"]["start"]
    ti = a["isolation_time"]
    fig, ax = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    v = rec["valid"]
    ax[0].plot(t, np.rad2deg(xs[:, 6]), "k-", lw=1, label="roll (truth)")
    ax[0].plot(t, np.rad2deg(xs[:, 7]), "0.5", lw=1, label="pitch (truth)")
    ax[0].plot(rec["t_ref"][v], np.rad2deg(rec["roll"][v]), "C0.", ms=3, label="roll from position + heading")
    ax[0].plot(rec["t_ref"][v], np.rad2deg(rec["pitch"][v]), "C1.", ms=3, label="pitch from position + heading")
    use = fb[:, FEEDBACK.use] > 0
    if use.any():
        att = np.where(use[:, None], fb[:, FEEDBACK.attitude], np.nan)
        ax[0].plot(t, np.rad2deg(att[:, 0]), "C0-", lw=0.8, alpha=0.6, label="roll fed back by the guard")
        ax[0].plot(t, np.rad2deg(att[:, 1]), "C1-", lw=0.8, alpha=0.6, label="pitch fed back by the guard")
    ax[0].set_ylabel("angle (deg)")
    ax[0].set_title(
        "Attitude recovered without the IMU: RMS roll %.2f deg, pitch %.2f deg (lag %.0f ms)"
        % (s["attitude_recovery"]["roll_rms_deg"], s["attitude_recovery"]["pitch_rms_deg"],
           1e3 * s["attitude_recovery"]["lag_s"])
    )
    ax[0].legend(loc="upper left", fontsize=8, ncol=3)
    ax[1].plot(t, a["gyro"][:, 1], "C3-", lw=0.5, label="gyro q (measured)")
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
    if ti is not None:
        for axis in ax:
            axis.axvline(ti, color="m", lw=0.8)
        ax[2].text(ti, ax[2].get_ylim()[1], f"  IMU isolated at {ti:.3f} s", color="m", va="top", fontsize=9)
    ax[1].text(t0, ax[1].get_ylim()[1] * 0.9, "  gyro resonance attack", color="C3", va="top", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def format_summary(s: Dict[str, object]) -> str:
    r = s["attitude_recovery"]
    e = s["svsf_rms_error_nominal"]
    g = s["guard"]
    first: Optional[float] = s["ch_q_first_above_3x_nominal_s"]
    lines = [
        "imuguard demo: 125 g quadrotor (%s), %s, %g s, paper Table I sensor rates"
        % (s["vehicle"], s["scenario"], s["duration"]),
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
    if g["isolated"]:
        line = "  guard (%s, in the loop): isolated %s %.0f ms after onset" % (
            g["preset"], g["isolated"], 1e3 * g["isolation_after_onset_s"])
    elif g["first_detection_after_onset_s"] is not None:
        line = "  guard (%s, in the loop): anomaly %.0f ms after onset, nothing isolated" % (
            g["preset"], 1e3 * g["first_detection_after_onset_s"])
    else:
        line = "  guard (%s, in the loop): no anomaly" % g["preset"]
    lines.append(line + ("; CRASHED at %.2f s" % g["crash_time"] if g["crashed"] else "; flew"))
    rec = g["recovery"]
    if rec["active_from"] is not None:
        lines.append("  recovery fed the controller from %.3f s: position error RMS %.1f cm, max %.1f cm; "
                     "attitude error max %.2f deg"
                     % (rec["active_from"], 100 * rec["position_error_rms"], 100 * rec["position_error_max"],
                        rec["attitude_error_max_deg"]))
    return "\n".join(lines)
