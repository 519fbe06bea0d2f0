"""Readers that respect what a log says about itself, on the shared real flights (skipped when
the shared data folder is absent): invalid position axes are no samples, ArduPilot text logs,
hexacopter motor streams, ESC RPM as the motor stream, and the judged stretches of the replay."""

import numpy as np
import pytest

from imuguard.logs.judged import JUDGED, Stretch, envelope, envelope_limits, stretches, summary
from imuguard.logs.record import FlightRecord, invalid_runs, stream
from imuguard.logs.replay import ReplayConfig, replay

from conftest import shared_log

LOCAL = "px4_ulog_rs/quadrotor_local.ulg"
ESC = "px4_ulog_rs/esc_status_log.ulg"
TEXT_A = "ardupilot_text/2015-10-11_19-53-46.log"
TEXT_B = "ardupilot_text/2015-10-11_20-17-22.log"
HEXA = "ardupilot_text/randyBachtell_AC35.log"
FAIL = "ardupilot_text/mechanical_fail.log"

_REPLAY = {}
rec = shared_log


def rep(rel):
    if rel not in _REPLAY:
        r = replay(rec(rel), ReplayConfig())
        r.pop("_series")
        _REPLAY[rel] = r
    return _REPLAY[rel]


# --- pieces ----------------------------------------------------------------------------------

def test_invalid_runs_and_stretches():
    t = np.arange(10.0)
    valid = np.array([1, 1, 0, 0, 1, 0, 1, 1, 0, 0], bool)
    assert invalid_runs(t, valid, "position", "why") == [("position", 2.0, 4.0, "why"), ("position", 5.0, 6.0, "why"),
                                                         ("position", 8.0, 9.0, "why")]
    assert invalid_runs(t, np.ones(10, bool), "position", "why") == []
    items = stretches(np.arange(6) * 0.5, [JUDGED, JUDGED, "a", "a", JUDGED, "b"], 0.5)
    assert items == [Stretch(0.0, 1.0, JUDGED), Stretch(1.0, 2.0, "a"), Stretch(2.0, 2.5, JUDGED), Stretch(2.5, 3.0, "b")]
    s = summary(items, airborne_s=3.0)
    assert s["judged_s"] == 1.5 and s["judged_fraction"] == 0.5 and s["not_judged_s"] == {"a": 1.0, "b": 0.5}


def test_the_envelope_marks_flight_harder_than_the_calibration():
    # tilt 5 deg, then 20 deg from 10 s; motor spread 0.05, then 0.2 from 15 s
    t = np.arange(0.0, 20.0, 0.01)
    roll = np.radians(np.where(t < 10, 5.0, 20.0))
    u = np.full((t.size, 4), 0.5)
    u[t >= 15, 0] += 0.2
    u[t < 15, 0] += 0.05
    rec = FlightRecord("x", "csv", attitude=stream(t, euler=np.stack([roll, 0 * t, 0 * t], 1)),
                       motors=stream(t, u=u)).validated()
    grid = np.arange(0.0, 20.0, 0.02)
    env = envelope(rec, grid)
    spread = np.abs(u[0] - u[0].mean()).max()
    assert env[100, 0] == pytest.approx(np.radians(5)) and env[100, 1] == pytest.approx(spread)
    lim = envelope_limits(env, grid < 8, 1.25)
    assert lim == pytest.approx((1.25 * np.radians(5), 1.25 * spread))
    out = (env[:, 0] > lim[0]) | (env[:, 1] > lim[1])
    assert not out[grid < 10].any() and out[grid >= 10.02].all()
    # the running max holds a peak for 1 s: a 20 deg blip at 3 s marks 3-4 s
    blip = roll.copy()
    blip[(t >= 3) & (t < 3.05)] = np.radians(20)
    rec2 = FlightRecord("x", "csv", attitude=stream(t, euler=np.stack([blip, 0 * t, 0 * t], 1)),
                        motors=stream(t, u=u)).validated()
    e2 = envelope(rec2, grid)[:, 0]
    hot = grid[e2 > np.radians(10)]
    assert hot.min() == pytest.approx(3.0, abs=0.03) and hot[hot < 9].max() == pytest.approx(4.04, abs=0.05)
    assert envelope_limits(env, np.zeros(grid.size, bool), 1.25) == (float("inf"), float("inf"))


def test_a_motor_stream_of_six_rotors_is_a_record_and_thirteen_is_not():
    t = np.arange(5.0)
    r = FlightRecord("x", "csv", motors=stream(t, u=np.full((5, 6), 0.5))).validated()
    assert r.motor_count == 6
    with pytest.raises(ValueError, match="motors u has shape"):
        FlightRecord("x", "csv", motors=stream(t, u=np.zeros((5, 13)))).validated()


# --- PX4 -----------------------------------------------------------------------------------

def test_px4_local_flight_has_no_position_and_no_position_alarm():
    r = rec(LOCAL)
    assert r.position is None and r.invalid and r.invalid[0][3].startswith("xy_valid false")
    a, b = r.invalid[0][1:3]
    assert a < 0.1 and b > 92.0  # the whole flight
    out = rep(LOCAL)
    assert out["detections"] == [] and out["isolated"] is None
    assert out["invalid"][0]["stream"] == "position" and out["invalid"][0]["why"].startswith("xy_valid false")
    # attitude recovery and position tests: not applicable, with the reason
    assert out["skipped"]["attitude_recovery"].startswith("not applicable") and "xy_valid" in out["skipped"]["attitude_recovery"]
    g = out["guard"]
    assert "xy_valid" in g["skipped"] and g["judged_s"] == 0
    assert 75 < g["not_judged_s"]["no valid position: xy_valid false (x, y not aided)"] < 80
    assert 80 < g["airborne_s"] < 87  # take-off ~5 s, landing ~91 s


def test_px4_esc_rpm_is_the_motor_stream_when_the_outputs_are_zero():
    r = rec(ESC)
    assert r.motors.source.startswith("esc_status") and r.motor_count == 4
    assert any("actuator_outputs output[0..3] is zero in every sample" in n for n in r.notes)
    u = r.motors["u"]
    assert u.max() == pytest.approx(1.0) and 0.5 < np.median(u) < 1.0  # RPM over the largest, in flight
    g = rep(ESC)["guard"]
    assert "9.6 Hz" in g["skipped"]  # sensor_combined at ~10 Hz: too slow to judge, and said so


# --- ArduPilot text logs ---------------------------------------------------------------------

@pytest.mark.parametrize("rel", [TEXT_A, TEXT_B])
def test_ardupilot_text_logs_read_and_replay_without_isolation(rel):
    r = rec(rel)
    assert r.format == "dataflash" and 100 < r.duration < 115
    assert 45 < r.imu.rate_hz < 52 and 9 < r.position.rate_hz < 11 and r.motor_count == 4
    assert r.meta["firmware"].startswith("APM:Copter V3.4")
    out = rep(rel)
    g = out["guard"]
    assert out["isolated"] is None and g["judged_detections"] == 0
    assert 0.4 < g["judged_fraction"] < 0.5  # self-calibrated: the first half calibrates
    assert g["stretches"][0]["reason"] == "on the ground"


def test_the_hexacopter_is_judged_on_its_own_frame_and_isolates_nothing():
    r = rec(HEXA)
    assert r.motor_count == 6 and "C1, C2, C3, C4, C5, C6" in r.motors.source
    assert any("FRAME_CLASS 2" in n for n in r.notes)
    assert r.layout == "hexa-x"  # FRAME_CLASS 2, FRAME_TYPE 1
    airborne = r.motors.between(30, 60)["u"]
    assert np.all(airborne.mean(axis=0) > 0.2)  # all six spin in flight
    out = rep(HEXA)
    g = out["guard"]
    # Self-calibrated on the first half of its nominal stretch, judged on the rest (measured:
    # 38 s of 95 s airborne judged); nothing detected or isolated there.
    assert g["frame"] == {"layout": "hexa-x", "motors": 6, "from": "the log"}
    assert g["judged_s"] > 15 and g["false_alarms_held_out"] == 0
    assert out["isolated"] is None and g["isolated"] is None


def test_mechanical_failure_log_without_imu():
    r = rec(FAIL)
    assert r.imu is None and r.motors.source.startswith("MOT") and r.position.source.startswith("GPS")
    assert any(n.startswith("ATT: no time field") for n in r.notes)
    assert 9.5 < r.attitude.rate_hz < 10.5 and 105 < r.duration < 115
    roll = np.degrees(np.abs(r.attitude["euler"][:, 0]))
    assert roll.max() > 170  # the failure: rolled over
    out = rep(FAIL)
    g = out["guard"]
    assert "imu" in g["skipped"] and g["loss_of_control_at"] is not None and 90 < g["loss_of_control_at"] < 110
