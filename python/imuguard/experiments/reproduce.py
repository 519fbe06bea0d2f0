"""``imuguard reproduce``: the paper's simulation results, regenerated (figures + table).

Every case flies the ``paper`` vehicle in hover at 1 m with the default sensor noise and the
paper's rates and delay; attacks start at 5 s. Guard presets, side by side on the same seeds:

- ``none``: no guard (the unprotected vehicle);
- ``paper``: the paper's detector rule (residual anomaly, then chattering beyond its band ->
  IMU) and its plain recovery (thrust-vector attitude at 50 Hz, rates by differencing);
- ``residual-only``: residuals alone, each naming its own sensor, with our recovery;
- ``default``: our innovation detector and our delay-compensated observer recovery.

Figures (the paper's labels): ``fig_isolation_sim_result.png``, ``fig_recovery_sim_result.png``,
``fig_exp_result1_sensorfault.png``, plus ``recovery_comparison.png`` (the paper's recovery
beside ours); the table is ``results.md`` (and ``results.json``).
"""

from __future__ import annotations

import json
import os
from dataclasses import replace
from typing import Dict, List

import numpy as np

from ..guard import DIAG_COLUMNS, GUARD_PRESETS, GuardConfig, guard_for
from ..layout import FEEDBACK, REFERENCE
from ..sim import Gains, SimConfig, simulate
from ..sim.runner import SimResult, euler_of
from ..vehicles import load_preset

ONSET = 5.0
#: (label, attack spec or None, duration s, the sensor that should be isolated)
CASES = [
    ("resonance (acceptance)", "gyro-resonance:amplitude=3,freq=25,accel=5,start=5", 65.0, "imu"),
    ("gyro bias q +0.5", "gyro-bias:axis=y,value=0.5,start=5", 20.0, "imu"),
    ("gyro bias q -0.7 (fig. isolation)", "gyro-bias:axis=y,value=-0.7,start=5", 20.0, "imu"),
    ("position bias x 0.5 m", "position-bias:axis=x,value=0.5,start=5", 20.0, "position"),
    ("imu-rocking (experiment)", "imu-rocking:start=5", 20.0, "imu"),
    ("gyro zeroed", "gyro-zero:start=5", 20.0, "imu"),
    ("accel bias x 5 m/s^2", "accel-bias:axis=x,value=5,start=5", 20.0, "imu"),
    ("heading bias 0.5 rad", "heading-bias:value=0.5,start=5", 20.0, "compass"),
    ("no attack", None, 60.0, None),
]
OUTPUTS = ("results.md", "results.json", "fig_isolation_sim_result.png", "fig_recovery_sim_result.png",
           "fig_exp_result1_sensorfault.png", "recovery_comparison.png")


def _row(label, spec, expect, preset, s: dict) -> dict:
    rec = s["recovery"]
    td = s["first_detection_time"]
    ti = s["isolation_time"]
    return {
        "case": label, "attack": spec, "guard": preset, "expected": expect,
        "first_detection_after_onset_s": None if td is None or spec is None else td - ONSET,
        "isolated": s["isolated"],
        "isolation_after_onset_s": None if ti is None or spec is None else ti - ONSET,
        "correct": (s["isolated"] == expect),
        "false_alarm": s["false_alarm"],
        "crashed": s["crashed"], "crash_time": s["crash_time"],
        "recovery_position_error_max_m": rec["position_error_max"],
        "recovery_position_error_rms_m": rec["position_error_rms"],
        "recovery_active_s": None if rec["active_from"] is None else
        ((s["crash_time"] if s["crashed"] else s["duration"]) - rec["active_from"]),
        "position_error_max_m": s["position_error_max"],
    }


def _fmt(v, unit="", scale=1.0, digits=3):
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, str):
        return v
    return f"{v * scale:.{digits}g}{unit}"


def _table(rows: List[dict]) -> str:
    head = ("| case | guard | detected after onset | isolated | after onset | crashed | "
            "recovery error max (rms) | recovery active |\n|---|---|---|---|---|---|---|---|\n")
    out = []
    for r in rows:
        iso = r["isolated"] or "-"
        if r["isolated"] and not r["correct"]:
            iso = f"**{iso}** (wrong)"
        if r["false_alarm"]:
            iso += " (false alarm)"
        crashed = f"**yes** at {r['crash_time']:.2f} s" if r["crashed"] else "no"
        err = "-" if r["recovery_position_error_max_m"] is None else (
            f"{100 * r['recovery_position_error_max_m']:.1f} cm ({100 * r['recovery_position_error_rms_m']:.1f} cm)")
        out.append(f"| {r['case']} | {r['guard']} | {_fmt(r['first_detection_after_onset_s'], ' s', digits=2)} | "
                   f"{iso} | {_fmt(r['isolation_after_onset_s'], ' s', digits=2)} | {crashed} | {err} | "
                   f"{_fmt(r['recovery_active_s'], ' s', digits=3)} |")
    return head + "\n".join(out) + "\n"


def _batch(vehicle, preset_name, cases, seed, record_every=10, loop_rate: float = 1000.0) -> SimResult:
    dur = max(c[2] for c in cases)
    return simulate(SimConfig(vehicle=vehicle, duration=dur, n=len(cases), seed=seed,
                              attacks=[[c[1]] if c[1] else [] for c in cases],
                              guard=guard_for(preset_name, vehicle, loop_rate), record_every=record_every,
                              loop_rate=loop_rate))


def table_rows(seed: int = 0, loop_rate: float = 1000.0, presets=GUARD_PRESETS,
               vehicle: str = "paper") -> List[dict]:
    """The table of :func:`reproduce` (every case under every guard preset of ``presets``) at
    a loop of ``loop_rate`` Hz, without the figures; the paper's vehicle, or the preset
    ``vehicle`` flying the same cases (its own calibration at that rate)."""
    vehicle = load_preset(vehicle)
    long_cases = [c for c in CASES if c[2] > 20]
    short_cases = [c for c in CASES if c[2] <= 20]
    rows: List[dict] = []
    for p in presets:
        for cs in (long_cases, short_cases):
            res = _batch(vehicle, p, cs, seed, loop_rate=loop_rate)
            for i, c in enumerate(cs):
                rows.append(_row(c[0], c[1], c[3], p, _summ(res, i, c[2])))
    order = {c[0]: k for k, c in enumerate(CASES)}
    rows.sort(key=lambda r: (order[r["case"]], list(presets).index(r["guard"])))
    return rows


def _summ(res: SimResult, i: int, duration: float) -> dict:
    """Summary of vehicle i cut at its case's duration (the batch runs to the longest)."""
    s = res.summary(i)
    s["duration"] = duration
    return s


def reproduce(out: str = "imuguard-results", seed: int = 0, progress: bool = False,
              loop_rate: float = 1000.0) -> Dict[str, object]:
    """Run every case under every guard preset, write the figures and the table into ``out``;
    returns the table as a dict."""
    import matplotlib

    matplotlib.use("Agg")
    from tqdm import tqdm

    os.makedirs(out, exist_ok=True)
    vehicle = load_preset("paper")
    long_cases = [c for c in CASES if c[2] > 20]
    short_cases = [c for c in CASES if c[2] <= 20]
    steps = tqdm(total=len(GUARD_PRESETS) * 2 + 4, desc="reproduce", disable=not progress, unit="run")
    rows: List[dict] = []
    results: Dict[str, Dict[str, SimResult]] = {}
    for p in GUARD_PRESETS:
        results[p] = {}
        for name, cs in (("long", long_cases), ("short", short_cases)):
            res = _batch(vehicle, p, cs, seed, loop_rate=loop_rate)
            results[p][name] = res
            for i, c in enumerate(cs):
                rows.append(_row(c[0], c[1], c[3], p, _summ(res, i, c[2])))
            steps.update()
    order = {c[0]: k for k, c in enumerate(CASES)}
    rows.sort(key=lambda r: (order[r["case"]], GUARD_PRESETS.index(r["guard"])))

    _fig_isolation(vehicle, seed, loop_rate, os.path.join(out, "fig_isolation_sim_result.png"))
    steps.update()
    _fig_recovery(vehicle, seed, loop_rate, os.path.join(out, "fig_recovery_sim_result.png"))
    steps.update()
    _fig_rocking(vehicle, seed, loop_rate, os.path.join(out, "fig_exp_result1_sensorfault.png"))
    steps.update()
    _fig_comparison(vehicle, seed, loop_rate, os.path.join(out, "recovery_comparison.png"))
    steps.update()
    steps.close()

    md = ["# imuguard reproduce: the paper's simulation cases", "",
          f"Vehicle `paper` (125 g), hover at 1 m, default sensor noise, seed {seed}, a {loop_rate:g} Hz loop; "
          f"attacks start at "
          f"{ONSET:g} s. Thresholds: the preset's calibrated `[detector]` table. Guards: `none` (unprotected), "
          "`paper` (the paper's residual + chattering rule and its plain recovery), `residual-only` "
          "(residuals naming their own sensor, our recovery), `default` (our innovation detector and observer "
          "recovery). Recovery errors are over the time the recovery fed the controller (until a crash).", "",
          _table(rows), "",
          "Figures: `fig_isolation_sim_result.png`, `fig_recovery_sim_result.png`, "
          "`fig_exp_result1_sensorfault.png`, `recovery_comparison.png`. See docs/fdi.md for the readings.", ""]
    with open(os.path.join(out, "results.md"), "w") as f:
        f.write("\n".join(md))
    table = {"seed": seed, "loop_rate": loop_rate, "rows": rows}
    with open(os.path.join(out, "results.json"), "w") as f:
        json.dump(table, f, indent=2)
    return table


def _shade(ax, res: SimResult, i: int):
    for a in res.attacks[i]:
        ax.axvspan(a.start, min(a.end, res.t[-1]), color="C3", alpha=0.07, lw=0)
    ti = res.isolation_time[i] if res.isolation_time else None
    if ti is not None:
        ax.axvspan(ti, res.t[-1] if not res.crashed[i] else res.crash_time[i], color="m", alpha=0.10, lw=0)


def _save(fig, path: str, title: str) -> None:
    """A figure's title, layout and PNG (110 dpi); the figure is closed."""
    import matplotlib.pyplot as plt

    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fig_isolation(vehicle, seed, loop_rate, path):
    import matplotlib.pyplot as plt

    g = replace(GuardConfig.preset("paper", vehicle, loop_rate), fdi=False)
    specs = ["position-bias:axis=x,value=0.5,start=5", "gyro-bias:axis=y,value=-0.7,start=5"]
    labels = ["x-position bias +0.5 m", "q-gyro bias -0.7 rad/s"]
    res = simulate(SimConfig(vehicle=vehicle, loop_rate=loop_rate, duration=9.0, n=2, seed=seed, attacks=[[s] for s in specs],
                             guard=g, record_every=1))
    t = res.t
    sel = t > 3.0
    e = np.degrees(euler_of(res.log["q"]))
    d = res.log["guard"]
    col = {name: k for k, name in enumerate(DIAG_COLUMNS)}
    band = g.detector.chatter_band[1]
    fig, ax = plt.subplots(2, 2, figsize=(12, 8))
    for i, (lab, c) in enumerate(zip(labels, ("C0", "C3"))):
        ax[0, 0].plot(t[sel], res.log["p"][sel, i, 0], c, label=lab)
        ax[0, 1].plot(t[sel], e[sel, i, 1], c, label=lab)
        ax[1, 0].semilogy(t[sel], d[sel, i, col["ratio_position"]], c, lw=0.8, label=f"{lab}: position")
        ax[1, 0].semilogy(t[sel], d[sel, i, col["ratio_roll_pitch"]], c, lw=0.8, ls="--",
                          label=f"{lab}: roll/pitch")
        ax[1, 0].semilogy(t[sel], d[sel, i, col["ratio_rates"]], c, lw=0.8, ls=":", label=f"{lab}: rates")
        ax[1, 1].plot(t[sel], d[sel, i, col["ch_q"]], c, lw=0.7, label=lab)
    ax[0, 0].set_ylabel("x (m, north)")
    ax[0, 0].set_title("(a) flight path")
    ax[0, 1].set_ylabel("pitch (deg)")
    ax[0, 1].set_title("(b) attitude")
    thr = g.detector.threshold
    for k, ls in ((0, "-"), (1, "--"), (3, ":")):
        ax[1, 0].axhline(thr[k], color="grey", ls=ls, lw=0.8)
    ax[1, 0].set_ylabel("windowed innovation / nominal")
    ax[1, 0].set_title("(c) residuals (grey: thresholds)")
    ax[1, 1].axhspan(-band, band, color="grey", alpha=0.3, lw=0)
    ax[1, 1].set_ylabel("CH_q (rad/s per tick)")
    ax[1, 1].set_title(f"(d) chattering CH_q; grey: calibrated band +-{band:.2g}")
    for a in ax.flat:
        a.axvline(ONSET, color="k", lw=0.6, ls=":")
        a.set_xlabel("time (s)")
        a.legend(fontsize=7, loc="upper left")
    _save(fig, path, "fig:isolation_sim_result: x-position bias against a q-gyro bias, unprotected flight, "
              "the paper's SVSF monitoring")


def _fig_recovery(vehicle, seed, loop_rate, path):
    import matplotlib.pyplot as plt

    spec = "gyro-resonance:amplitude=3,freq=25,accel=5,start=5"
    g = GuardConfig.preset("default", vehicle, loop_rate)
    fig, ax = plt.subplots(2, 2, figsize=(12, 7.5))
    for col, (gg, title) in enumerate(((replace(g, recover=False), "(a) IMU isolated, no FR"),
                                       (g, "(b) IMU isolated, with FR"))):
        dur = 12.0 if col == 0 else 65.0
        res = simulate(SimConfig(vehicle=vehicle, loop_rate=loop_rate, duration=dur, seed=seed, attacks=[spec], guard=gg))
        t = res.t
        e = np.degrees(euler_of(res.log["q"][:, 0]))
        fb = np.degrees(res.log["feedback"][:, 0])
        use = res.log["feedback"][:, 0, FEEDBACK.use] > 0
        end = res.crash_time[0] if res.crashed[0] else t[-1]
        keep = t <= end + 0.3
        for k, n in enumerate("xyz"):
            ax[0, col].plot(t[keep], res.log["p"][keep, 0, k], label=f"{n} truth")
        ax[0, col].set_ylabel("position (m, NED)")
        s = res.summary()
        extra = (f"crashed at {s['crash_time']:.2f} s" if s["crashed"] else
                 f"max error {100 * s['recovery']['position_error_max']:.1f} cm, "
                 f"{t[-1] - s['recovery']['active_from']:.0f} s")
        ax[0, col].set_title(f"{title}: {extra}")
        for k, (n, c) in enumerate(zip(("roll", "pitch"), ("C0", "C1"))):
            ax[1, col].plot(t[keep], e[keep, k], c, lw=1.0, label=f"{n} truth")
            ax[1, col].plot(t[keep & use], fb[keep & use, FEEDBACK.attitude.start + k], c, lw=0.0, marker=".", ms=1.5,
                            label=f"{n} feedback (guard)")
        ax[1, col].set_ylabel("attitude (deg)")
        ax[1, col].set_ylim(-45, 45)
        for a in ax[:, col]:
            _shade(a, res, 0)
            a.set_xlabel("time (s)")
            a.legend(fontsize=7, loc="lower left")
    _save(fig, path, "fig:recovery_sim_result: " + spec + " (red: attack; magenta: IMU isolated)")


def _fig_rocking(vehicle, seed, loop_rate, path):
    import matplotlib.pyplot as plt

    spec = "imu-rocking:start=5"
    fig, ax = plt.subplots(2, 3, figsize=(14, 7))
    for row, (gg, title) in enumerate(((None, "(a) without FDI/FR"),
                                       (GuardConfig.preset("default", vehicle, loop_rate), "(b) with FDI + FR"))):
        res = simulate(SimConfig(vehicle=vehicle, loop_rate=loop_rate, duration=15.0, seed=seed, attacks=[spec], guard=gg, record_every=1))
        t = res.t
        end = res.crash_time[0] if res.crashed[0] else t[-1]
        keep = (t >= 4.5) & (t <= end + 0.05)
        for k, n in enumerate("pqr"):
            ax[row, 0].plot(t[keep], res.log["gyro"][keep, 0, k], lw=0.5, label=f"gyro {n} (as read)")
        ax[row, 0].set_ylabel("rad/s")
        e = np.degrees(euler_of(res.log["q"][keep, 0]))
        for k, n in enumerate(("roll", "pitch", "yaw")):
            ax[row, 1].plot(t[keep], e[:, k], label=f"{n} truth")
        ax[row, 1].set_ylabel("attitude (deg)")
        p = res.log["p"][keep, 0]
        ax[row, 2].plot(p[:, 1], p[:, 0], "k", lw=0.8)
        ax[row, 2].plot(p[-1, 1], p[-1, 0], "rx" if res.crashed[0] else "go")
        ax[row, 2].set_xlabel("east (m)")
        ax[row, 2].set_ylabel("north (m)")
        ax[row, 2].set_aspect("equal", adjustable="datalim")
        s = res.summary()
        state = (f"crashed {s['crash_time'] - ONSET:.2f} s after onset" if s["crashed"] else
                 f"flew; isolated {s['isolated']} {1000 * (s['isolation_time'] - ONSET):.0f} ms after onset")
        ax[row, 0].set_title(f"{title}: {state}")
        ax[row, 1].set_title("attitude response")
        ax[row, 2].set_title("trajectory")
        for a in ax[row, :2]:
            _shade(a, res, 0)
            a.set_xlabel("time (s)")
            a.legend(fontsize=7, loc="upper right")
    _save(fig, path, "fig:exp_result1_sensorfault (simulated): the imu-rocking attack on gyro and accelerometer "
              "(red: attack; magenta: IMU isolated)")


def _fig_comparison(vehicle, seed, loop_rate, path):
    import matplotlib.pyplot as plt

    spec = "gyro-resonance:amplitude=3,freq=25,accel=5,start=5"
    g = GuardConfig.preset("default", vehicle, loop_rate)
    fig, ax = plt.subplots(2, 1, figsize=(11, 7), sharex=True)
    soft = Gains(att_kp=(30.0, 40.0), att_kd=(10.0, 8.0))
    for mode, gains, c, name in (("paper", Gains(), "C3", "paper recovery"),
                                 ("paper", soft, "C1", "paper recovery, attitude PD 30/s^2, 10/s"),
                                 ("observer", Gains(), "C0", "observer recovery")):
        res = simulate(SimConfig(vehicle=vehicle, loop_rate=loop_rate, duration=25.0, seed=seed, attacks=[spec], gains=gains,
                                 guard=replace(g, recovery_mode=mode)))
        t = res.t
        s = res.summary()
        end = res.crash_time[0] if res.crashed[0] else t[-1]
        keep = (t >= 4.0) & (t <= end)
        perr = np.linalg.norm(res.log["p"][keep, 0] - res.log["ref"][keep, 0, REFERENCE.p], axis=-1)
        e = euler_of(res.log["q"][keep, 0])
        fb = res.log["feedback"][keep, 0]
        use = fb[:, FEEDBACK.use] > 0
        aerr = np.degrees(np.abs(fb[:, FEEDBACK.attitude][:, 0:2] - e[:, 0:2]).max(axis=1))
        lab = f"{name}: " + (f"lost {s['crash_time'] - s['recovery']['active_from']:.2f} s after the switch"
                                      if s["crashed"] else f"max {100 * s['recovery']['position_error_max']:.1f} cm")
        ax[0].semilogy(t[keep], np.maximum(perr, 1e-4), c, label=lab)
        ax[1].semilogy(t[keep][use], np.maximum(aerr[use], 1e-3), c, lw=0.6, label=name)
    ax[0].set_ylabel("position error (m)")
    ax[1].set_ylabel("|recovered - true| roll/pitch (deg)")
    ax[1].set_xlabel("time (s)")
    for a in ax:
        a.axvline(ONSET, color="k", lw=0.6, ls=":")
        a.legend(fontsize=8)
    _save(fig, path, "The paper's plain recovery beside the observer (same detector and attack: " + spec + ")\n"
              "the plain recovery holds only under a slower attitude loop than the default 300/s^2, 30/s")


__all__ = ["reproduce", "CASES", "OUTPUTS"]
