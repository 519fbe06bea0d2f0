"""Flight recovery in the simulator's loop (Rust `imuguard_core::recovery`).

:class:`OracleRecovery` hands the controller the recovered attitude and rates from a known
time on, as if a perfect detector had isolated the IMU then. It tests the recovery alone;
deciding *when* to switch is the guard's job (the detector). Modes: ``paper`` (the paper's
plain recovery) and ``observer`` (our delay-compensated model observer); see
docs/recovery.md.
"""

from __future__ import annotations

import numpy as np

from .. import _core
from ..attitude import RecoveryConfig
from ..layout import BUS, CONTROL, FEEDBACK
from ..vehicles import Preset, load_preset

MODES = ("paper", "observer")


class OracleRecovery:
    """``simulate(..., override=OracleRecovery(...))``: recovery from ``onset`` (s) on."""

    def __init__(self, vehicle="paper", n: int = 1, mode: str = "observer", onset: float = 0.0,
                 settings: RecoveryConfig = RecoveryConfig()) -> None:
        if mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
        preset = vehicle if isinstance(vehicle, Preset) else load_preset(vehicle)
        params = preset.model_params()
        self.rec = _core.Recovery([params] * n, mode, settings, 1e-3)
        self.n, self.onset, self.mode = n, float(onset), mode
        self.started = False
        self.feedback = np.zeros((n, FEEDBACK.width))
        self.last_gyro = np.zeros((n, 3))
        self.active_from = None

    def __call__(self, t, bus, out):
        if not self.started and t >= self.onset:
            # Start from the last trusted readings (the tick before the onset).
            self.rec.start(np.ones(self.n, bool), t, np.ascontiguousarray(out[:, CONTROL.fused]),
                           self.last_gyro, np.ascontiguousarray(out[:, CONTROL.u]))
            self.started = True
            self.active_from = t
        if not self.started:
            self.last_gyro = bus[:, BUS.gyro].copy()
        self.rec.step(t, bus, np.ascontiguousarray(out[:, CONTROL.u]), self.feedback)
        return self.feedback if self.started else None
