"""PX4 ULog files (``.ulg``, read with pyulog) into a :class:`FlightRecord`.

What comes from where (multi_id 0 of each topic):

- ``imu``: ``sensor_combined`` ``gyro_rad[0..2]`` (rad/s FRD) and ``accelerometer_m_s2[0..2]``
  (specific force FRD, about ``[0, 0, -9.8]`` at rest);
- ``attitude``: ``vehicle_attitude`` ``q[0..3]`` (Hamilton ``w, x, y, z``, FRD body to NED)
  as ZYX Euler angles;
- ``position``: ``vehicle_local_position`` ``x, y, z`` (m NED), without the samples its
  ``xy_valid`` / ``z_valid`` flags mark invalid: a position sample is three valid axes. A
  flag false in every sample (that axis is not aided in this log, e.g. no GPS) leaves no
  position stream; the record's ``invalid`` stretches say where and why;
- ``heading``: the yaw of ``vehicle_attitude`` (the EKF's, magnetometer-aided);
- ``motors``: one column per rotor (``CA_ROTOR_COUNT``, else the ``MAV_TYPE``'s rotor
  count, else 4): ``actuator_motors`` ``control[..]`` (0..1) when the log has it, else
  ``actuator_outputs`` ``output[..]`` PWM mapped to 0..1 with the log's PWM limits (on a
  VTOL, the outputs its ``VT_MOT_ID`` parameter names as the multicopter motors); when
  those are absent or zero in every sample, ``esc_status`` ``esc[i].esc_rpm`` divided by
  the largest RPM logged (thrust goes with the rotor speed squared, as a command's does in
  the model; the online calibration fits the scale).

Times are seconds from the earliest sample of those topics (``t0_log``: that time in s since
boot). Events: ``vehicle_status`` arming and navigation state changes and the logged
messages of warning level or worse.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
from pyulog import ULog

from .record import MAX_MOTORS, FlightRecord, Stream, invalid_runs, stream

#: the topics the reader uses (pyulog parses only these)
TOPICS = ("sensor_combined", "vehicle_attitude", "vehicle_local_position", "actuator_motors",
          "actuator_outputs", "esc_status", "vehicle_status")
#: rotors of the MAV_TYPE values of multirotors (MAVLink MAV_TYPE enum)
MAV_TYPE_ROTORS = {2: 4, 13: 6, 14: 8, 15: 3}
#: the layout assumed for a MAV_TYPE without a CA_ROTOR geometry (the X forms)
MAV_TYPE_LAYOUTS = {2: "x", 13: "hexa-x", 14: "octo-x"}
HEADING_NOTE = ("heading: the yaw of vehicle_attitude (the EKF's, magnetometer-aided); "
                "the raw magnetometer is not used")
#: pyulog's names of the log levels kept as events
WARNING_OR_WORSE = ("EMERGENCY", "ALERT", "CRITICAL", "ERROR", "WARNING")
#: PWM limits when the log has no usable parameters (us)
DEFAULT_PWM = (1000.0, 2000.0)
#: MAV_TYPE values of VTOL airframes
VTOL_MAV_TYPES = range(19, 26)
META_KEYS = ("sys_name", "ver_hw", "ver_sw", "ver_sw_branch", "sys_os_name")


def quat_to_euler(q) -> np.ndarray:
    """ZYX Euler angles ``(roll, pitch, yaw)`` (N, 3) in rad from Hamilton quaternions
    ``(w, x, y, z)`` (N, 4) rotating body to world (normalised first; a zero quaternion gives
    NaN)."""
    q = np.asarray(q, dtype=np.float64).reshape(-1, 4)
    with np.errstate(invalid="ignore", divide="ignore"):
        q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.column_stack((roll, pitch, yaw))


def _topic(ulog: ULog, name: str, multi_id: int = 0) -> Optional[Dict[str, np.ndarray]]:
    for d in ulog.data_list:
        if d.name == name and d.multi_id == multi_id:
            return d.data
    return None


def _columns(data: Dict[str, np.ndarray], name: str, idx: Sequence[int]) -> np.ndarray:
    """Fields ``name[i]`` for i in ``idx`` as an (N, len(idx)) float array (KeyError naming
    the first missing field)."""
    return np.column_stack([np.asarray(data[f"{name}[{i}]"], dtype=np.float64) for i in idx])


def _timestamps(data: Dict[str, np.ndarray]) -> Tuple[np.ndarray, np.ndarray]:
    """Times (s since boot) of a topic's samples and the mask of those with a set (> 0)
    timestamp."""
    ts = np.asarray(data["timestamp"], dtype=np.float64)
    return ts * 1e-6, ts > 0


def _span(idx: Sequence[int]) -> str:
    """``"0..3"`` for consecutive indices, else ``"0,2,4,6"``."""
    idx = list(idx)
    if idx == list(range(idx[0], idx[0] + len(idx))):
        return f"{idx[0]}..{idx[-1]}"
    return ",".join(map(str, idx))


def _param(params: Dict[str, float], name: str) -> Optional[float]:
    v = params.get(name)
    return float(v) if v is not None and float(v) > 0 else None


def _pwm_limits(params: Dict[str, float], channels: Sequence[int]) -> Tuple[np.ndarray, np.ndarray, str]:
    """Per-channel PWM (min, max) for the 1-based ``channels`` and a description: the
    channel's own ``PWM_MAIN_MINn``/``PWM_MAIN_MAXn`` when set (> 0), else the global
    ``PWM_MAIN_MIN``/``PWM_MAIN_MAX``, else ``PWM_MIN``/``PWM_MAX``, else 1000/2000."""
    lo, hi, src = DEFAULT_PWM[0], DEFAULT_PWM[1], "default 1000/2000 us (no PWM limits in the parameters)"
    for a, b in (("PWM_MAIN_MIN", "PWM_MAIN_MAX"), ("PWM_MIN", "PWM_MAX")):
        pa, pb = _param(params, a), _param(params, b)
        if pa is not None and pb is not None and pb > pa:
            lo, hi, src = pa, pb, f"{a}/{b} = {pa:g}/{pb:g} us"
            break
    mins, maxs, own = [], [], []
    for c in channels:
        cmin, cmax = _param(params, f"PWM_MAIN_MIN{c}"), _param(params, f"PWM_MAIN_MAX{c}")
        mn, mx = cmin or lo, cmax or hi
        if mx <= mn:
            mn, mx = lo, hi
        elif cmin is not None or cmax is not None:
            own.append(f"channel {c}: {mn:g}/{mx:g}")
        mins.append(mn)
        maxs.append(mx)
    if own:
        src += " (own PWM_MAIN_MINn/MAXn: " + ", ".join(own) + ")"
    return np.asarray(mins), np.asarray(maxs), src


def _vtol_motor_channels(ulog: ULog, status: Optional[Dict[str, np.ndarray]]) -> Optional[List[int]]:
    """The 1-based output channels of a VTOL's multicopter motors from ``VT_MOT_ID`` (digits,
    e.g. 5678), or None when the vehicle is not a VTOL or the parameter does not name four."""
    params = ulog.initial_parameters
    is_vtol = int(params.get("MAV_TYPE", 0) or 0) in VTOL_MAV_TYPES
    if status is not None and "is_vtol" in status:
        is_vtol = is_vtol or bool(np.any(np.asarray(status["is_vtol"]) != 0))
    mot_id = int(params.get("VT_MOT_ID", 0) or 0)
    digits = [int(c) for c in str(mot_id)] if mot_id > 0 else []
    if not is_vtol or len(digits) < 4 or not all(1 <= c <= 16 for c in digits[:4]):
        return None
    return digits[:4]


def _read(path: Path) -> Tuple[ULog, List[str]]:
    """Parse the file with pyulog (only :data:`TOPICS`), its console output captured.
    Raises ValueError for anything pyulog cannot parse."""
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            ulog = ULog(str(path), list(TOPICS))
    except Exception as e:  # pyulog raises ULogException, struct/Unicode/Index errors...
        raise ValueError(f"{path}: not a readable ULog file ({type(e).__name__}: {e})") from e
    said = list(dict.fromkeys(line.strip() for line in out.getvalue().splitlines() if line.strip()))
    return ulog, said


_Built = Tuple[np.ndarray, Dict[str, np.ndarray], str, List[str]]  # times since boot, values, source, notes


def _imu(ulog: ULog) -> Optional[_Built]:
    d = _topic(ulog, "sensor_combined")
    if d is None:
        return None
    values = {"gyro": _columns(d, "gyro_rad", range(3)), "accel": _columns(d, "accelerometer_m_s2", range(3))}
    return _timestamps(d), values, "sensor_combined gyro_rad[0..2], accelerometer_m_s2[0..2]", []


def _attitude(ulog: ULog) -> Optional[_Built]:
    d = _topic(ulog, "vehicle_attitude")
    if d is None:
        return None
    return _timestamps(d), {"euler": quat_to_euler(_columns(d, "q", range(4)))}, \
        "vehicle_attitude q[0..3] -> ZYX Euler", []


def _position(ulog: ULog, invalid: List[Tuple[str, float, float, str]]) -> Optional[_Built]:
    """The position; ``invalid`` gains the stretches the flags mark invalid (s since boot)."""
    d = _topic(ulog, "vehicle_local_position")
    if d is None:
        return None
    t, stamped = _timestamps(d)
    p = np.column_stack([np.asarray(d[k], dtype=np.float64) for k in ("x", "y", "z")])
    notes, ok = [], np.ones(t.size, bool)
    for flag, axes in (("xy_valid", "x, y"), ("z_valid", "z")):
        if flag not in d:
            continue
        valid = np.asarray(d[flag]) != 0
        if not valid.any():
            notes.append(f"position: {flag} is false in every sample ({axes} not aided in this log): "
                         "no position sample; nothing position-based runs on this log")
        elif not valid.all():
            notes.append(f"position: dropped {int((~valid).sum())} of {valid.size} samples with {flag} false")
        invalid.extend(invalid_runs(t[stamped], valid[stamped], "position", f"{flag} false ({axes} not aided)"))
        ok &= valid
    return (t[ok], stamped[ok]), {"p": p[ok]}, "vehicle_local_position x, y, z", notes


def rotor_table(params) -> Optional[list]:
    """The control-allocation geometry ``CA_ROTORn_PX, _PY, _KM, _CT`` as custom-layout rows
    ``(x m, y m, spin, thrust_scale, torque_scale)`` in PX4 motor order (spin from the sign of
    ``KM``, positive counter-clockwise; scales relative to rotor 0), or None without it."""
    n = int(params.get("CA_ROTOR_COUNT", 0) or 0)
    keys = [f"CA_ROTOR{i}_{k}" for i in range(n) for k in ("PX", "PY", "KM")]
    if not 3 <= n <= 8 or any(k not in params for k in keys):
        return None
    ct0 = float(params.get("CA_ROTOR0_CT", 1.0) or 1.0)
    km0 = abs(float(params["CA_ROTOR0_KM"])) or 1.0
    rows = []
    for i in range(n):
        km = float(params[f"CA_ROTOR{i}_KM"])
        ct = float(params.get(f"CA_ROTOR{i}_CT", ct0) or ct0)
        rows.append((float(params[f"CA_ROTOR{i}_PX"]), float(params[f"CA_ROTOR{i}_PY"]),
                     1.0 if km > 0 else -1.0, ct / ct0, abs(km) / km0))
    return rows


def _rotor_count(ulog: ULog) -> Tuple[int, str]:
    """The vehicle's rotors and where the count came from."""
    params = ulog.initial_parameters
    n = int(params.get("CA_ROTOR_COUNT", 0) or 0)
    if 1 <= n <= MAX_MOTORS:
        return n, f"CA_ROTOR_COUNT {n}"
    mav = int(params.get("MAV_TYPE", 0) or 0)
    if mav in MAV_TYPE_ROTORS:
        return MAV_TYPE_ROTORS[mav], f"MAV_TYPE {mav}"
    return 4, "4 (no CA_ROTOR_COUNT or multirotor MAV_TYPE in the parameters)"


def _esc_rpm(ulog: ULog, n: int) -> Optional[_Built]:
    d = _topic(ulog, "esc_status")
    if d is None or not all(f"esc[{i}].esc_rpm" in d for i in range(n)):
        return None
    rpm = np.abs(np.column_stack([np.asarray(d[f"esc[{i}].esc_rpm"], dtype=np.float64) for i in range(n)]))
    top = float(np.nanmax(rpm)) if rpm.size else 0.0
    if not top > 0:
        return None
    note = (f"motors: esc_status esc[0..{n - 1}].esc_rpm divided by the largest RPM logged ({top:g}); "
            "the actuator outputs are absent or zero")
    return _timestamps(d), {"u": np.clip(rpm / top, 0.0, 1.0)}, f"esc_status esc[0..{n - 1}].esc_rpm", [note]


def _motors(ulog: ULog, status: Optional[Dict[str, np.ndarray]], said: List[str]) -> Optional[_Built]:
    """The motor stream; without one, ``said`` gains the notes of why."""
    notes: List[str] = []
    n, counted = _rotor_count(ulog)
    d = _topic(ulog, "actuator_motors")
    cols = f"control[0..{n - 1}]"
    if d is not None and all(f"control[{i}]" in d for i in range(n)):
        u = _columns(d, "control", range(n))
        stopped = ~np.isfinite(u)
        if np.any(np.where(stopped, 0.0, u) > 0):
            notes.append(f"motors: actuator_motors {cols} (already 0..1; rotors: {counted}), NaN (motor stopped) "
                         "as 0" + (f" in {int(stopped.any(axis=1).sum())} samples" if stopped.any() else ""))
            return (_timestamps(d), {"u": np.clip(np.where(stopped, 0.0, u), 0.0, 1.0)},
                    f"actuator_motors {cols}", notes)
        notes.append(f"motors: actuator_motors {cols} is zero in every sample")
    elif d is not None:
        notes.append(f"motors: actuator_motors has no {cols}; actuator_outputs used instead")
    d = _topic(ulog, "actuator_outputs")
    if d is not None:
        vtol = _vtol_motor_channels(ulog, status)
        channels = vtol or list(range(1, n + 1))
        fields = f"output[{_span([c - 1 for c in channels])}]"
        pwm = _columns(d, "output", [c - 1 for c in channels])
        if np.any(pwm > 0):
            lo, hi, how = _pwm_limits(ulog.initial_parameters, channels)
            why = f" (a VTOL: VT_MOT_ID {''.join(map(str, channels))} names these its multicopter motors)" if vtol else ""
            notes.append(f"motors: actuator_outputs (multi_id 0) {fields}{why} PWM mapped (pwm - min)/(max - min) "
                         f"clipped to [0, 1] with {how}; PWM seen {pwm.min():g}..{pwm.max():g} us; rotors: {counted}")
            return (_timestamps(d), {"u": np.clip((pwm - lo) / (hi - lo), 0.0, 1.0)},
                    f"actuator_outputs {fields} PWM", notes)
        notes.append(f"motors: actuator_outputs {fields} is zero in every sample")
    esc = _esc_rpm(ulog, n)
    if esc is not None:
        esc[3][:0] = notes
        return esc
    if notes:
        said.extend(notes + ["motors: no esc_status RPM either; no motors stream"])
    return None


def _events(ulog: ULog, status: Optional[Dict[str, np.ndarray]], t0: float) -> List[Tuple[float, str]]:
    events: List[Tuple[float, str]] = []
    if status is not None and "timestamp" in status:
        ts = np.asarray(status["timestamp"], dtype=np.float64) * 1e-6 - t0
        for field in ("arming_state", "nav_state"):
            v = np.asarray(status.get(field, []))
            if v.size != ts.size or not v.size:
                continue
            change = np.concatenate(([True], v[1:] != v[:-1]))
            events += [(float(ts[i]), f"{field} {int(v[i])}") for i in np.nonzero(change)[0]]
    for m in getattr(ulog, "logged_messages", []):
        level = m.log_level_str()
        if level in WARNING_OR_WORSE:
            events.append((float(m.timestamp) * 1e-6 - t0, f"{level}: {m.message}"))
    events.sort(key=lambda e: e[0])
    return events


def read_ulog(path) -> FlightRecord:
    """Read a PX4 ULog file (module docstring for the mapping). Raises ``FileNotFoundError``
    for a missing file and ``ValueError`` starting with the path for a file pyulog cannot
    read or one without data for any of the streams; a truncated file pyulog reads in part
    gives what it read, with a note."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such file")
    if not path.is_file():
        raise ValueError(f"{path}: not a readable ULog file (not a regular file)")
    ulog, said = _read(path)
    corrupt = bool(getattr(ulog, "file_corruption", False))
    notes: List[str] = []
    if corrupt:
        notes.append("file: corrupt or truncated; pyulog read it up to the damage and the streams hold what it read"
                     + (f" (pyulog: {'; '.join(said[:3])})" if said else ""))
    drops = getattr(ulog, "dropouts", [])
    if drops:
        total = sum(int(getattr(d, "duration", 0)) for d in drops)
        notes.append(f"file: {len(drops)} logger dropouts, {total} ms in all (gaps in every topic)")

    status = _topic(ulog, "vehicle_status")
    invalid: List[Tuple[str, float, float, str]] = []
    builders = (("imu", "sensor_combined", lambda: _imu(ulog)),
                ("attitude", "vehicle_attitude", lambda: _attitude(ulog)),
                ("position", "vehicle_local_position", lambda: _position(ulog, invalid)),
                ("motors", "actuator_motors, actuator_outputs or esc_status", lambda: _motors(ulog, status, notes)))
    raw: Dict[str, Tuple[np.ndarray, Dict[str, np.ndarray], str]] = {}
    for name, topic, build in builders:
        try:
            built = build()
        except (KeyError, IndexError, TypeError, ValueError) as e:
            notes.append(f"{name}: topic {topic} unusable ({type(e).__name__}: {e}); no {name} stream")
            continue
        if built is None:
            notes.append(f"{name}: topic {topic} not in the log; no {name} stream")
            continue
        (t, stamped), values, source, said_here = built
        notes += said_here
        if not stamped.all():
            notes.append(f"{name}: dropped {int((~stamped).sum())} samples of {source.split()[0]} with no timestamp")
        if not stamped.any():
            if name != "position" or not invalid:
                notes.append(f"{name}: {source.split()[0]} has no samples; no {name} stream")
            continue
        raw[name] = (t[stamped], {k: v[stamped] for k, v in values.items()}, source)
    if "attitude" in raw:
        t, values, _ = raw["attitude"]
        raw["heading"] = (t, {"yaw": values["euler"][:, 2]}, "vehicle_attitude q[0..3] -> yaw")
        notes.append(HEADING_NOTE)
    else:
        notes.append("heading: no vehicle_attitude, so no heading (the raw magnetometer is not used)")

    if not raw:
        raise ValueError(f"{path}: not a readable ULog file: no data for any of {', '.join(TOPICS[:5])}"
                         + (" (corrupt or truncated)" if corrupt else ""))
    t0 = min(float(t[0]) for t, _, _ in raw.values())
    streams: Dict[str, Stream] = {name: stream(t - t0, source=src, **vals) for name, (t, vals, src) in raw.items()}
    if status is None:
        notes.append("events: topic vehicle_status not in the log; no arming or navigation state events")
    try:
        events = _events(ulog, status, t0)
    except (KeyError, IndexError, TypeError, ValueError, AttributeError) as e:
        events = []
        notes.append(f"events: unreadable ({type(e).__name__}: {e})")
    info = getattr(ulog, "msg_info_dict", {}) or {}
    meta = {k: str(info[k]) for k in META_KEYS if k in info}
    table = rotor_table(ulog.initial_parameters)
    if table is not None:
        meta["layout"] = "custom"  # the CA_ROTORn_* geometry, exact
        meta["rotors"] = json.dumps(table)
    else:
        mav = int(ulog.initial_parameters.get("MAV_TYPE", 0) or 0)
        if mav in MAV_TYPE_LAYOUTS:
            meta["layout"] = MAV_TYPE_LAYOUTS[mav]  # the X form assumed (the MAV_TYPE does not say)
    bad = tuple((k, a - t0, b - t0, why) for k, a, b, why in invalid)
    return FlightRecord(path=str(path), format="ulog", notes=tuple(notes), events=tuple(events),
                        t0_log=t0, meta=meta, invalid=bad, **streams).validated()


__all__ = ["read_ulog", "quat_to_euler", "HEADING_NOTE", "TOPICS"]
