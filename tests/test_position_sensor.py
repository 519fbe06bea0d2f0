"""Position sensors as a spec (imuguard.vehicles.position) and the simulator on them: the
spec's parsing and defaults, what the simulated sensor delivers (rate, velocity, dropout,
delay, frames), and the flight software's navigation filter flying on GNSS-class fixes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from imuguard.sim import SimConfig, simulate
from imuguard.vehicles import PositionSensor, load_preset
from imuguard.vehicles.position import of_preset


@pytest.fixture(scope="module")
def paper():
    return load_preset("paper")


def test_kind_defaults_and_the_presets_own_mocap(paper):
    g = PositionSensor.default("gnss")
    assert (g.rate, g.noise, g.vel_noise, g.delay, g.dropout, g.nav) == (10.0, 0.5, 0.05, 0.15, 0.0, "ins")
    r = PositionSensor.default("rtk")
    assert r.noise == 0.01 and r.vel_noise == 0.05 and r.nav == "ins"
    m = PositionSensor.default("mocap", paper)
    pos = paper.sensors["position"]
    assert (m.rate, m.noise, m.delay, m.vel_noise, m.nav) == (pos["rate_hz"], pos["noise_sigma"], pos["delay_s"],
                                                             None, "fixes")
    # The preset without a spec reads back as its mocap.
    assert of_preset(paper) == m


def test_parse_overrides_keys_and_names_what_is_wrong(paper):
    s = PositionSensor.parse("gnss:rate=5,noise=1,vel_noise=none,delay=0.2,dropout=0.1,nav=fixes", paper)
    assert (s.kind, s.rate, s.noise, s.vel_noise, s.delay, s.dropout, s.nav) == ("gnss", 5.0, 1.0, None, 0.2, 0.1,
                                                                                 "fixes")
    assert PositionSensor.parse(str(s), paper) == s  # str() is a spec that parses back
    for text, word in [("lidar", "kind"), ("gnss:speed=3", "speed"), ("gnss:rate=fast", "rate"),
                       ("gnss:rate=0", "rate"), ("gnss:dropout=1", "dropout"), ("gnss:delay=-0.1", "delay"),
                       ("gnss:nav=ekf", "nav"), ("gnss:rate", "key=value"), ("gnss:rate=5,rate=6", "twice"),
                       ("gnss:noise=nan", "noise")]:
        with pytest.raises(ValueError, match=word):
            PositionSensor.parse(text, paper)
    with pytest.raises(TypeError):
        PositionSensor.parse(5, paper)


def test_apply_sets_the_presets_position_sensor_and_leaves_the_original(paper):
    s = PositionSensor.parse("rtk:rate=20", paper)
    q = s.apply(paper)
    assert q.sensors["position"]["rate_hz"] == 20.0 and q.sensors["position"]["vel_noise_sigma"] == 0.05
    assert "vel_noise_sigma" not in paper.sensors["position"]
    assert of_preset(q) == s


def _fly(paper, spec, **kw):
    preset = PositionSensor.parse(spec, paper).apply(paper)
    return simulate(SimConfig(vehicle=preset, record_every=1, **kw))


def test_the_sensor_delivers_at_its_rate_with_its_delay_and_velocity_in_ned(paper):
    # Figure-8 (the vehicle moves north and east both ways), 10 Hz with 0.15 s delay and a
    # velocity: each fix is stamped 0.15 s before its arrival, the velocity is the truth's
    # at the measurement time (a sign or axis error would be off by metres per second).
    res = _fly(paper, "gnss:noise=0.01,vel_noise=0.02", scenario="figure8", duration=12.0)
    log = res.log
    fresh = log["position_fresh"][:, 0]
    assert fresh.sum() == pytest.approx(120, abs=2)
    assert np.array_equal(fresh, log["velocity_fresh"][:, 0])
    k = np.flatnonzero(fresh)
    age = res.t[k] - log["position_time"][k, 0]
    assert np.allclose(age, 0.15, atol=1.5e-3)
    v_truth = np.gradient(log["p"][:, 0], res.t, axis=0)
    at = np.clip(np.searchsorted(res.t, log["position_time"][k, 0]), 0, len(res.t) - 1)
    err = log["velocity"][k, 0] - v_truth[at]
    assert np.abs(v_truth[at, :2]).max() > 0.5  # it moved
    assert np.sqrt(np.mean(err**2)) < 0.05  # 0.02 of noise
    # Position: the truth at the measurement time, in NED.
    perr = log["position"][k, 0] - log["p"][at, 0]
    assert np.sqrt(np.mean(perr**2)) < 0.03


def test_dropout_loses_that_share_of_the_fixes_and_mocap_reports_no_velocity(paper):
    res = _fly(paper, "gnss:dropout=0.3", duration=20.0)
    n = res.log["position_fresh"][:, 0].sum()
    assert 0.58 * 200 < n < 0.82 * 200
    res = _fly(paper, "mocap", duration=1.0)
    assert not res.log["velocity_fresh"].any()


@pytest.mark.parametrize("spec,bound", [("rtk", 0.25), ("gnss", 0.5)])
def test_the_flight_software_flies_on_gnss_class_fixes_at_altitude(paper, spec, bound):
    # With the INS navigation filter (the kinds' default) the vehicle holds its hover at
    # 10 m. (Measured over 15 s, six seeds: rtk 0.05-0.09 m, gnss 0.13-0.19 m of maximum
    # error.) The
    # alpha-beta filter of the lab set-up cannot: on the same rtk fixes it crashes.
    preset = PositionSensor.parse(spec, paper).apply(paper)
    res = simulate(SimConfig(vehicle=preset, n=2, duration=15.0, altitude=10.0))
    assert not res.crashed.any()
    assert np.all(np.abs(res.log["p"][-1, :, 2] + 10.0) < bound)
    assert res.position_error_max.max() < bound, res.position_error_max
    lab = PositionSensor.parse(spec + ":nav=fixes", paper).apply(paper)
    res = simulate(SimConfig(vehicle=lab, n=1, duration=15.0, altitude=10.0))
    assert res.crashed[0] or res.position_error_max[0] > 3 * bound


def test_altitude_is_validated():
    with pytest.raises(ValueError, match="altitude"):
        simulate(SimConfig(duration=0.1, altitude=0.0))


def test_write_preset_keeps_one_table_per_position_sensor_kind(paper, tmp_path):
    # A copy of the paper preset file: writing the rtk table adds [detector.rtk] and keeps
    # [detector] as it was; writing it again replaces only it; a modified spec is refused.
    import dataclasses
    from importlib import resources

    from imuguard.guard import DetectorConfig
    from imuguard.sim.calibration import CalibrationResult, write_preset
    from imuguard.vehicles import load_preset as load

    src = resources.files("imuguard.vehicles").joinpath("presets", "paper.toml").read_text()
    path = tmp_path / "paper.toml"
    path.write_text(src)
    base = load(str(path))
    res = CalibrationResult(nominal=(1.0, 2.0, 3.0, 4.0, 5.0), threshold=(10.0,) * 5, chatter_band=(0.1,) * 3,
                            persist=3, warmup=1000, flight_seconds=60.0, target_false_alarms_per_hour=0.01)
    rtk = PositionSensor.default("rtk").apply(base)
    write_preset(rtk, res)
    again = load(str(path))
    assert again.detector["nominal"] == base.detector["nominal"]
    assert again.detector["rtk"]["nominal"] == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert DetectorConfig.from_preset(PositionSensor.default("rtk").apply(again)).nominal == (1.0, 2.0, 3.0, 4.0, 5.0)
    assert DetectorConfig.from_preset(again).nominal == DetectorConfig.from_preset(base).nominal
    write_preset(PositionSensor.default("rtk").apply(again), dataclasses.replace(res, threshold=(20.0,) * 5))
    third = load(str(path))
    assert third.detector["rtk"]["threshold"] == [20.0] * 5 and third.detector["nominal"] == base.detector["nominal"]
    assert path.read_text().count("[detector.rtk]") == 1
    with pytest.raises(ValueError, match="defaults"):
        write_preset(PositionSensor.parse("rtk:rate=20").apply(third), res)
    # No table for the kind: from_preset says how to make one.
    no_gnss = dataclasses.replace(third, detector={k: v for k, v in third.detector.items() if k != "gnss"})
    with pytest.raises(ValueError, match="calibrate"):
        DetectorConfig.from_preset(PositionSensor.default("gnss").apply(no_gnss))


def test_recovery_settings_follow_the_sensor_and_are_the_defaults_on_motion_capture(paper):
    from imuguard.attitude import HISTORY_ENTRIES, RecoveryConfig

    assert RecoveryConfig.for_position_sensor(PositionSensor.default("mocap", paper)) == RecoveryConfig()
    r = RecoveryConfig.for_position_sensor(PositionSensor.default("rtk"))
    d = RecoveryConfig()
    # 10 Hz against the 50 Hz the gains were chosen at: l1 kept, l2 / 5, l3 / 25.
    assert r.gains == pytest.approx((d.gains[0], d.gains[1] / 5, d.gains[2] / 25))
    assert r.max_span_s == pytest.approx(0.8)  # 8 fixes at 10 Hz
    # 50 Hz fixes 150 ms late: the dead time (60 ms of fit lag + the delay) is 2.47 times
    # the defaults' 85 ms, so the poles are that much slower (each coefficient of the error
    # polynomial by its power of it), and the polynomial stays Hurwitz (l1 l2 > l3 h).
    late = RecoveryConfig.for_position_sensor(PositionSensor.parse("mocap:rate=50,delay=0.15", paper))
    c = 0.085 / 0.21
    assert late.gains == pytest.approx((d.gains[0] * c, d.gains[1] * c**2, d.gains[2] * c**3))
    a1, a2, a3 = (x / 0.02 for x in late.gains)
    assert a1 * a2 > a3
    # gnss (10 Hz, 150 ms): 0.45 s of dead time, slightly beyond 4.25 fix intervals.
    g = RecoveryConfig.for_position_sensor(PositionSensor.default("gnss"))
    assert g.gains[2] < r.gains[2] and g.gains[0] < d.gains[0]
    lag = (d.window - 1) / 2 / 10.0 + 0.11
    assert r.history_spacing_s * HISTORY_ENTRIES >= 1.25 * lag - 1e-6
    with pytest.raises(ValueError, match="history_spacing_s"):
        RecoveryConfig(history_spacing_s=0.0)


def test_on_rtk_the_recovery_holds_the_vehicle_after_the_paper_resonance(paper):
    # The GNSS issue's RTK case, shortened: 10 m, the resonance at 5 s, 45 s of recovery.
    # Measured over 60 s in 20 seeds: isolated after 3 ms, recovery error at most 0.11 m.
    # With the 50 Hz gains kept per fix (the settings not following the rate) the vehicle
    # oscillated and was lost 20-45 s after the isolation (checked: this test then fails).
    # (Without the fit's longer span and the history's spacing the recovery never corrects;
    # the test above pins those.)
    from imuguard.guard import GuardConfig

    preset = PositionSensor.default("rtk").apply(paper)
    guard = GuardConfig.preset("default", preset)
    res = simulate(SimConfig(vehicle=preset, n=2, seed=2000, duration=50.0, altitude=10.0,
                             attacks=["gyro-resonance:amplitude=3,freq=25,accel=5,start=5"], guard=guard))
    for i in range(2):
        s = res.summary(i)
        assert s["isolated"] == "imu" and s["isolation_time"] - 5.0 < 0.05
        assert not s["crashed"], s["crash_reason"]
        assert s["recovery"]["position_error_max"] < 0.35



def test_the_landing_reference_descends_at_the_landing_speed_and_stops_below_the_ground():
    from imuguard.layout import REFERENCE
    from imuguard.sim.landing import BELOW_GROUND, LAND_SPEED, RAMP_S, Landing

    land = Landing(1, "land")
    ref = np.zeros((1, REFERENCE.width))
    ref[0, REFERENCE.p] = [1.0, 2.0, -10.0]
    ref[0, REFERENCE.v] = [0.3, 0.0, 0.0]  # the scenario's motion is dropped
    ref[0, REFERENCE.yaw] = 0.4
    from imuguard.layout import BUS, DIAG, TRUTH

    diag = np.zeros((1, DIAG.width))
    diag[0, DIAG.isolated] = 1  # the IMU
    bus = np.zeros((1, BUS.width))
    truth = np.zeros((1, TRUTH.width))
    truth[0, TRUTH.p] = [1.1, 2.0, -10.0]
    land.observe(5.0, diag, bus, truth, ref)
    rows = np.array([land.reference(5.0 + s, ref)[0] for s in np.arange(0.0, 30.0, 0.01)])
    z, vz, az = rows[:, REFERENCE.p][:, 2], rows[:, REFERENCE.v][:, 2], rows[:, REFERENCE.a][:, 2]
    assert np.allclose(rows[:, REFERENCE.p][:, :2], [1.0, 2.0]) and np.allclose(rows[:, REFERENCE.yaw], 0.4)
    assert np.all(np.diff(z) >= 0) and z[0] == pytest.approx(-10.0)  # down (NED z grows)
    # No jump above the ground (it stops once BELOW_GROUND under it, where the vehicle rests).
    above = z < 0
    assert vz.max() == pytest.approx(LAND_SPEED) and np.abs(np.diff(vz[above])).max() < 0.01
    assert np.all(rows[:, REFERENCE.v][:, :2] == 0)
    # Position, velocity and acceleration agree (finite differences).
    k = int(RAMP_S / 0.01)
    assert np.allclose(np.gradient(z, 0.01)[5:k], vz[5:k], atol=2e-3)
    assert np.allclose(np.gradient(vz, 0.01)[5:k], az[5:k], atol=2e-2)
    assert z[-1] == pytest.approx(BELOW_GROUND) and vz[-1] == 0.0
    # Touchdown: the first contact after the isolation, its speed and offset.
    bus[0, BUS.on_ground] = 1
    bus[0, BUS.impact_speed] = 0.6
    truth[0, TRUTH.p] = [1.4, 2.4, 0.0]
    land.observe(27.0, diag, bus, truth, ref)
    m = land.metrics(0, crashed=False, crash_time=float("nan"))
    assert m == {"landed": True, "touchdown_speed": 0.6, "touchdown_offset": pytest.approx(0.5)}
    with pytest.raises(ValueError, match="on_imu_loss"):
        Landing(1, "hover")


def test_on_gnss_the_vehicle_lands_after_the_imu_is_isolated(paper):
    # The GNSS issue's landing case, two seeds: gnss defaults, 10 m, imu-rocking at 5 s.
    # Measured in 20 seeds: landed, touchdown at most 0.59 m/s, 0.26 m from where the IMU was
    # isolated. Without landing (hold) nothing touches down.
    from imuguard.guard import GuardConfig

    preset = PositionSensor.default("gnss").apply(paper)
    guard = GuardConfig.preset("default", preset)
    kw = dict(vehicle=preset, n=2, seed=2000, duration=32.0, altitude=10.0, attacks=["imu-rocking:start=5"],
              guard=guard)
    res = simulate(SimConfig(on_imu_loss="land", **kw))
    for i in range(2):
        s = res.summary(i)
        assert s["isolated"] == "imu" and not s["crashed"], s["crash_reason"]
        assert s["landed"] and s["touchdown_speed"] < 1.0 and s["touchdown_offset"] < 1.0, s
    res = simulate(SimConfig(on_imu_loss="hold", **kw))
    assert res.summary(0)["landed"] is None and res.log["p"][-1, :, 2].max() < -9.0
    with pytest.raises(ValueError, match="needs a guard"):
        simulate(SimConfig(duration=0.1, on_imu_loss="land"))


def _script(name):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_gnss_scripts_smoke_run(tmp_path, capsys):
    # The documented evaluations (docs/gnss.md), one seed and one cell each: they run, and
    # their JSON says what the full runs measure.
    ev = _script("gnss_eval")
    assert ev.main(["--seeds", "1", "--vehicles", "paper", "--sensors", "rtk", "--attacks", "resonance",
                    "--on-imu-loss", "land", "--nominal-hours", "0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    r = out["attacked"][0]
    assert r["isolated_imu"] == 1 and r["landed_within_1ms_3m"] == 1
    env = _script("gnss_envelope")
    png = tmp_path / "e.png"
    assert env.main(["--seeds", "1", "--rates", "10", "--noises", "0.5", "--delays", "0.15", "--calibrate", "1",
                     "--out", str(png), "--json"]) == 0
    cells = json.loads(capsys.readouterr().out)["cells"]
    assert png.stat().st_size > 10_000
    by = {c["velocity"]: c for c in cells}
    # 0.5 m fixes: with the velocity the vehicle holds and lands, without it it is lost.
    assert by[True]["held"] == 1.0 and by[True]["landed"] == 1.0
    assert by[False]["held"] == 0.0
