"""Any multirotor, and a failing motor is not an IMU attack (issue 17): layouts and rotor
tables, the motor-fault attack kinds, the actuator isolation in the closed loop, the C export
of a hexa, and a motor fault injected into a log."""

from __future__ import annotations

import math
import shutil
import subprocess

import numpy as np
import pytest

from imuguard import _core
from imuguard.attacks import AttackSet, parse
from imuguard.c_export import c_header
from imuguard.guard import DetectorConfig, GuardConfig
from imuguard.layout import CONTROL, DIAG, first
from imuguard.logs.frames import inject
from imuguard.logs.record import from_simulation
from imuguard.sim import SimConfig, simulate
from imuguard.vehicles import LAYOUTS, MAX_ROTORS, VehicleParams, load_preset, rotor_rows

QUAD = VehicleParams.example_125g()


def test_layouts_name_their_rotor_counts_and_check_their_tables():
    for name, n in LAYOUTS.items():
        if name == "custom":
            continue
        p = QUAD.replace(layout=name)
        assert p.rotor_count == n
        # Hover: all motors together carry the weight.
        assert n * p.thrust_coeff * p.hover_command() ** 2 == pytest.approx(p.mass * p.gravity, rel=1e-5)
    with pytest.raises(ValueError, match="layout"):
        QUAD.replace(layout="y6")
    with pytest.raises(ValueError, match="rotors"):
        QUAD.replace(rotors=((0.1, 0.1, 1, 1, 1),))  # a table needs the custom layout
    table = ((0.035, 0.035, 1, 1, 1), (-0.035, -0.035, 1, 1, 1), (0.035, -0.035, -1, 1, 1), (-0.035, 0.035, -1, 1, 1))
    c = QUAD.replace(layout="custom", rotors=table)
    assert c.rotor_count == 4 and c.hover_command() == pytest.approx(QUAD.hover_command(), rel=1e-6)
    with pytest.raises(ValueError, match="spin"):
        QUAD.replace(layout="custom", rotors=table[:3] + ((0.0, 0.05, 0.5, 1, 1),))
    with pytest.raises(ValueError, match="count"):
        QUAD.replace(layout="custom", rotors=table[:2])
    # A vehicle file's table: spin as text, scales by default 1.
    rows = rotor_rows([{"x": 0.1, "y": 0.2, "spin": "ccw"}, {"x": -0.1, "y": 0.2, "spin": "cw", "thrust_scale": 0.9}])
    assert rows == ((0.1, 0.2, 1.0, 1.0, 1.0), (-0.1, 0.2, -1.0, 0.9, 1.0))
    with pytest.raises(ValueError, match="spin"):
        rotor_rows([{"x": 0, "y": 0, "spin": "left"}])


def test_motor_rows_may_be_as_wide_as_the_vehicle():
    # Four commands need not be padded to eight; nine are refused, naming the argument.
    x0 = np.zeros(12)
    u4 = np.full((5, 4), QUAD.hover_command())
    a = _core.propagate(QUAD, 1e-3, x0, u4)
    b = _core.propagate(QUAD, 1e-3, x0, np.hstack([u4, np.zeros((5, 4))]))
    np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="u"):
        _core.propagate(QUAD, 1e-3, x0, np.zeros((5, MAX_ROTORS + 1)))


def test_motor_fault_specs():
    s = parse("motor-efficiency:motor=3,value=0.6,start=2")
    assert (s.motor, s.efficiency, s.channels) == (3, 0.6, ("motors",))
    assert parse("motor-loss:motor=2").efficiency == 0.0
    for bad, word in [("motor-efficiency:motor=1", "value"), ("motor-efficiency:value=0.5", "motor"),
                      ("motor-efficiency:motor=1,value=1.5", "value"), ("motor-loss:motor=0", "motor"),
                      ("motor-loss:motor=2.5", "motor"), ("motor-loss:motor=9", "motor"),
                      ("motor-loss:motor=1,axis=x", "axes")]:
        with pytest.raises(ValueError, match=word):
            parse(bad)
    # On the motors channel: each vehicle's efficiencies, faults multiplied, from their onset.
    a = AttackSet([["motor-efficiency:motor=2,value=0.5,start=1"], [], ["motor-loss:motor=1"]])
    e = a.apply("motors", 0.5, np.ones((3, MAX_ROTORS)))
    assert e[0].tolist() == [1.0] * 8 and e[2, 0] == 0.0 and e[2, 1:].tolist() == [1.0] * 7
    assert a.apply("motors", 1.5, np.ones((3, MAX_ROTORS)))[0, 1] == 0.5


def test_a_motor_beyond_the_vehicle_is_refused():
    with pytest.raises(ValueError, match="4 motors"):
        simulate(SimConfig(n=1, duration=0.01, attacks=[["motor-loss:motor=5"]]))


def _flights(vehicle, attacks, detector=None, duration=6.0, scenario="hover"):
    v = load_preset(vehicle)
    g = GuardConfig.preset("default", v)
    if detector is not None:
        g = GuardConfig(detector=detector, recovery_mode=g.recovery_mode)
    return simulate(SimConfig(n=len(attacks), vehicle=v, scenario=scenario, duration=duration,
                              attacks=[[a] for a in attacks], guard=g, seed=3))


def test_a_weak_motor_is_isolated_as_that_actuator_and_the_imu_keeps_flying():
    # Paper quad, motors 1 and 4 at 70 % from 4 s; hexa, motor 5 at 50 %.
    r = _flights("paper", ["motor-efficiency:motor=1,value=0.7,start=4", "motor-efficiency:motor=4,value=0.7,start=4"])
    for i, motor in enumerate((1, 4)):
        s = r.summary(i)
        assert (s["isolated"], s["isolated_motor"]) == ("actuator", motor)
        assert 0 < s["isolation_time"] - 4.0 < 0.1  # measured 19 ms
        assert s["motor_efficiency"] == pytest.approx(0.7, abs=0.05)
        assert s["recovery"]["active_from"] is None and not s["crashed"]  # no IMU-free recovery
    h = _flights("hexa", ["motor-efficiency:motor=5,value=0.5,start=4"]).summary(0)
    assert (h["isolated"], h["isolated_motor"]) == ("actuator", 5) and not h["crashed"]
    assert h["motor_efficiency"] == pytest.approx(0.5, abs=0.05)


def test_without_the_actuator_test_the_motor_is_blamed_on_the_imu():
    # The decision this issue changed, and why: the same fault with the test off isolates the
    # IMU and hands the controller the recovery, which loses the vehicle.
    d = DetectorConfig.from_preset(load_preset("paper"))
    off = DetectorConfig(**{**d.__dict__, "actuator_window": 0})
    s = _flights("paper", ["motor-efficiency:motor=1,value=0.7,start=4"], detector=off).summary(0)
    assert s["isolated"] == "imu" and s["isolated_motor"] is None and s["crashed"]


def test_the_hexa_isolates_the_papers_resonance_and_recovers():
    s = _flights("hexa", ["gyro-resonance:amplitude=3,freq=25,accel=5,start=4"], duration=10.0).summary(0)
    assert s["isolated"] == "imu" and s["isolation_time"] - 4.0 <= 0.05  # measured 3 ms
    assert not s["crashed"] and s["recovery"]["position_error_max"] < 0.1  # measured 1.4 cm over 31 s


def test_reallocation_uses_the_guards_estimate():
    # A hexa motor at 50 %: with re-allocation the hover error falls (measured 0.24 -> 0.02 m).
    v = load_preset("hexa")
    cfg = dict(n=1, vehicle=v, duration=8.0, attacks=[["motor-efficiency:motor=3,value=0.5,start=3"]],
               guard=GuardConfig.preset("default", v), seed=5)
    plain = simulate(SimConfig(**cfg)).summary(0)
    better = simulate(SimConfig(**cfg, reallocate=True)).summary(0)
    assert plain["isolated_motor"] == better["isolated_motor"] == 3
    assert better["position_error_max"] < 0.5 * plain["position_error_max"]


def test_a_hexa_exports_to_c_and_compiles(tmp_path):
    h = c_header(load_preset("hexa"))
    assert ".layout = IMUGUARD_LAYOUT_HEXA_X" in h and ".motor_count = 6" in h and ".actuator_window = 20" in h
    cc = shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler")
    f = tmp_path / "hexa.h"
    f.write_text(h)
    inc = str((__import__("pathlib").Path(__file__).resolve().parents[1] / "include"))
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-fsyntax-only", "-I" + inc, "-include",
                    "stdint.h", "-x", "c", str(f)], check=True)


def test_a_weak_motor_injected_into_a_log():
    r = simulate(SimConfig(n=1, duration=3.0, record_every=1, seed=1))
    rec = from_simulation(r, 0)
    out = inject(rec, ["motor-efficiency:motor=2,value=0.64,start=1"])
    u0, u1 = rec.motors["u"], out.motors["u"]
    late = rec.motors.t >= 1.0
    np.testing.assert_allclose(u1[late, 1], np.minimum(u0[late, 1] / 0.8, 1.0))
    np.testing.assert_array_equal(u1[~late], u0[~late])
    np.testing.assert_array_equal(u1[:, [0, 2, 3]], u0[:, [0, 2, 3]])
    with pytest.raises(ValueError, match="lost motor"):
        inject(rec, ["motor-loss:motor=1"])
    with pytest.raises(ValueError, match="4 motors"):
        inject(rec, ["motor-efficiency:motor=6,value=0.5"])


def test_the_diagnostics_carry_the_motor():
    r = _flights("paper", ["motor-efficiency:motor=2,value=0.7,start=4"])
    d = r.log["guard"][-1, 0]
    assert d[DIAG.isolated] == 4 and d[DIAG.motor] == 2
    assert d[DIAG.motor_efficiency] == pytest.approx(0.7, abs=0.05)
    assert r.log["u"].shape[-1] == MAX_ROTORS and not r.log["u"][:, 0, 4:].any()
    assert first(CONTROL.u, 4) == slice(CONTROL.u.start, CONTROL.u.start + 4)
    assert math.isfinite(float(d[DIAG.motor_efficiency]))


def test_the_embedded_hexa_sequence_flies_the_hexa_preset():
    # xtask's HEXA constants (the QEMU run's vehicle, IMUGUARD_VEHICLE=hexa) are the preset's.
    import re
    from pathlib import Path
    src = (Path(__file__).resolve().parents[1] / "xtask" / "src" / "vectors.rs").read_text()
    block = src[src.index("pub const HEXA_PARAMS"):src.index("pub const HEXA_NOMINAL")]
    got = {k: float(v) for k, v in re.findall(r"^\s+(\w+): ([0-9.e+-]+),$", block, re.M)}
    p = load_preset("hexa")
    for k in ("mass", "jx", "jy", "jz", "arm_length", "thrust_coeff", "drag_torque_coeff", "motor_time_constant",
              "linear_drag", "rotational_drag"):
        assert got[k] == pytest.approx(p.vehicle[k], rel=1e-9), k
    assert "IMUGUARD_LAYOUT_HEXA_X" in block and "motor_count: 6" in block
    arr = lambda name: [float(x) for x in re.search(name + r": \[f32; \d\] = \[([^\]]*)\]", src, re.S)  # noqa: E731
                        .group(1).replace("\n", " ").split(",") if x.strip()]
    assert arr("HEXA_NOMINAL") == pytest.approx(p.detector["nominal"], rel=1e-6)
    assert arr("HEXA_THRESHOLD") == pytest.approx(p.detector["threshold"], rel=1e-6)
    assert arr("HEXA_CHATTER_BAND") == pytest.approx(p.detector["chatter_band"], rel=1e-6)
    assert arr("HEXA_HEADING_DRIFT") == pytest.approx(
        [p.detector["heading_drift_nominal"], p.detector["heading_drift_threshold"]], rel=1e-6)
    assert "6.9813e-5" in src and "9.8067e-4" in src  # the [sensors] noise densities
    assert p.sensors["gyro"]["noise_density"] == 6.9813e-5 and p.sensors["accel"]["noise_density"] == 9.8067e-4
