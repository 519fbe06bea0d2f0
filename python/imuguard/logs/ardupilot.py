"""ArduPilot DataFlash logs (``.bin``, read with pymavlink) into a :class:`FlightRecord`.

What comes from where:

- ``imu``: ``IMU`` (the first IMU; in logs whose IMU messages carry an instance ``I``, the
  ``I == 0`` ones) ``GyrX/Y/Z`` rad/s and ``AccX/Y/Z`` m/s^2 (already FRD specific force);
- ``attitude``: ``ATT`` ``Roll, Pitch, Yaw`` in degrees, to rad and wrapped to (-pi, pi];
- ``position``: the EKF's local position ``PN, PE, PD`` (m NED) from ``EKF1``, ``NKF1`` or
  ``XKF1`` (core ``C == 0`` where the field exists), without the samples that have no GPS
  fix behind them (the latest ``GPS`` message older than 1 s or with ``Status < 3``, the
  horizontal position still exactly 0 before the EKF's origin is set, or the EKF's own status
  ``EKF4/NKF4/XKF4 SS`` without a good absolute horizontal position or GPS-glitching); without any EKF
  message, ``GPS`` fixes (``Status >= 3``) put in a local NED frame at the first fix (flat
  earth). The record's ``invalid`` stretches say what was dropped and why;
- ``heading``: the ``ATT`` yaw (the EKF's, magnetometer-aided);
- ``motors``: ``RCOU`` channels 1..n (``MOT`` ``Mot1..n`` in logs without ``RCOU``) PWM
  mapped to 0..1 with ``MOT_PWM_MIN/MAX`` (when > 0), else ``RC3_MIN/MAX``, else 1000/2000
  us; n is the frame's rotor count (``FRAME_CLASS``, else the ``Frame:`` message, else 4).
  ArduPilot's motor numbering is the record's order (quad X: 1 front right, 2 back left,
  3 front left, 4 back right).

Times come from ``TimeUS`` (us) or ``TimeMS`` (ms) since boot (for ``GPS``, whose ``TimeMS``
is the GPS time of week in old logs, from ``T`` ms or ``TimeUS``), as seconds from the first
IMU sample (or ATT without IMU); ``t0_log`` is that time since boot. Events (``MSG``,
``EV``, ``ERR``) take the time of the last timed message before them. In old logs whose
``ATT``/``MOT`` carry no time (ArduCopter 3.1), their times are pymavlink's message clock
shifted onto the boot clock of the timed messages, and each run of equal times is spread
evenly up to the next (a note says so). Events:
``MODE`` changes, ``ERR``, ``EV`` ids and ``MSG`` texts.
"""

from __future__ import annotations

import contextlib
import io
import math
import re
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import numpy as np
from pymavlink import mavutil

from .record import FlightRecord, Stream, invalid_runs, stream

HEADING_NOTE = ("heading: the yaw of ATT (the EKF's, magnetometer-aided); "
                "the raw magnetometer is not used")
#: the message types the reader asks pymavlink for
TYPES = ("IMU", "ATT", "EKF1", "NKF1", "XKF1", "EKF4", "NKF4", "XKF4", "GPS", "RCOU", "MOT", "PARM", "MODE", "ERR",
         "EV", "MSG")
#: the EKF status message of each EKF position message (its SS field: nav_filter_status bits)
EKF_STATUS = {"EKF1": "EKF4", "NKF1": "NKF4", "XKF1": "XKF4"}
#: nav_filter_status bits (AP_Nav_Common.h): horiz_pos_abs (a good absolute horizontal
#: position) and gps_glitching
SS_HORIZ_POS_ABS, SS_GPS_GLITCHING = 1 << 4, 1 << 14
#: rotors per ArduPilot FRAME_CLASS (1 quad, 2 hexa, 3 octa, 4 octa-quad, 5 Y6, 7 tri)
FRAME_CLASS_ROTORS = {1: 4, 2: 6, 3: 8, 4: 8, 5: 6, 7: 3}
#: rotors per the "Frame: ..." message of older firmware
FRAME_NAME_ROTORS = {"QUAD": 4, "HEXA": 6, "OCTA": 8, "OCTA_QUAD": 8, "Y6": 6, "TRI": 3}
#: the motor layout (imuguard.vehicles.LAYOUTS) of (FRAME_CLASS, FRAME_TYPE 0 plus / 1 X):
#: ArduPilot's AP_MotorsMatrix numbers these frames' motors as PX4's geometries do (quad X:
#: front right CCW, rear left CCW, front left CW, rear right CW; hexa X: right CW, left CCW,
#: ...), so the motor columns keep their order
FRAME_LAYOUTS = {(1, 0): "+", (1, 1): "x", (2, 0): "hexa+", (2, 1): "hexa-x", (3, 0): "octo+", (3, 1): "octo-x"}
#: a GPS message older than this gives no fix to the EKF position after it, s
GPS_STALE_S = 1.0
#: EKF local-position messages, in the order of preference when the log says nothing
EKF_TYPES = ("EKF1", "NKF1", "XKF1")
#: WGS-84 equatorial radius (m), for the local flat-earth frame around the first GPS fix
EARTH_RADIUS = 6378137.0
DEFAULT_PWM = (1000.0, 2000.0)
#: the boot message naming the board and its serial ("PX4v2 003A0027 34324708 31323533")
_BOARD = re.compile(r"^\S+ [0-9A-F]{8} [0-9A-F]{8} [0-9A-F]{8}$")
#: a binary DataFlash message starts with these two bytes; a text log with "FMT"
_HEAD = b"\xa3\x95"


def _not_dataflash(path: Path, why: str = "") -> ValueError:
    return ValueError(f"{path} has no IMU or ATT messages: not an ArduPilot DataFlash log"
                      + (f" ({why})" if why else ""))


def _wrap(a: np.ndarray) -> np.ndarray:
    """Angles (rad) wrapped to (-pi, pi]."""
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def _time(msg, mtype: str) -> Optional[float]:
    """The message's time since boot (s), or None when it has none."""
    if mtype == "GPS":
        t_ms = getattr(msg, "T", None)
        if t_ms is not None:
            return float(t_ms) * 1e-3
        t_us = getattr(msg, "TimeUS", None)
        return float(t_us) * 1e-6 if t_us is not None else None
    t_us = getattr(msg, "TimeUS", None)
    if t_us is not None:
        return float(t_us) * 1e-6
    t_ms = getattr(msg, "TimeMS", None)
    return float(t_ms) * 1e-3 if t_ms is not None else None


def _fields(msg, names) -> Optional[List[float]]:
    """The named fields as floats, or None when one is missing."""
    out = []
    for n in names:
        v = getattr(msg, n, None)
        if v is None:
            return None
        out.append(float(v))
    return out


class _Log:
    """What the reader keeps from one pass over the log."""

    def __init__(self) -> None:
        self.rows: Dict[str, List[List[float]]] = {k: [] for k in ("IMU", "ATT", "GPS", "RCOU", "MOT") + EKF_TYPES
                                                   + tuple(EKF_STATUS.values())}
        self.params: Dict[str, float] = {}
        self.events: List[Tuple[Optional[float], str]] = []
        self.messages: List[str] = []
        self.first_time: Optional[float] = None
        self.rcou_fields: Optional[Tuple[str, ...]] = None
        self.last_time: Optional[float] = None
        self.imu_instances = False
        self.mot_fields: Optional[Tuple[str, ...]] = None
        #: message types without a time field, timed by pymavlink's clock
        self.untimed: set = set()
        #: own time minus pymavlink's clock, of timed messages (for the untimed ones)
        self.offsets: List[float] = []

    def add(self, msg) -> None:
        mtype = msg.get_type()
        t = _time(msg, mtype)
        stamp = getattr(msg, "_timestamp", None)
        if t is not None and stamp is not None and len(self.offsets) < 2000:
            self.offsets.append(t - float(stamp))
        if t is None and mtype in ("ATT", "RCOU", "MOT") and stamp is not None:
            self.untimed.add(mtype)
            t = float(stamp)
        if t is not None and mtype != "GPS":
            self.last_time = t
            if self.first_time is None:
                self.first_time = t
        if mtype == "IMU":
            instance = getattr(msg, "I", None)
            self.imu_instances = self.imu_instances or instance is not None
            if instance not in (None, 0):
                return
            v = _fields(msg, ("GyrX", "GyrY", "GyrZ", "AccX", "AccY", "AccZ"))
            if v is not None and t is not None:
                self.rows["IMU"].append([t] + v)
        elif mtype == "ATT":
            v = _fields(msg, ("Roll", "Pitch", "Yaw"))
            if v is not None and t is not None:
                self.rows["ATT"].append([t] + v)
        elif mtype in EKF_TYPES:
            if getattr(msg, "C", 0) != 0:
                return
            v = _fields(msg, ("PN", "PE", "PD"))
            if v is not None and t is not None:
                self.rows[mtype].append([t] + v)
        elif mtype in EKF_STATUS.values():
            ss = getattr(msg, "SS", None)
            if getattr(msg, "C", 0) == 0 and ss is not None and t is not None:
                self.rows[mtype].append([t, float(ss)])
        elif mtype == "GPS":
            if getattr(msg, "I", 0) != 0:
                return
            v = _fields(msg, ("Status", "Lat", "Lng", "Alt"))
            if v is not None and t is not None:
                self.rows["GPS"].append([t] + v)
        elif mtype == "RCOU":
            if self.rcou_fields is None:
                self.rcou_fields = next((tuple(f"{p}{i}" for i in range(1, 9)) for p in ("Ch", "C")
                                         if getattr(msg, p + "1", None) is not None), None)
            v = _fields(msg, [f for f in (self.rcou_fields or ()) if getattr(msg, f, None) is not None])
            if v and t is not None:
                self.rows["RCOU"].append([t] + (v + [0.0] * 8)[:8])
        elif mtype == "MOT":
            if self.mot_fields is None:
                self.mot_fields = tuple(f"Mot{i}" for i in range(1, 9))
            v = [float(getattr(msg, f, 0.0) or 0.0) for f in self.mot_fields]
            if t is not None:
                self.rows["MOT"].append([t] + v)
        elif mtype == "PARM":
            name, value = getattr(msg, "Name", None), getattr(msg, "Value", None)
            if name is not None and value is not None:
                self.params.setdefault(str(name), float(value))
        elif mtype == "MODE":
            mode = getattr(msg, "ModeNum", None)
            mode = getattr(msg, "Mode", "?") if mode is None else mode
            self.events.append((t if t is not None else self.last_time, f"mode {mode}"))
        elif mtype == "ERR":
            text = f"ERR subsys {getattr(msg, 'Subsys', '?')} code {getattr(msg, 'ECode', '?')}"
            self.events.append((self.last_time, text))
        elif mtype == "EV":
            self.events.append((self.last_time, f"EV id {getattr(msg, 'Id', '?')}"))
        elif mtype == "MSG":
            text = str(getattr(msg, "Message", "")).strip()
            self.messages.append(text)
            self.events.append((self.last_time, text))

    def array(self, key: str) -> np.ndarray:
        rows = self.rows[key]
        a = np.asarray(rows, dtype=np.float64) if rows else np.zeros((0, 1))
        if key in self.untimed and a.shape[0]:
            a[:, 0] = _spread(a[:, 0] + (float(np.median(self.offsets)) if self.offsets else 0.0))
        return a

    def layout(self) -> Optional[str]:
        """The frame's motor layout name (imuguard.vehicles.LAYOUTS), None when the frame is
        not one the guard models (Y6, tri, V, H, ... frames, or no frame parameters)."""
        fc = int(self.params.get("FRAME_CLASS", 0) or 0)
        ft = self.params.get("FRAME_TYPE", self.params.get("FRAME"))
        if not fc:
            for m in self.messages:
                if m.startswith("Frame:"):
                    name = m.split(":", 1)[1].strip().split()[0].upper() if m.split(":", 1)[1].strip() else ""
                    fc = {"QUAD": 1, "HEXA": 2, "OCTA": 3}.get(name, 0)
        if ft is None:
            return None
        return FRAME_LAYOUTS.get((fc, int(ft)))

    def rotors(self) -> Tuple[int, str]:
        """The frame's rotor count and where it came from."""
        fc = int(self.params.get("FRAME_CLASS", 0) or 0)
        if fc in FRAME_CLASS_ROTORS:
            return FRAME_CLASS_ROTORS[fc], f"FRAME_CLASS {fc}"
        for m in self.messages:
            if m.startswith("Frame:"):
                name = m.split(":", 1)[1].strip().split()[0].upper() if m.split(":", 1)[1].strip() else ""
                if name in FRAME_NAME_ROTORS:
                    return FRAME_NAME_ROTORS[name], f"'{m}'"
        return 4, "4 (no FRAME_CLASS or 'Frame:' message)"


def _spread(t: np.ndarray) -> np.ndarray:
    """Times with each run of equal values spread evenly up to the next distinct time (the
    last run at the median spacing of the spread times)."""
    t = np.asarray(t, dtype=np.float64).copy()
    if t.size < 2:
        return t
    starts = np.flatnonzero(np.concatenate(([True], np.diff(t) != 0)))
    ends = np.append(starts[1:], t.size)
    step = np.median(np.diff(t[starts])) if starts.size > 1 else 0.0
    for a, b in zip(starts, ends):
        nxt = t[b] if b < t.size else t[a] + step
        t[a:b] = t[a] + (nxt - t[a]) * np.arange(b - a) / (b - a)
    return t


def _read(path: Path) -> Tuple[_Log, List[str]]:
    """One pass of pymavlink over the file, its console output captured; any pymavlink
    failure as ValueError."""
    log = _Log()
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            conn = mavutil.mavlink_connection(str(path.resolve()))
            try:
                while True:
                    msg = conn.recv_match(type=list(TYPES))
                    if msg is None:
                        break
                    log.add(msg)
            finally:
                close = getattr(conn, "close", None)
                if callable(close):
                    close()
    except Exception as e:  # pymavlink raises struct, Unicode, Index, Value, OS errors...
        if not (log.rows["IMU"] or log.rows["ATT"]):
            raise ValueError(f"{path}: pymavlink could not read it as an ArduPilot DataFlash log "
                             f"({type(e).__name__}: {e})") from e
        said = [f"pymavlink stopped early ({type(e).__name__}: {e}); the streams hold what it read before"]
    else:
        said = []
    lines = [line.strip() for line in out.getvalue().splitlines() if line.strip()]
    if lines:
        said.append(f"pymavlink skipped damaged data ({len(lines)} complaints, first: {lines[0]})")
    return log, said


def _pwm_limits(params: Dict[str, float]) -> Tuple[float, float, str]:
    for a, b in (("MOT_PWM_MIN", "MOT_PWM_MAX"), ("RC3_MIN", "RC3_MAX")):
        lo, hi = params.get(a, 0.0), params.get(b, 0.0)
        if lo > 0 and hi > lo:
            return lo, hi, f"{a}/{b} = {lo:g}/{hi:g} us"
    return DEFAULT_PWM[0], DEFAULT_PWM[1], "default 1000/2000 us (no MOT_PWM_MIN/MAX or RC3_MIN/MAX > 0)"


def _gps_fixed(log: _Log, t: np.ndarray, t0: float) -> Optional[np.ndarray]:
    """Per time in ``t`` (s from ``t0``): is the latest GPS message at or before it a 3-D fix
    (``Status >= 3``) no older than :data:`GPS_STALE_S`? None when the log has no GPS."""
    g = log.array("GPS")
    if g.shape[1] != 5 or not g.shape[0]:
        return None
    order = np.argsort(g[:, 0], kind="stable")
    gt, status = g[order, 0] - t0, g[order, 1]
    k = np.searchsorted(gt, t, side="right") - 1
    ok = k >= 0
    kk = np.clip(k, 0, None)
    return ok & (status[kk] >= 3) & (t - gt[kk] <= GPS_STALE_S)


def _position(log: _Log, t0: float, notes: List[str], invalid: List[Tuple[str, float, float, str]]
              ) -> Optional[Stream]:
    found = {k: log.array(k) for k in EKF_TYPES if log.rows[k]}
    if found:
        ekf_type = {2: "NKF1", 3: "XKF1"}.get(int(log.params.get("AHRS_EKF_TYPE", 0)))
        key = ekf_type if ekf_type in found else max(found, key=lambda k: len(found[k]))
        a = found[key]
        t, p = a[:, 0] - t0, a[:, 1:4]
        core = " (core C == 0)" if key != "EKF1" else ""
        notes.append(f"position: the EKF's local position {key} PN, PE, PD{core}")
        if len(found) > 1:
            notes.append(f"position: also logged: {', '.join(k for k in found if k != key)} (not used)")
        # Before the EKF sets its origin, PN, PE are exactly 0: no position.
        moved = np.flatnonzero(np.any(p[:, :2] != 0, axis=1))
        origin = np.arange(t.size) >= (moved[0] if moved.size else t.size)
        invalid += invalid_runs(t, origin, "position", f"{key} PN, PE exactly 0 (the EKF's origin not yet set)")
        if not moved.size:
            notes.append(f"position: {key} PN, PE are 0 in every sample (no horizontal aiding): no position sample")
        elif moved[0] > 0:
            notes.append(f"position: {key} PN, PE are exactly 0 until t = {t[moved[0]]:.2f} s "
                         f"({t[moved[0]] + t0:.2f} s since boot): dropped")
        keep = origin

        def drop(good: np.ndarray, why: str, note: str) -> None:
            """Drop the kept samples ``good`` is false at: their stretches, and a note."""
            nonlocal keep
            invalid.extend(invalid_runs(t, good | ~keep, "position", why))
            lost = keep & ~good
            if lost.any():
                notes.append(f"position: dropped {int(lost.sum())} of {t.size} {key} samples {note}")
            keep = keep & good

        status = log.array(EKF_STATUS[key])
        if status.shape[1] == 2 and status.shape[0]:
            # The EKF's own word on its position: a good absolute horizontal position, no GPS glitch.
            k = np.clip(np.searchsorted(status[:, 0] - t0, t, side="right") - 1, 0, status.shape[0] - 1)
            ss = status[k, 1].astype(np.int64)
            drop(((ss & SS_HORIZ_POS_ABS) != 0) & ((ss & SS_GPS_GLITCHING) == 0),
                 f"{EKF_STATUS[key]} SS: no good absolute horizontal position, or a GPS glitch",
                 f"its EKF marks without a good absolute horizontal position or as GPS-glitching ({EKF_STATUS[key]} SS)")
        fixed = _gps_fixed(log, t, t0)
        if fixed is None:
            notes.append(f"position: no GPS messages in the log; {key} is taken as the log gives it")
        else:
            drop(fixed, f"no GPS 3-D fix behind {key} (GPS Status < 3 or no GPS message for > {GPS_STALE_S:g} s)",
                 f"with no GPS 3-D fix behind them (GPS Status < 3 or older than {GPS_STALE_S:g} s)")
        ok = keep
        if not ok.any():
            return None
        return stream(t[ok], source=f"{key} PN, PE, PD" + (" (GPS-fixed samples)" if fixed is not None else ""),
                      p=p[ok])
    g = log.array("GPS")
    fix = g[g[:, 1] >= 3] if g.shape[1] == 5 else g[:0]
    if not len(fix):
        notes.append("position: no EKF1/NKF1/XKF1 and no GPS fix (Status >= 3); no position stream")
        return None
    lat, lon, alt = np.radians(fix[:, 2]), np.radians(fix[:, 3]), fix[:, 4]
    p = np.column_stack(((lat - lat[0]) * EARTH_RADIUS,
                         (lon - lon[0]) * EARTH_RADIUS * math.cos(lat[0]),
                         -(alt - alt[0])))
    notes.append(f"position: GPS Lat, Lng, Alt ({len(fix)} fixes with Status >= 3 of {len(g)}) in a local NED "
                 "frame at the first fix (flat earth, WGS-84 radius); no EKF1/NKF1/XKF1 in the log")
    return stream(fix[:, 0] - t0, source="GPS Lat, Lng, Alt (Status >= 3)", p=p)


def read_dataflash(path) -> FlightRecord:
    """Read an ArduPilot DataFlash log (module docstring for the mapping). Raises
    ``FileNotFoundError`` for a missing file and ``ValueError`` starting with the path for an
    empty file, one pymavlink cannot read or one without IMU and ATT messages."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such file")
    if not path.is_file():
        raise _not_dataflash(path, "not a regular file")
    try:
        with path.open("rb") as f:
            head = f.read(3)
            text_head = head + f.read(4093)  # a text log may start with a few lines of banner
    except OSError as e:
        raise ValueError(f"{path}: cannot be read ({e})") from e
    if not head:
        raise _not_dataflash(path, "the file is empty")
    if head[:2] != _HEAD and b"FMT," not in text_head:
        raise _not_dataflash(path, "it does not start with a DataFlash message header")
    log, notes = _read(path)
    imu, att = log.array("IMU"), log.array("ATT")
    if not len(imu) and not len(att):
        raise _not_dataflash(path)
    t0 = float(imu[0, 0] if len(imu) else att[0, 0])
    streams: Dict[str, Stream] = {}
    if len(imu):
        source = "IMU GyrX/Y/Z, AccX/Y/Z" + (" (I == 0)" if log.imu_instances else "")
        streams["imu"] = stream(imu[:, 0] - t0, source=source, gyro=imu[:, 1:4], accel=imu[:, 4:7])
    else:
        notes.append("imu: no IMU messages; no imu stream (times from the first ATT)")
    if len(att):
        euler = _wrap(np.radians(att[:, 1:4]))
        streams["attitude"] = stream(att[:, 0] - t0, source="ATT Roll, Pitch, Yaw (deg -> rad)", euler=euler)
        streams["heading"] = stream(att[:, 0] - t0, source="ATT Yaw (deg -> rad)", yaw=euler[:, 2])
        notes.append(HEADING_NOTE)
        if np.any(np.abs(att[:, 1]) > 180.0):
            notes.append("attitude: ATT Roll beyond +-180 deg in some samples, wrapped to (-pi, pi]")
    else:
        notes.append("attitude: no ATT messages; no attitude or heading stream")
    invalid: List[Tuple[str, float, float, str]] = []
    pos = _position(log, t0, notes, invalid)
    if pos is not None:
        streams["position"] = pos
    n, counted = log.rotors()
    rc, src = log.array("RCOU"), "RCOU"
    if not len(rc) and len(log.array("MOT")):
        rc, src = log.array("MOT"), "MOT"
    if len(rc):
        lo, hi, how = _pwm_limits(log.params)
        pwm = rc[:, 1 : 1 + n]
        names = [f"Mot{i}" for i in range(1, n + 1)] if src == "MOT" else list((log.rcou_fields or ())[:n])
        streams["motors"] = stream(rc[:, 0] - t0, source=f"{src} {', '.join(names)} PWM",
                                   u=np.clip((pwm - lo) / (hi - lo), 0.0, 1.0))
        notes.append(f"motors: {src} {', '.join(names)} PWM mapped (pwm - min)/(max - min) clipped to "
                     f"[0, 1] with {how}; PWM seen {pwm.min():g}..{pwm.max():g} us; rotors: {counted}; "
                     "ArduPilot motor order kept")
    else:
        notes.append("motors: no RCOU or MOT messages; no motors stream")
    for k in sorted(log.untimed):
        notes.append(f"{k}: no time field in this log; times from pymavlink's message clock on the boot clock, "
                     "runs of equal times spread evenly")
    start = log.first_time if log.first_time is not None else t0
    events = sorted((((t if t is not None else start) - t0, text) for t, text in log.events), key=lambda e: e[0])
    meta = {"parameters": str(len(log.params))}
    layout = log.layout()
    if layout is not None:
        meta["layout"] = layout  # FRAME_CLASS / FRAME_TYPE (or the Frame: message)
    if log.messages:
        meta["firmware"] = log.messages[0]
    board = next((m for m in log.messages if _BOARD.match(m)), None)
    if board is not None:
        meta["board"] = board  # the autopilot's serial: one board, one vehicle (for fleet calibration)
    return FlightRecord(path=str(path), format="dataflash", notes=tuple(notes), events=tuple(events),
                        t0_log=t0, meta=meta, invalid=tuple(invalid), **streams).validated()


__all__ = ["read_dataflash", "HEADING_NOTE", "TYPES"]
