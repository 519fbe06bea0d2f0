"""The RotorPy engine's compiled loop (``_core.RotorpySim``, ``quadsim::rotorpy``) against
RotorPy's own Python objects flown by the same engine (``compiled=False``): the same flight,
tick for tick, to rounding. Both draw the sensors' noise from numpy's legacy generator in
RotorPy's order, so any term ported wrong (a sign, a frame, a missing drag term, a noise
drawn out of order) shows as a mismatch of the logs."""

import numpy as np
import pytest

pytest.importorskip("rotorpy", reason='RotorPy is not installed (pip install "imuguard[rotorpy]")')

import rotorpy.sensors.imu  # noqa: E402

from imuguard import _core  # noqa: E402
from imuguard.guard import GuardConfig  # noqa: E402
from imuguard.rotorpy import engine  # noqa: E402
from imuguard.rotorpy.engine import simulate_rotorpy  # noqa: E402
from imuguard.rotorpy.vehicle import quad_params, shipped_file  # noqa: E402
from imuguard.sim import SimConfig  # noqa: E402
from imuguard.vehicles import load_preset  # noqa: E402

#: Log arrays of the vehicle's motion and of what the flight software read and commanded.
KEYS = ("p", "q", "omega", "gyro", "accel", "fused", "u", "heading", "position", "position_time")


def both(cfg, **kw):
    return simulate_rotorpy(cfg, compiled=False, **kw), simulate_rotorpy(cfg, compiled=True, **kw)


def largest_difference(a, b, keys=KEYS, rows=slice(None)):
    return max(float(np.max(np.abs(np.asarray(a.log[k], float)[rows] - np.asarray(b.log[k], float)[rows])))
               for k in keys)


def test_the_compiled_loop_flies_rotorpys_flight_through_an_attack_and_the_recovery():
    """The hummingbird with its shipped vehicle file and the default guard, the paper's
    resonance attack at 1 s. Before the isolation the two flights agree to rounding (measured
    1e-14; bound 1e-9); after it the guard's f32 feedback may round one way or the other
    (measured 7e-7 on the controller's inputs; bound 1e-4), and every decision is the same."""
    preset = load_preset(shipped_file("hummingbird"))
    cfg = SimConfig(vehicle=preset, duration=2.0, seed=4, guard=GuardConfig.preset("default", preset),
                    attacks=["gyro-resonance:amplitude=3,freq=25,accel=5,start=1"])
    py, rs = both(cfg)
    s_py, s_rs = py.summary(), rs.summary()
    assert s_py["isolated"] == s_rs["isolated"] == "imu"
    for key in ("isolation_time", "first_detection_time", "crashed", "false_alarm"):
        assert s_py[key] == s_rs[key], key
    before = py.t < s_py["isolation_time"]
    assert before.sum() > 90  # log rows (every 10 ticks)
    assert largest_difference(py, rs, rows=before) < 1e-9
    assert largest_difference(py, rs) < 1e-4
    np.testing.assert_array_equal(py.log["guard"][before], rs.log["guard"][before])
    assert s_rs["recovery"]["position_error_max"] == pytest.approx(s_py["recovery"]["position_error_max"],
                                                                   rel=1e-4)


class _EveryTermImu(rotorpy.sensors.imu.Imu):
    """RotorPy's Imu off its defaults: a mounting rotation and offset, initial biases, bias
    random walks (the engine builds it with no arguments)."""

    def __init__(self):
        c, s = np.cos(0.01), np.sin(0.01)
        super().__init__(
            accelerometer_params={"initial_bias": np.array([0.05, -0.02, 0.1]),
                                  "noise_density": np.array([0.002, 0.001, 0.003]),
                                  "random_walk": np.array([0.01, 0.02, 0.005])},
            gyroscope_params={"initial_bias": np.array([0.001, 0.002, -0.003]),
                              "noise_density": np.array([1e-4, 2e-4, 5e-5]),
                              "random_walk": np.array([1e-3, 5e-4, 2e-3])},
            R_BS=np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), p_BS=np.array([0.03, -0.01, 0.02]))


def test_every_term_of_the_port_matches_rotorpy(monkeypatch):
    """A vehicle with every aerodynamic term RotorPy has (the shipped ones have no blade
    flapping, the crazyflie no parasitic drag or translational lift), an IMU with every
    setting off its default, gusts, and a reference that moves: the two flights agree to
    rounding (measured 1e-13; bound 1e-9)."""
    base = quad_params("crazyflie")

    def params(name):
        p = dict(base)
        p.update(c_Dx=2e-3, c_Dy=3e-3, c_Dz=4e-3, k_h=1e-3, k_flap=1e-8, Ixy=0.0)
        return p

    monkeypatch.setattr(engine, "quad_params", params)
    monkeypatch.setattr(rotorpy.sensors.imu, "Imu", _EveryTermImu)
    preset = load_preset(shipped_file("crazyflie"))
    cfg = SimConfig(vehicle=preset, duration=1.5, seed=9, scenario="waypoints", record_every=1,
                    wind_model="gust:sigma=0.5,tau=0.5")
    py, rs = both(cfg, stop_at_crash=False)
    assert len(py.t) == 1500 and not py.summary()["crashed"]
    assert np.ptp(py.log["p"][:, 0, 0]) > 0.05  # it flew somewhere
    assert largest_difference(py, rs) < 1e-9


def test_the_compiled_loop_stops_at_a_crash_and_feeds_the_monitor_every_tick():
    """The paper's plain recovery loses the crazyflie (docs/foreign-vehicle.md): both paths end
    at the same crash row; a per-tick monitor sees the same ticks and diagnostics, and a
    block monitor the same ticks at once."""
    preset = load_preset(shipped_file("crazyflie"))
    cfg = SimConfig(vehicle=preset, duration=3.0, guard=GuardConfig.preset("paper", preset),
                    attacks=["gyro-resonance:amplitude=3,freq=25,accel=5,start=1.5"])
    seen = {"python": [], "compiled": []}
    py = simulate_rotorpy(cfg, compiled=False, monitor=lambda t, d: seen["python"].append((t, d.copy())))
    rs = simulate_rotorpy(cfg, compiled=True, monitor=lambda t, d: seen["compiled"].append((t, d.copy())))
    assert py.summary()["crashed"] and len(py.t) == len(rs.t) < 3000
    s_py, s_rs = py.summary(), rs.summary()
    for key in ("crash_time", "crash_reason", "isolated", "isolation_time", "first_detection_time"):
        assert s_py[key] == s_rs[key], key
    assert s_rs["recovery"]["position_error_max"] == pytest.approx(s_py["recovery"]["position_error_max"],
                                                                   rel=1e-3)
    a, b = seen["python"], seen["compiled"]
    assert [t for t, _ in a] == [t for t, _ in b]
    np.testing.assert_allclose(np.array([d for _, d in a]), np.array([d for _, d in b]), atol=1e-4)

    class Block:
        t = []

        def block(self, t, diag):
            assert diag.shape == (t.size, 1, a[0][1].shape[-1])
            self.t.extend(t.tolist())

    m = Block()
    simulate_rotorpy(cfg, monitor=m)
    assert m.t == [t for t, _ in a]


def test_recording_frames_takes_rotorpys_python_loop():
    preset = load_preset(shipped_file("hummingbird"))
    cfg = SimConfig(vehicle=preset, duration=0.05)
    frames = []
    simulate_rotorpy(cfg, record_frames=frames)
    assert len(frames) == 50
    with pytest.raises(ValueError, match="record_frames"):
        simulate_rotorpy(cfg, record_frames=[], compiled=True)


def test_the_fused_attitude_is_published_at_the_vehicle_files_rate_on_the_guards_ticks():
    """The vehicle file's attitude rate (400 Hz, 2.5 ticks of 1 ms) on the ticks the guard's
    clock marks fresh: 200 in 0.5 s, 2 and 3 ticks apart, and the published attitude changes
    only on them (until 2026-12-22 the engine published every
    round(2.5) = 2 ticks, 500 Hz, against the guard's 400 Hz clock). Both loops publish on
    the same ticks: their logged fused attitudes agree."""
    from imuguard.layout import FRAME, FRESH

    preset = load_preset(shipped_file("hummingbird"))
    assert preset.sensors["attitude"]["rate_hz"] == 400.0
    cfg = SimConfig(vehicle=preset, duration=0.5, record_every=1)
    frames = []
    py = simulate_rotorpy(cfg, record_frames=frames)
    fresh = np.array([int(f[FRAME.fresh]) & FRESH.attitude != 0 for f in frames])
    assert fresh.sum() == 200
    gaps = np.diff(np.flatnonzero(fresh))
    assert set(gaps.tolist()) == {2, 3}
    att = np.array([f[FRAME.attitude] for f in frames])
    changed = np.any(att[1:] != att[:-1], axis=1)
    assert not np.any(changed & ~fresh[1:])
    ticks = np.arange(1, 501)
    due = [engine.attitude_due(k * 1e-3, 1e-3, 400.0) for k in ticks]
    assert fresh.tolist() == due
    compiled = simulate_rotorpy(cfg, compiled=True)
    assert largest_difference(py, compiled, keys=("fused",)) < 1e-9


def _settings():
    """The compiled loop's settings for the hummingbird (RotorPy's own objects)."""
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.sensors.external_mocap import MotionCapture
    from rotorpy.sensors.imu import Imu
    from rotorpy.vehicles.multirotor import Multirotor

    p = quad_params("hummingbird")
    return engine._compiled_settings(Multirotor(p), SE3Control(p), Imu(), MotionCapture(sampling_rate=100.0),
                                     (0, 1, 2, 3), 10, 10, 0.02)


def test_rotorpy_sim_names_a_bad_setting_or_argument():
    vehicle, controller, imu, mocap, eng = _settings()
    for d, key, bad, match in [
        (vehicle, "mass", None, "missing mass"),
        (vehicle, "inertia", [1.0, 2.0], "inertia: 9 numbers, got 2"),
        (eng, "order", [0, 1, 1, 3], "not a permutation"),
        (eng, "pos_every", 0, "pos_every must be >= 1"),
        (controller, "kp_att", "high", "kp_att"),
    ]:
        d2 = dict(d)
        if bad is None:
            del d2[key]
        else:
            d2[key] = bad
        args = [d2 if x is d else x for x in (vehicle, controller, imu, mocap, eng)]
        with pytest.raises(ValueError, match=match):
            _core.RotorpySim(*args, [], 0)
    sim = _core.RotorpySim(vehicle, controller, imu, mocap, eng, [], 0)
    assert sim.normals_needed(0, 10) == 12 * 10 + 12  # one fix, at tick 0
    assert sim.normals_needed(5, 20) == 12 * 20 + 12 * 2  # fixes at ticks 10 and 20
    rec = np.zeros((10, 1, 200))
    ref = np.zeros((10, 10))
    with pytest.raises(ValueError, match="normals: 132 needed"):
        sim.run_block(0, np.zeros((1, 3)), ref, np.zeros(5), rec, 10, 1)
    with pytest.raises(ValueError, match="wind must have 10 or 1 rows"):
        sim.run_block(0, np.zeros((3, 3)), ref, np.zeros(132), rec, 10, 1)
    with pytest.raises(ValueError, match="within the 5 ticks"):
        sim.run_block(0, np.zeros((1, 3)), ref, np.zeros(132), rec, 5, 1)
