"""Type stubs of the compiled core (``crates/imuguard_py``). Arrays are float64 unless noted;
conventions: SI, NED/FRD, ZYX Euler, state ``[x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]``."""

from typing import Any, Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

__version__: str
WINDOW_CAPACITY: int
#: The row layouts: {name: [(field, first column, width), ...]} (see imuguard.layout).
LAYOUTS: Dict[str, List[Tuple[str, int, int]]]
#: imuguard_core::RecoveryConfig::default(): gains, yaw_gains, window, max_span_s, min_specific_force.
RECOVERY_DEFAULTS: Dict[str, Any]
#: The frame's fresh bits (and the faults/stale diagnostics' bits) by name.
FRESH: Dict[str, int]
#: The names of the sensor codes 1, 2, 3 (0: none).
SENSORS: List[str]
RULES: List[str]
HEALTH_REASONS: List[str]
FIT_CAPACITY: int
#: The long-window heading test learns the gyro's heading bias this long from the first compass sample, s.
HEADING_DRIFT_LEARN_S: float
#: The INS step test is silent this long after the first position fix (its attitude and filter settle), s.
INS_SETTLE_S: float
#: The INS step test watches this long after its first crossing before it names a sensor, s.
INS_HOLD_S: float

_F = npt.NDArray[np.float64]

def attitude_from_thrust(
    thrust: _F, yaw: _F
) -> Tuple[_F, _F, npt.NDArray[np.bool_]]: ...
def accel_from_positions(
    t: _F, p: _F, window: int, max_span_s: float
) -> Dict[str, np.ndarray]: ...
def recover_attitude(
    t: _F,
    p: _F,
    yaw: _F,
    window: int,
    max_span_s: float,
    gravity: float,
    min_specific_force: float,
) -> Dict[str, np.ndarray]: ...
def propagate(params: Any, dt: float, x0: _F, u: _F) -> _F: ...
def calibrate(
    params: Any,
    config: Any,
    u: _F,
    z: _F,
    fresh: npt.NDArray[np.uint16],
    min_excitation: float,
) -> Tuple[Dict[str, Any], int, List[float], List[int]]: ...
def hover_command(params: Any) -> float: ...
def validate_params(params: Any) -> None: ...
def wind_filter_block(a: _F, b: _F, c: _F, x: _F, noise: _F) -> _F: ...

class Svsf:
    def __init__(self, params: Any, config: Any) -> None: ...
    def step(
        self,
        u: Tuple[float, float, float, float],
        z: Tuple[float, ...],
        fresh: int,
    ) -> Tuple[int, int, int]: ...
    def reset(self, x0: Tuple[float, ...]) -> None: ...
    def run(
        self, u: _F, z: _F, fresh: npt.NDArray[np.uint16]
    ) -> Dict[str, np.ndarray]: ...
    @property
    def x_post(self) -> List[float]: ...
    @property
    def x_prior(self) -> List[float]: ...
    @property
    def e_prior(self) -> List[float]: ...
    @property
    def e_post(self) -> List[float]: ...
    @property
    def residual(self) -> List[float]: ...
    @property
    def residual_counts(self) -> List[int]: ...
    @property
    def ch(self) -> List[float]: ...
    @property
    def param_deviation(self) -> List[float]: ...
    @property
    def relative_deviation(self) -> List[float]: ...

class Fleet:
    """Batch of truth vehicles; state (N, 17): p, v (NED), q (w, x, y, z), omega (FRD), rotors."""

    def __init__(self, specs: List[Any]) -> None: ...
    def __len__(self) -> int: ...
    def hover_commands(self) -> List[float]: ...
    def step(
        self,
        x: _F,
        u: _F,
        wind: _F,
        dt: float,
        sf: _F,
        ground: npt.NDArray[np.bool_],
        impact: _F,
    ) -> None: ...

class Sim:
    """Batch of closed loops; see imuguard.sim for the data flow."""

    def __init__(
        self,
        truth: List[Any],
        model: List[Any],
        sensors: List[Any],
        gains: Any,
        dt: float,
        p0: _F,
        yaw0: _F,
        seeds: List[int],
    ) -> None: ...
    def __len__(self) -> int: ...
    def physics(self, wind: _F, bus: _F, truth: _F) -> None: ...
    def set_efficiency(self, eff: _F) -> None: ...
    def set_model_efficiency(self, eff: _F) -> None: ...
    def control(self, bus: _F, reference: _F, feedback: _F, out: _F) -> None: ...
    def set_attacks(
        self, attacks: List[List[Tuple[int, int, float, float, int, List[float]]]], seeds: List[int]
    ) -> None: ...
    def impact_time(self) -> List[float]: ...
    def run_block(
        self,
        k0: int,
        wind: _F,
        reference: _F,
        record: _F,
        ticks: int,
        record_every: int,
        guard: Optional[Guard] = None,
        reallocate: bool = False,
        diag: Optional[_F] = None,
    ) -> None: ...

class RotorpySim:
    """RotorPy's closed loop with the guard, compiled (quadsim::rotorpy); see
    imuguard.rotorpy.engine."""

    def __init__(
        self,
        vehicle: Dict[str, Any],
        controller: Dict[str, Any],
        imu: Dict[str, Any],
        mocap: Dict[str, Any],
        engine: Dict[str, Any],
        attacks: List[Tuple[int, int, float, float, int, List[float]]],
        seed: int,
    ) -> None: ...
    def normals_needed(self, k0: int, k: int) -> int: ...
    def impact_time(self) -> float: ...
    def run_block(
        self,
        k0: int,
        wind: _F,
        reference: _F,
        normals: _F,
        record: _F,
        ticks: int,
        record_every: int,
        guard: Optional[Guard] = None,
        diag: Optional[_F] = None,
        stop_at_crash: bool = True,
    ) -> Tuple[int, int, bool]: ...

class Recovery:
    """Batch of flight recoveries (imuguard_core::recovery)."""

    def __init__(self, params: List[Any], mode: str, settings: Any, dt: float) -> None: ...
    def start(
        self,
        mask: npt.NDArray[np.bool_],
        t: float,
        attitude: _F,
        rates: _F,
        rotor: _F,
    ) -> None: ...
    def stop(self) -> None: ...
    def step(self, t: float, bus: _F, u: _F, feedback: _F) -> None: ...

class Guard:
    """Batch of guards (imuguard_core::guard): estimator -> detector -> recovery, per tick."""

    def __init__(self, params: List[Any], config: Any, attitude_rate_hz: float) -> None: ...
    def __len__(self) -> int: ...
    def step(self, t: float, bus: _F, out: _F, feedback: _F, diag: _F) -> None: ...
    def run(self, frames: _F) -> Tuple[_F, _F]: ...
    def isolated(self) -> List[Optional[str]]: ...
    def first_detection_time(self) -> List[Optional[float]]: ...
    def isolation_time(self) -> List[Optional[float]]: ...
    def isolated_motor(self) -> List[Optional[Tuple[int, float]]]: ...
    def recovery_active_from(self) -> List[Optional[float]]: ...
    def diagnostics(self, i: int = 0) -> Dict[str, Any]: ...
    def reset(self) -> None: ...
