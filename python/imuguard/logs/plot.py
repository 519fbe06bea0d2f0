"""The replay figure: recovered roll/pitch against the log's own, and the guard's statistics
over their thresholds with the detections. Written as PNG; never shown."""

from __future__ import annotations

import numpy as np

from ..guard import GROUPS


def plot_replay(report: dict, path: str) -> str:
    """Write the figure of a :func:`imuguard.logs.replay.replay` report to ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = report.get("_series", {})
    att, grd = series.get("attitude"), series.get("guard")
    rows = 2 + (grd is not None)
    fig, ax = plt.subplots(rows, 1, figsize=(11, 2.6 * rows + 0.6), sharex=True, squeeze=False)
    ax = ax[:, 0]
    ns = report["nominal_stretch"]
    gb = report.get("guard") or {}
    if gb.get("stretches"):
        # the guard's judged stretches (green), its calibration part (grey), the rest (pink,
        # with the reason written on the guard's panel)
        for x in gb["stretches"]:
            calib = x["reason"] == "calibration part (self-calibration)"
            color = "#e8f2e8" if x["judged"] else ("0.92" if calib else "#f6e4e4")
            for a in ax:
                a.axvspan(x["from"], x["to"], color=color, lw=0)
    else:
        for a in ax:
            a.axvspan(ns["from"], ns["calibration_until"], color="0.92", lw=0)
            a.axvspan(ns["calibration_until"], ns["to"], color="#e8f2e8", lw=0)
    title = "/".join(report["log"].split("/")[-3:])
    if att is not None:
        for k, (name, a) in enumerate(zip(("roll", "pitch"), ax[:2])):
            if f"ref_{name}" in att:
                a.plot(att["t"], np.degrees(att[f"ref_{name}"]), color="k", lw=1, label="log's own")
            a.plot(att["t"], np.degrees(att[name]), color="C1", lw=1, label="from position + heading")
            a.set_ylabel(f"{name} (deg)")
        ar = report.get("attitude_recovery") or {}
        if ar.get("roll_rms_deg") is not None:
            ho = ar.get("held_out") or {}
            txt = f"RMS roll {ar['roll_rms_deg']:.1f} deg, pitch {ar['pitch_rms_deg']:.1f} deg"
            if ho:
                txt += f"; held out {ho['roll_rms_deg']:.1f} / {ho['pitch_rms_deg']:.1f} deg"
            ax[0].set_title(txt, fontsize=9)
        ax[0].legend(fontsize=8, loc="upper right")
    else:
        ax[0].text(0.5, 0.5, "attitude recovery skipped: " + report["skipped"].get("attitude_recovery", ""),
                   ha="center", va="center", transform=ax[0].transAxes, fontsize=8)
    if grd is not None:
        a = ax[2]
        r = np.maximum(grd["ratio_over_threshold"], 1e-3)
        for k, g in enumerate(GROUPS):
            if np.isfinite(r[:, k]).any() and r[:, k].max() > 1e-3:
                a.semilogy(grd["t"], r[:, k], lw=0.8, label=g)
        a.axhline(1.0, color="k", ls="--", lw=0.8)
        for d in report.get("detections", []):
            a.axvline(d["t"], color="r", lw=0.8, alpha=0.6)
        if report.get("attack"):
            a.axvline(report["attack"]["start"], color="m", lw=1.5, label="attack onset")
        a.set_ylabel("statistic / threshold")
        a.legend(fontsize=7, ncol=3, loc="upper left")
    if gb.get("stretches"):
        a = ax[-1]
        for x in gb["stretches"]:
            if not x["judged"] and x["to"] - x["from"] > 0.06 * max(report["duration"], 1e-9):
                a.text(0.5 * (x["from"] + x["to"]), 0.02, x["reason"].split(":")[0], rotation=90, fontsize=7,
                       ha="center", va="bottom", transform=a.get_xaxis_transform(), color="0.35")
    judged = (f"; judged {gb['judged_s']:.0f} s of {gb['airborne_s']:.0f} s airborne" if gb.get("stretches") else "")
    ax[-1].set_xlabel("time from the log's start (s); green: judged, grey: calibration part, pink: not judged"
                      + judged)
    fig.suptitle(f"imuguard replay: {title}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


__all__ = ["plot_replay"]
