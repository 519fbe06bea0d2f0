"""The PX4 ULog and ArduPilot DataFlash readers on the shared real flight logs (skipped when the
shared data folder is absent) and on damaged files made from them."""

import numpy as np
import pytest

from imuguard.logs.ardupilot import read_dataflash
from imuguard.logs.px4 import HEADING_NOTE, quat_to_euler, read_ulog
from imuguard.logs.record import FlightRecord

from conftest import data_file  # skips without the shared data, fails with IMUGUARD_REQUIRE_DATA=1

SMALL = "px4_ulog/sample_log_small.ulg"
SAMPLE = "px4_ulog/sample.ulg"
APPENDED = "px4_ulog/sample_appended_multiple.ulg"
LOG171 = "ardupilot_log171/log171.bin"
G = 9.81


_CACHE = {}


def record(rel: str) -> FlightRecord:
    if rel not in _CACHE:
        p = data_file(rel)
        _CACHE[rel] = read_dataflash(p) if rel.endswith(".bin") else read_ulog(p)
    return _CACHE[rel]


def mean_rate(s) -> float:
    return (len(s) - 1) / (s.t[-1] - s.t[0])


# --- conventions -------------------------------------------------------------------------


def _qmul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def _axis(angle, i):
    q = np.zeros(4)
    q[0], q[1 + i] = np.cos(angle / 2), np.sin(angle / 2)
    return q


def test_quaternion_to_zyx_euler():
    assert np.allclose(quat_to_euler([1, 0, 0, 0]), 0)
    assert np.allclose(quat_to_euler(_axis(np.pi / 2, 2)), [[0, 0, np.pi / 2]])
    rng = np.random.default_rng(3)
    for roll, pitch, yaw in rng.uniform([-3, -1.5, -3], [3, 1.5, 3], size=(50, 3)):
        q = _qmul(_qmul(_axis(yaw, 2), _axis(pitch, 1)), _axis(roll, 0))  # R = Rz Ry Rx
        assert np.allclose(quat_to_euler(2.0 * q), [[roll, pitch, yaw]], atol=1e-9)  # scale ignored


# --- PX4 ULog ----------------------------------------------------------------------------


def test_small_ulog_streams_and_rates():
    r = record(SMALL)
    assert r.format == "ulog" and r.path.endswith("sample_log_small.ulg")
    assert 190 < mean_rate(r.imu) < 210 and len(r.imu) == 1298
    assert len(r.attitude) == 1298 and len(r.heading) == 1298
    # xy_valid is false in every sample: no position sample, and the record says why
    assert r.position is None
    assert [(k, why) for k, _, _, why in r.invalid] == [("position", "xy_valid false (x, y not aided)")]
    assert 6.0 < r.duration < 7.0
    assert 20.0 < r.t0_log < 20.5  # s since boot
    u = r.motors["u"]
    assert u.min() >= 0 and u.max() <= 1
    # a VTOL: its multicopter motors are outputs 5..8 (VT_MOT_ID 5678) and spin up for the hop
    assert "output[4..7]" in r.motors.source and any("VT_MOT_ID 5678" in n for n in r.notes)
    assert 0.2 < u.max() < 0.6
    assert any("PWM_MIN/PWM_MAX = 950/2000" in n for n in r.notes)


def test_small_ulog_rest_gravity_and_angles():
    r = record(SMALL)
    rest = r.imu.between(0, 0.5)
    assert len(rest) > 50
    assert abs(np.linalg.norm(rest["accel"], axis=1).mean() - G) < 0.5
    assert rest["accel"][:, 2].mean() < -9.0  # FRD specific force: z up is negative
    assert np.abs(rest["gyro"]).max() < 0.5
    e = r.attitude["euler"]
    assert np.all(np.abs(e[:, 1]) <= np.pi / 2) and np.all(np.abs(e[:, :2]) < np.radians(10))
    assert np.allclose(r.heading["yaw"][:, 0], e[:, 2])
    assert HEADING_NOTE in r.notes
    # despite "Takeoff detected" at 2.4 s the IMU never leaves rest (no vibration, no climb);
    # xy are not aided at all, so there is no position
    norm = np.linalg.norm(r.imu["accel"], axis=1)
    assert norm.std() < 0.05 and np.abs(r.imu["gyro"]).max() < 0.05
    assert any("xy_valid is false in every sample" in n and "no position sample" in n for n in r.notes)


def test_small_ulog_events_and_meta():
    r = record(SMALL)
    texts = [text for _, text in r.events]
    assert texts.count("arming_state 2") == 1 and "arming_state 1" in texts  # armed, then disarmed
    disarm = next(t for t, text in r.events if text == "arming_state 1")
    assert 5.0 < disarm < 6.0
    assert r.meta["sys_name"] == "PX4" and r.meta["ver_hw"] == "CUBEPILOT_CUBEORANGE"
    assert "ver_sw" in r.meta


@pytest.mark.parametrize("rel", [SMALL, SAMPLE, APPENDED, LOG171])
def test_stream_times_strictly_increasing_from_zero(rel):
    r = record(rel)
    # the PX4 samples' x, y are never aided (xy_valid false): no position stream
    assert set(r.streams()) == {"imu", "attitude", "heading", "motors"} | ({"position"} if rel == LOG171 else set())
    starts = [s.t[0] for k, s in r.streams().items() if k != "position"]  # log171's starts at its EKF origin
    assert min(starts) == 0.0 and max(starts) < 0.5
    for name, s in r.streams().items():
        assert np.all(np.diff(s.t) > 0), name
        for v in s.values.values():
            assert np.isfinite(v).all() and v.shape[0] == len(s), name
    assert any(n.startswith("heading: the yaw of") for n in r.notes)


def test_sample_ulog_disarmed_by_hand():
    r = record(SAMPLE)
    assert 240 < mean_rate(r.imu) < 255 and len(r.imu) == 17070
    assert len(r.attitude) > 6000 and 85 < mean_rate(r.attitude) < 100
    assert 68 < r.duration < 70
    assert np.all(r.motors["u"] == 0)  # disarmed: PWM 900, below PWM_MIN 1075
    assert np.degrees(np.ptp(r.attitude["euler"][:, 0])) > 20  # moved by hand
    assert any("no barometer found" in text for _, text in r.events)
    assert any("logger dropouts" in n for n in r.notes)
    assert r.meta["ver_hw"] == "AUAV_X21"


def test_appended_ulog_reads():
    r = record(APPENDED)
    assert 240 < mean_rate(r.imu) < 255
    assert 9 < r.duration < 10.5
    assert len(r.attitude) == 306 and r.position is None
    assert any(text.startswith("WARNING:") for _, text in r.events)
    assert r.meta["ver_hw"] == "PX4FMU_V4PRO"


# --- ArduPilot DataFlash -----------------------------------------------------------------


def test_log171_streams_and_rates():
    r = record(LOG171)
    assert r.format == "dataflash"
    assert 47 < mean_rate(r.imu) < 51 and 235 < r.duration < 250
    assert abs(r.t0_log - 11.46) < 0.01  # the first IMU sample, s since boot
    assert len(r.attitude) > 2000 and len(r.position) > 1600 and len(r.heading) == len(r.attitude)
    e = r.attitude["euler"]
    assert np.all(np.abs(e) <= np.pi) and np.all(np.abs(e[:, 1]) <= np.pi / 2)  # ZYX: pitch within +-90 deg
    u = r.motors["u"]
    assert u.min() >= 0 and u.max() <= 1 and len(r.motors) == len(r.imu)
    assert any("RC3_MIN/RC3_MAX = 1000/1900" in n for n in r.notes)
    assert any(text.startswith("mode ") for _, text in r.events)
    assert any(text.startswith("ERR subsys") for _, text in r.events)
    assert r.meta["firmware"].startswith("APM:Copter V3.3") and int(r.meta["parameters"]) > 400
    assert any(n.startswith("heading: the yaw of ATT") for n in r.notes)


def test_log171_flight_rest_airborne_and_crash():
    r = record(LOG171)
    rest = r.imu.between(0, 2)
    assert abs(np.linalg.norm(rest["accel"], axis=1).mean() - G) < 0.5
    airborne = r.motors.between(60, 200)["u"]
    assert 0.2 < airborne.mean() < 0.9
    assert r.motors.between(0, 30)["u"].max() == 0  # disarmed on the ground: 1000 us
    end = r.attitude.between(r.duration - 20, r.duration + 1)
    assert np.degrees(np.abs(end["euler"][:, 1])).max() > 60  # the crash


def test_log171_no_position_before_the_ekf_origin():
    r = record(LOG171)
    pos = r.position
    assert "EKF1" in pos.source
    # PN, PE are exactly 0 until the EKF sets its origin (~50 s; first GPS fix ~34 s): no
    # position there, and the record keeps the stretch and the reason
    assert np.all(np.any(pos["p"][:, :2] != 0, axis=1))
    (name, a, b, why), *ekf = r.invalid
    assert name == "position" and a < 0.1 and b == pytest.approx(50.21, abs=0.01) and "origin not yet set" in why
    # the EKF's own status (EKF4 SS) says no good absolute position until ~63 s, before the
    # take-off, and again in the crash: dropped too
    assert [(round(x[1]), round(x[2])) for x in ekf] == [(50, 63), (229, 238)] and all("EKF4 SS" in x[3] for x in ekf)
    assert 63 < pos.t[0] < 64
    note = next(n for n in r.notes if "PN, PE are exactly 0 until" in n)
    assert note.endswith("dropped")


# --- damaged and foreign files -----------------------------------------------------------

READERS = [read_ulog, read_dataflash]


@pytest.mark.parametrize("reader", READERS, ids=["ulog", "dataflash"])
@pytest.mark.parametrize("content", ["empty", "random"])
def test_bad_files_raise_value_error_naming_the_file(tmp_path, reader, content):
    p = tmp_path / f"bad_{content}.{'ulg' if reader is read_ulog else 'bin'}"
    p.write_bytes(b"" if content == "empty" else np.random.default_rng(7).bytes(1024))
    with pytest.raises(ValueError) as err:
        reader(p)
    assert str(err.value).startswith(str(p))
    if reader is read_dataflash:
        assert "has no IMU or ATT messages: not an ArduPilot DataFlash log" in str(err.value)
    else:
        assert "not a readable ULog" in str(err.value)


@pytest.mark.parametrize("reader", READERS, ids=["ulog", "dataflash"])
def test_missing_file_and_directory(tmp_path, reader):
    with pytest.raises(FileNotFoundError):
        reader(tmp_path / "no_such_log")
    with pytest.raises(ValueError, match=str(tmp_path)):
        reader(tmp_path)


def test_truncated_ulog(tmp_path):
    data = data_file(SMALL).read_bytes()
    p = tmp_path / "first_3k.ulg"
    p.write_bytes(data[:3000])
    try:
        r = read_ulog(p)
    except ValueError as e:
        assert str(e).startswith(str(p)) and "not a readable ULog" in str(e)
    else:
        assert any("truncated" in n for n in r.notes)
    # cut in the data section: what pyulog read, shorter than the whole log
    p = tmp_path / "half.ulg"
    p.write_bytes(data[: len(data) // 2])
    r = read_ulog(p)
    assert r.imu is not None and 0 < len(r.imu) < 1298


def test_truncated_and_damaged_files_never_raise_another_type(tmp_path):
    rng = np.random.default_rng(11)
    sources = [(data_file(SMALL).read_bytes(), ".ulg"), (data_file(LOG171).read_bytes()[:400_000], ".bin")]
    for k, (data, suffix) in enumerate(sources):
        for i, cut in enumerate(np.linspace(0, len(data), 9).astype(int)):
            damaged = np.frombuffer(data[:cut], dtype=np.uint8).copy()
            if i % 2 and damaged.size:
                damaged[rng.integers(0, damaged.size, 30)] = rng.integers(0, 256, 30)  # damaged bytes
            p = tmp_path / f"cut{k}_{i}{suffix}"
            p.write_bytes(damaged.tobytes())
            for reader in READERS:
                try:
                    r = reader(p)
                except ValueError as e:
                    assert str(e).startswith(str(p))
                else:
                    assert isinstance(r, FlightRecord) and r.streams()


def test_foreign_formats_are_refused(tmp_path):
    with pytest.raises(ValueError, match="not an ArduPilot DataFlash log"):
        read_dataflash(data_file(SMALL))
    head = tmp_path / "log171_head.ulg"
    head.write_bytes(data_file(LOG171).read_bytes()[:200_000])
    with pytest.raises(ValueError, match="not a readable ULog"):
        read_ulog(head)
    p = tmp_path / "first_3k.bin"
    p.write_bytes(data_file(LOG171).read_bytes()[:3000])
    with pytest.raises(ValueError, match="has no IMU or ATT messages"):
        read_dataflash(p)
