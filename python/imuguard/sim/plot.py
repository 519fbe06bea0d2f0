"""Figures of a simulation (PNG; no window is opened)."""

from __future__ import annotations

import numpy as np

from ..guard import DIAG_COLUMNS, GROUPS
from .runner import SimResult, euler_of


def plot(result: SimResult, path: str, i: int = 0) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = result.t
    lg = result.log
    s = result.summary(i)
    e = np.degrees(euler_of(lg["q"][:, i]))
    fused = np.degrees(lg["fused"][:, i])
    guard = "guard" in lg
    fig, ax = plt.subplots(5 if guard else 4, 1, figsize=(10, 13.5 if guard else 11), sharex=True)
    for k, (name, c) in enumerate(zip("xyz", ("C0", "C1", "C2"))):
        ax[0].plot(t, lg["p"][:, i, k], c, lw=1.2, label=f"{name} truth")
        ax[0].plot(t, lg["ref"][:, i, k], c, lw=0.8, ls="--", label=f"{name} reference")
    ax[0].set_ylabel("position (m, NED)")
    title = f"{s['vehicle']} / {s['scenario']}: position error RMS {100 * s['position_error_rms']:.1f} cm"
    if s["crashed"]:
        title += f"; CRASHED at {s['crash_time']:.2f} s ({s['crash_reason']})"
    ax[0].set_title(title)
    ax[0].legend(loc="upper left", fontsize=7, ncol=3)
    for k, (name, c) in enumerate(zip(("roll", "pitch", "yaw"), ("C0", "C1", "C2"))):
        ax[1].plot(t, e[:, k], c, lw=1.2, label=f"{name} truth")
        ax[1].plot(t, fused[:, k], c, lw=0.8, ls="--", label=f"{name} onboard fusion")
    ax[1].set_ylabel("attitude (deg)")
    ax[1].legend(loc="upper left", fontsize=7, ncol=3)
    for k, (name, c) in enumerate(zip("pqr", ("C0", "C1", "C2"))):
        ax[2].plot(t, lg["gyro"][:, i, k], c, lw=0.6, alpha=0.8, label=f"gyro {name} (as read)")
        ax[2].plot(t, lg["omega"][:, i, k], "k", lw=0.6)
    ax[2].set_ylabel("body rate (rad/s)")
    ax[2].legend(loc="upper left", fontsize=7, ncol=3, title="black: truth", title_fontsize=7)
    for k in range(4):
        ax[3].plot(t, lg["u"][:, i, k], lw=0.8, label=f"motor {k}")
    ax[3].set_ylabel("motor command")
    ax[-1].set_xlabel("time (s)")
    ax[3].set_ylim(-0.05, 1.05)
    ax[3].legend(loc="upper left", fontsize=7, ncol=4)
    if guard:
        thr = result.config.guard.detector.threshold
        d = lg["guard"][:, i]
        for k, g in enumerate(GROUPS):
            col = DIAG_COLUMNS.index(f"ratio_{g}")
            ax[4].semilogy(t, np.maximum(d[:, col] / thr[k], 1e-4), lw=0.8, label=g)
        ax[4].axhline(1.0, color="k", lw=0.8, ls="--")
        ax[4].set_ylabel("statistic / threshold")
        ax[4].legend(loc="upper left", fontsize=7, ncol=5)
        if s["isolated"]:
            ax[4].set_title(f"guard ({result.config.guard.detector.kind}): isolated {s['isolated']} at "
                            f"{s['isolation_time']:.3f} s", fontsize=9)
            for axis in ax:
                axis.axvspan(s["isolation_time"], t[-1], color="m", alpha=0.06, lw=0)
        else:
            ax[4].set_title(f"guard ({result.config.guard.detector.kind}): nothing isolated", fontsize=9)
    for a in result.attacks[i]:
        end = min(a.end, t[-1]) if len(t) else a.end
        for axis in ax:
            axis.axvspan(a.start, end, color="C3", alpha=0.08, lw=0)
        ax[0].text(a.start, ax[0].get_ylim()[1], " " + str(a), color="C3", va="top", fontsize=8)
    if s["crashed"]:
        for axis in ax:
            axis.axvline(s["crash_time"], color="k", lw=1, ls=":")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def save_log(result: SimResult, path: str) -> None:
    """Per-row arrays as .npz (all vehicles) or .csv (vehicle 0)."""
    lg = result.log
    if path.endswith(".npz"):
        np.savez_compressed(path, t=result.t, **lg)
        return
    cols = {"t": result.t}
    names = {"p": "xyz", "omega": "pqr", "gyro": ("gx", "gy", "gz"), "accel": ("ax", "ay", "az"),
             "fused": ("fused_roll", "fused_pitch", "fused_yaw"), "u": ("m1", "m2", "m3", "m4")}
    e = euler_of(lg["q"][:, 0])
    for k, n in enumerate(("roll", "pitch", "yaw")):
        cols[n] = e[:, k]
    for key, labels in names.items():
        for k, n in enumerate(labels):
            cols[n if key != "p" else ("px", "py", "pz")[k]] = lg[key][:, 0, k]
    for k, n in enumerate(("ref_x", "ref_y", "ref_z")):
        cols[n] = lg["ref"][:, 0, k]
    data = np.column_stack(list(cols.values()))
    np.savetxt(path, data, delimiter=",", header=",".join(cols), comments="", fmt="%.9g")
