"""The settings of a log replay (:class:`ReplayConfig`), shared by the replay, the judged
stretches and the calibration across flights. Units: SI, s."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Tuple


@dataclass(frozen=True)
class ReplayConfig:
    """Settings of a replay. ``nominal``: the nominal stretch (s, from the record's start);
    None finds the airborne stretch. Its first ``calibration_fraction`` calibrates, the rest
    is held out for the false-alarm count. ``vehicle``: the preset whose model the online
    calibration starts from."""

    vehicle: str = "f450"
    nominal: Optional[Tuple[float, float]] = None
    calibration_fraction: float = field(default=0.5, metadata={"unit": "-"})
    #: fit windows (position samples) the attitude calibration chooses from
    windows: Tuple[int, ...] = (5, 7, 9, 11)
    #: rotor-drag coefficient per unit mass allowed to the attitude calibration, 1/s
    drag_range: Tuple[float, float] = field(default=(0.0, 1.5), metadata={"unit": "1/s"})
    #: a constant wind is fitted only on calibration parts at least this long (on short
    #: stretches of steady flight drag and wind cannot be told apart), s
    wind_min_s: float = field(default=60.0, metadata={"unit": "s"})
    max_span_s: float = field(default=1.5, metadata={"unit": "s"})
    false_alarms_per_hour: float = field(default=0.01, metadata={"unit": "1/h"})
    persist: int = field(default=3, metadata={"unit": "ticks"})
    #: counts of the detector in seconds (converted to ticks at the log's rate)
    warmup_s: float = field(default=2.0, metadata={"unit": "s"})
    release_s: float = field(default=0.2, metadata={"unit": "s"})
    confirm_s: float = field(default=0.05, metadata={"unit": "s"})
    #: a rates anomaly without roll/pitch or cross-check agreement (and a heading anomaly)
    #: must last this long to isolate the IMU (the compass): on a log the model's torque
    #: prediction is crude, and its misfit comes and goes with the manoeuvre, while a broken
    #: gyro stays broken (DetectorConfig.imu_confirm), s
    imu_confirm_s: float = field(default=0.3, metadata={"unit": "s"})
    #: below this mean motor command (averaged over 1 s) the vehicle counts as on the ground
    airborne_command: float = field(default=0.25, metadata={"unit": "-"})
    #: beyond this tilt of the log's own attitude the flight is no longer nominal (from the
    #: first such sample after take-off on)
    max_tilt_deg: float = field(default=45.0, metadata={"unit": "deg"})
    #: trimmed from each end of the airborne stretch (take-off and landing transients), s
    margin_s: float = field(default=3.0, metadata={"unit": "s"})
    #: the detector is calibrated only on at least this much nominal flight after its warm-up, s
    min_calibration_s: float = field(default=20.0, metadata={"unit": "s"})
    #: the guard judges only logs whose IMU streams at least this fast (the model's rate
    #: prediction integrates between samples), Hz
    min_imu_hz: float = field(default=20.0, metadata={"unit": "Hz"})
    #: a moment is judged only with an IMU sample within this much of it, s
    imu_gap_s: float = field(default=0.25, metadata={"unit": "s"})
    #: ... with a valid position fix within this much of it (or 3 position periods), s
    position_gap_s: float = field(default=1.0, metadata={"unit": "s"})
    #: ... with an attitude and a heading sample within this much of it, s
    attitude_gap_s: float = field(default=1.0, metadata={"unit": "s"})
    #: moments flown harder than the calibration was (the log's tilt or the motor-command
    #: spread over 1 s beyond this times the calibration's largest) are not judged
    envelope_margin: float = field(default=1.25, metadata={"unit": "-"})
    #: calibrate on this log even when the vehicle file has a ``[log_detector]`` table
    self_calibrate: bool = False

    def __post_init__(self) -> None:
        if not 0.05 <= self.calibration_fraction <= 1.0:
            raise ValueError(f"calibration_fraction must be in [0.05, 1], got {self.calibration_fraction!r}")
        if self.nominal is not None:
            a, b = self.nominal
            if not (math.isfinite(a) and math.isfinite(b) and b > a):
                raise ValueError(f"nominal must be (t0, t1) with t1 > t0, got {self.nominal!r}")
        if not self.windows or any(not (3 <= w <= 16) for w in self.windows):
            raise ValueError(f"windows must be fit windows of 3 to 16 samples, got {self.windows!r}")

    def calibration_end(self, t0: float, t1: float) -> float:
        """Where the calibration part of the nominal stretch ``[t0, t1]`` ends (s): after its
        first ``calibration_fraction``, and at least the warm-up plus ``min_calibration_s``
        (and 1 s of margin) in, so that a short flight calibrates on what the detector needs
        and is judged on the rest (never beyond ``t1``)."""
        need = self.warmup_s + self.min_calibration_s + 1.0
        return min(t1, t0 + max(self.calibration_fraction * (t1 - t0), need))


__all__ = ["ReplayConfig"]
