"""The guard's calibrations on log data: the model's parameter groups (the online
calibration, paper III-B), the detector's nominal values and thresholds (the procedure of
``imuguard calibrate`` on log stretches), and :class:`LogDetector`, a detector calibrated on
logs as a vehicle file's ``[log_detector]`` table stores it.

Units: SI; the detector's counts in ticks of the log's IMU (:class:`LogDetector` keeps them
in seconds).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, replace
from typing import Mapping, Tuple

import numpy as np

from ..attitude import RecoveryConfig
from ..estimator import MASK, SvsfConfig, refine_model
from ..guard import GROUPS, DetectorConfig, GuardConfig, make_guard
from ..layout import DIAG, FRAME, FRESH, STATE
from ..thresholds import tail_threshold

#: a [log_detector] table is used on logs whose IMU rate is within this share of its own
RATE_TOLERANCE = 0.2


def log_guard(params, dt: float, detector: DetectorConfig, fdi: bool, window: int = 7, max_span_s: float = 0.5):
    g = GuardConfig(detector=detector, fdi=fdi, recover=True, chattering=False,
                    recovery=RecoveryConfig(window=window, max_span_s=max_span_s))
    return make_guard([params], replace(g, svsf=replace(g.svsf, dt=dt)), 1.0 / dt)


def online_calibration(params, frames: np.ndarray, dt: float):
    """The model's parameter groups refined on ``frames`` (imuguard.refine_model)."""
    n = frames.shape[0]
    z = np.zeros((n, STATE.width))
    z[:, STATE.position] = frames[:, FRAME.position]
    z[:, STATE.attitude] = frames[:, FRAME.attitude]
    z[:, STATE.rates] = frames[:, FRAME.gyro]
    bits = frames[:, FRAME.fresh].astype(np.int64)
    fresh = np.full(n, MASK["rates"], dtype=np.int64)
    fresh[(bits & FRESH.position) != 0] |= MASK["position"]
    fresh[(bits & FRESH.attitude) != 0] |= MASK["roll_pitch"] | MASK["yaw"]
    u = frames[:, FRAME.u_prev]
    return refine_model(params, u, z, fresh.astype(np.uint16), SvsfConfig(dt=dt))


def detector_calibration(params, dt: float, frames, persist: int, fa_per_hour: float,
                          warmup: int, release: int, confirm: int, fit: Tuple[int, float]
                          ) -> Tuple[DetectorConfig, dict]:
    """Nominal values and thresholds from monitoring replays over ``frames`` (one array, or
    a list of stretches, each replayed from its own start; the procedure of
    imuguard.sim.calibrate_detector, on logs): the mean ratio pooled over every tick after
    each warm-up, and the per-second maxima of all stretches in one tail fit."""
    parts = [frames] if isinstance(frames, np.ndarray) else list(frames)
    base = DetectorConfig(persist=persist, warmup=warmup, release=release, confirm=confirm)
    rs = []
    for fr in parts:
        diag, _ = log_guard(params, dt, base, False, *fit).run(fr)
        if diag.shape[0] - warmup >= max(10, persist):
            rs.append(diag[warmup:, DIAG.ratio])
    if not rs:
        raise ValueError("the calibration part of the nominal stretch is too short for the detector")
    r_all = np.concatenate(rs)
    seen = r_all.sum(axis=0) > 0
    nominal = np.where(seen, r_all.mean(axis=0), 1.0)
    nominal = np.where(nominal > 0, nominal, 1.0)
    per_s = max(1, int(round(1.0 / dt)))
    blocks = []
    for r in rs:
        ratio = r / nominal
        held = np.lib.stride_tricks.sliding_window_view(ratio, persist, axis=0).min(axis=-1)
        m = held.shape[0] // per_s
        blocks.append(held[: m * per_s].reshape(m, per_s, -1).max(axis=1) if m else held.max(axis=0, keepdims=True))
    maxima = np.concatenate(blocks)
    rate = fa_per_hour / 3600.0 / len(GROUPS)
    thr, ev = [], {}
    for k, name in enumerate(GROUPS):
        if not seen[k]:
            thr.append(1e30)
            ev[name] = {"unused": True}
            continue
        x, e = tail_threshold(maxima[:, k], rate)
        thr.append(max(x, 1.0 + 1e-6))
        ev[name] = e
    d = DetectorConfig(nominal=tuple(float(v) for v in nominal), threshold=tuple(float(v) for v in thr),
                       persist=persist, warmup=warmup, release=release, confirm=confirm)
    return d, {"seconds": float(sum(b.shape[0] for b in blocks)), "evidence": ev}


@dataclass(frozen=True)
class LogDetector:
    """A detector calibrated on logs (the ``[log_detector]`` table of a vehicle file)."""

    rate_hz: float
    nominal: Tuple[float, ...]
    threshold: Tuple[float, ...]
    window: int = 7
    persist: int = 3
    warmup_s: float = 2.0
    release_s: float = 0.2
    confirm_s: float = 0.05
    imu_confirm_s: float = 0.3
    seconds: float = 0.0
    false_alarms_per_hour: float = 0.01
    #: the flight it vouches for: the calibration's largest tilt (rad) and motor-command
    #: spread over 1 s, times the envelope margin (imuguard.logs.judged.envelope)
    envelope: Tuple[float, float] = (float("inf"), float("inf"))
    logs: Tuple[str, ...] = ()

    def detector(self, dt: float) -> DetectorConfig:
        """The detector at a tick of ``dt`` s."""
        ticks = lambda s: max(1, int(round(s / dt)))  # noqa: E731
        return DetectorConfig(nominal=self.nominal, threshold=self.threshold, persist=self.persist,
                              warmup=ticks(self.warmup_s), release=ticks(self.release_s), confirm=ticks(self.confirm_s),
                              imu_confirm=ticks(self.imu_confirm_s) if self.imu_confirm_s > 0 else 0)

    def fits(self, rate_hz: float) -> bool:
        return abs(rate_hz - self.rate_hz) <= RATE_TOLERANCE * self.rate_hz

    @classmethod
    def from_table(cls, d: Mapping[str, object], source: str = "") -> "LogDetector":
        try:
            out = cls(rate_hz=float(d["rate_hz"]), nominal=tuple(float(x) for x in d["nominal"]),
                      threshold=tuple(float(x) for x in d["threshold"]),
                      **{f.name: (tuple(d[f.name]) if f.name == "logs" else tuple(float(x) for x in d[f.name])
                                 if f.name == "envelope" else type(f.default)(d[f.name]))
                         for f in dataclasses.fields(cls) if f.name not in ("rate_hz", "nominal", "threshold")
                         and f.name in d})
        except (KeyError, TypeError, ValueError) as e:
            raise ValueError(f"{source}: [log_detector] is not a log-calibrated detector ({type(e).__name__}: {e})") from None
        if len(out.nominal) != len(GROUPS) or len(out.threshold) != len(GROUPS):
            raise ValueError(f"{source}: [log_detector] nominal and threshold need {len(GROUPS)} values each")
        return out

    def to_toml(self) -> str:
        def arr(v):
            return "[" + ", ".join(f"{x:.6g}" for x in v) + "]"

        logs = ", ".join('"' + s.replace("\\", "/").replace('"', "'") + '"' for s in self.logs)
        return "\n".join([
            "[log_detector]",
            "# Calibrated by imuguard calibrate --from-logs (imuguard.logs.fleet) on the judged stretches of",
            f"# {len(self.logs)} flight(s), {self.seconds:.0f} s in all; target {self.false_alarms_per_hour:g} "
            "false alarms per flight hour.",
            f"# Per group: {', '.join(GROUPS)}.",
            f"rate_hz = {self.rate_hz:.6g}  # Hz; the logs' IMU rate (used on logs within "
            f"{100 * RATE_TOLERANCE:.0f} % of it)",
            f"nominal = {arr(self.nominal)}  # m^2, rad^2, rad^2, (rad/s)^2, rad^2; mean squared innovation",
            f"threshold = {arr(self.threshold)}  # ratio to nominal; pooled peaks-over-threshold fit",
            f"window = {self.window}  # position samples; the recovery's and cross-check's fit window",
            f"persist = {self.persist}  # ticks over threshold",
            f"warmup_s = {self.warmup_s:g}  # s",
            f"release_s = {self.release_s:g}  # s",
            f"confirm_s = {self.confirm_s:g}  # s",
            f"imu_confirm_s = {self.imu_confirm_s:g}  # s; a lone rates (or heading) anomaly lasts this long to isolate",
            f"seconds = {self.seconds:.1f}  # s of judged flight calibrated on",
            f"false_alarms_per_hour = {self.false_alarms_per_hour:g}  # 1/h",
            f"envelope = {arr(self.envelope)}  # rad, -; largest tilt and motor-command spread judged (with margin)",
            f"logs = [{logs}]",
            "",
        ])


__all__ = ["LogDetector", "RATE_TOLERANCE", "log_guard", "online_calibration", "detector_calibration"]
