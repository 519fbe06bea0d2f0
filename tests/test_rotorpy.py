"""RotorPy's world against ours: the frame, quaternion and motor conversions, checked on the
two simulators' own dynamics (a wrong sign anywhere shows as a mismatch), and the vehicle
files imported from RotorPy's vehicles."""

import json
from types import SimpleNamespace

import numpy as np
import pytest

from imuguard import _core
from imuguard.layout import TRUTH, first
from imuguard.rotorpy import frames
from imuguard.vehicles import load_preset

rotorpy = pytest.importorskip("rotorpy", reason='RotorPy is not installed (pip install "imuguard[rotorpy]")')
from rotorpy.sensors.imu import Imu  # noqa: E402
from rotorpy.vehicles.multirotor import Multirotor  # noqa: E402

from imuguard.rotorpy.vehicle import ROTORPY_GRAVITY, VEHICLES, quad_params, vehicle_fields, vehicle_toml  # noqa: E402


def random_rotation_xyzw(rng):
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def quat_matrix_wxyz(q):
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def test_the_frame_map_is_a_rotation_and_its_own_inverse():
    rng = np.random.default_rng(1)
    v = rng.normal(size=(5, 3))
    np.testing.assert_array_equal(frames.to_ned(frames.to_ned(v)), v)
    q = np.array([random_rotation_xyzw(rng) for _ in range(5)])
    np.testing.assert_allclose(frames.quat_from_ned(frames.quat_to_ned(q)), q)
    # R_ned = F R_rotorpy F, F = diag(1, -1, -1): the body-to-world rotation of a vector.
    from scipy.spatial.transform import Rotation

    for qi, vi in zip(q, v):
        r_rp = Rotation.from_quat(qi).as_matrix()
        got = quat_matrix_wxyz(frames.quat_to_ned(qi)) @ frames.to_frd(vi)
        np.testing.assert_allclose(got, frames.to_ned(r_rp @ vi), atol=1e-12)
    # Up is -down; RotorPy's y (left, west) is -east.
    np.testing.assert_array_equal(frames.to_ned([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0])


@pytest.mark.parametrize("name", VEHICLES)
def test_the_two_rigid_bodies_agree_through_the_conversions(name):
    """The truth simulator's dynamics (quadsim, through the vehicle file's parameters, with
    RotorPy's gravity and inertia) and RotorPy's own (its aerodynamics off: our truth has
    none of it), in random states under random rotor speeds: the same linear and angular
    accelerations once converted. A wrong frame sign, quaternion order or motor mapping
    breaks this (checked below with one)."""
    p = quad_params(name)
    f, _ = vehicle_fields(p)
    order = frames.motor_order(p["rotor_pos"], p["rotor_directions"])
    spec = SimpleNamespace(mass=f["mass"], jx=f["jx"], jy=f["jy"], jz=p["Izz"], arm_length=f["arm_length"],
                           thrust_coeff=f["thrust_coeff"], drag_torque_coeff=f["drag_torque_coeff"],
                           motor_time_constant=f["motor_time_constant"], linear_drag=0.0, rotational_drag=0.0,
                           gravity=ROTORPY_GRAVITY, layout="x")
    fleet = _core.Fleet([spec])
    mr = Multirotor(p, aero=False)
    w_max = f["max_rotor_speed"]
    rng = np.random.default_rng(7)

    def ours(x_rp, v_rp, q_rp, w_rp, speeds, order):
        x = np.zeros((1, TRUTH.width))
        x[0, TRUTH.p] = frames.to_ned(x_rp)
        x[0, TRUTH.v] = frames.to_ned(v_rp)
        x[0, TRUTH.q] = frames.quat_to_ned(q_rp)
        x[0, TRUTH.omega] = frames.to_frd(w_rp)
        u = frames.commands_from_speeds(speeds, order, w_max)[None, :]
        x[0, first(TRUTH.rotors, 4)] = u  # at their commands: no motor lag in the step
        v0, w0, dt = x[0, TRUTH.v].copy(), x[0, TRUTH.omega].copy(), 1e-6
        fleet.step(x, u, np.zeros((1, 3)), dt, np.zeros((1, 3)), np.zeros(1, bool), np.zeros(1))
        return (x[0, TRUTH.v] - v0) / dt, (x[0, TRUTH.omega] - w0) / dt

    worst_wrong = 0.0
    for _ in range(20):
        x_rp = np.array([0.0, 0.0, 10.0]) + rng.normal(size=3)  # airborne (ours has a ground)
        v_rp, q_rp, w_rp = rng.normal(size=3), random_rotation_xyzw(rng), rng.normal(size=3)
        speeds = w_max * rng.uniform(0.3, 0.9, 4)
        state = {"x": x_rp, "v": v_rp, "q": q_rp, "w": w_rp, "wind": np.zeros(3), "rotor_speeds": speeds}
        sdot = mr._s_dot_fn(0.0, Multirotor._pack_state(state), speeds)
        vdot_rp, wdot_rp = sdot[3:6], sdot[10:13]
        vdot, wdot = ours(x_rp, v_rp, q_rp, w_rp, speeds, order)
        np.testing.assert_allclose(vdot, frames.to_ned(vdot_rp), rtol=1e-4, atol=1e-4 * ROTORPY_GRAVITY)
        scale = np.abs(wdot_rp).max()
        np.testing.assert_allclose(wdot, frames.to_frd(wdot_rp), rtol=1e-4, atol=1e-4 * scale)
        # The same with two motors swapped: the check must see it.
        wrong = (order[2], order[1], order[0], order[3])
        _, wdot_wrong = ours(x_rp, v_rp, q_rp, w_rp, speeds, wrong)
        worst_wrong = max(worst_wrong, np.abs(wdot_wrong - frames.to_frd(wdot_rp)).max() / scale)
    assert worst_wrong > 0.05


def test_rotorpys_imu_at_hover_reads_our_specific_force():
    """At rest, RotorPy's accelerometer reads +g along body z up; converted, our -g along z
    down (the FRD specific force of a hovering vehicle); its gyro reads the body rates."""
    imu = Imu()
    state = {"x": np.zeros(3), "v": np.zeros(3), "q": np.array([0.0, 0.0, 0.0, 1.0]), "w": np.array([0.1, 0.2, 0.3])}
    m = imu.measurement(state, {"vdot": np.zeros(3), "wdot": np.zeros(3)}, with_noise=False)
    np.testing.assert_allclose(frames.to_frd(m["accel"]), [0.0, 0.0, -ROTORPY_GRAVITY])
    np.testing.assert_allclose(frames.to_frd(m["gyro"]), [0.1, -0.2, -0.3])


def test_motor_order_checks_positions_and_spins():
    p = quad_params("hummingbird")
    assert frames.motor_order(p["rotor_pos"], p["rotor_directions"]) == (1, 3, 0, 2)
    with pytest.raises(ValueError, match="spins the other way"):
        frames.motor_order(p["rotor_pos"], -np.asarray(p["rotor_directions"]))
    plus = {"r1": [0.1, 0.0, 0.0], "r2": [0.0, -0.1, 0.0], "r3": [-0.1, 0.0, 0.0], "r4": [0.0, 0.1, 0.0]}
    with pytest.raises(ValueError, match="diagonals"):
        frames.motor_order(plus, p["rotor_directions"])
    u = np.array([0.1, 0.2, 0.3, 0.4])
    np.testing.assert_allclose(frames.commands_from_speeds(frames.speeds_from_commands(u, (1, 3, 0, 2), 1500.0),
                                                           (1, 3, 0, 2), 1500.0), u)


@pytest.mark.parametrize("name", VEHICLES)
def test_a_vehicle_file_from_rotorpy_loads_and_hovers_where_rotorpy_does(name, tmp_path):
    path = tmp_path / f"{name}.toml"
    path.write_text(vehicle_toml(name))
    preset = load_preset(str(path))
    p = quad_params(name)
    m = preset.model_params()
    assert m.mass == p["mass"] and m.jx == p["Ixx"] and m.motor_time_constant == p["tau_m"]
    assert m.thrust_coeff == pytest.approx(p["k_eta"] * p["rotor_speed_max"] ** 2, rel=1e-6)
    # The hover command is RotorPy's hover rotor speed over its maximum.
    w_hover = np.sqrt(p["mass"] * ROTORPY_GRAVITY / (4 * p["k_eta"]))
    assert preset.vehicle["hover_command"] == pytest.approx(w_hover / p["rotor_speed_max"], abs=1e-4)
    assert m.jz <= m.jx + m.jy
    text = path.read_text()
    assert "k_z" in text  # the induced inflow has no counterpart: said, not dropped
    assert all(k in preset.sensors for k in ("gyro", "accel", "attitude", "heading", "position"))


def test_the_cli_writes_a_vehicle_file_the_other_commands_take(tmp_path, capsys):
    from imuguard.cli import main

    out = tmp_path / "hb.toml"
    assert main(["vehicle", "from-rotorpy", "hummingbird", "--out", str(out), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["vehicle"] == "rotorpy-hummingbird" and r["fields"]["mass"] == 0.5 and out.is_file()
    assert any("k_z" in n for n in r["notes"])
    # --vehicle takes the file: without a calibrated [detector] table the guard says so.
    with pytest.raises(SystemExit) as e:
        main(["simulate", "--vehicle", str(out), "--duration", "1"])
    assert e.value.code == 2 and "no calibrated [detector] table" in capsys.readouterr().err


@pytest.mark.parametrize("name,bound_m", [("hummingbird", 0.03), ("crazyflie", 0.03)])
def test_rotorpys_own_controller_holds_hover_on_our_flight_software(name, bound_m, tmp_path):
    """The closed loop without a guard: RotorPy's dynamics, sensors and SE3Control, fed our
    fusion and the delayed motion capture, hold a hover (measured max error 0.8 cm for the
    hummingbird in 5 s; the bound is 3 cm), and the logs are in our frames (the vehicle starts
    1 m above ground: z = -1 m NED; level: w = 1)."""
    from imuguard.rotorpy.engine import simulate_rotorpy
    from imuguard.sim import SimConfig

    path = tmp_path / f"{name}.toml"
    path.write_text(vehicle_toml(name))
    r = simulate_rotorpy(SimConfig(vehicle=str(path), duration=5.0, seed=3))
    assert not r.crashed[0]
    assert 1e-4 < r.position_error_max[0] < bound_m
    assert r.log["p"][0, 0, 2] == pytest.approx(-1.0, abs=0.01)
    assert r.log["q"][0, 0, 0] == pytest.approx(1.0, abs=1e-3)


def test_the_paper_attack_is_isolated_on_rotorpy_with_the_shipped_thresholds():
    """RotorPy's hummingbird with its shipped vehicle file (thresholds calibrated on RotorPy
    flights): the paper's resonance attack is isolated on the IMU within 50 ms (measured 3 ms)
    and the recovery keeps it flying (3 s of it here; measured max error 4.8 cm, bound 15 cm)."""
    from imuguard.cli.args import vehicle
    from imuguard.guard import GuardConfig
    from imuguard.rotorpy.engine import simulate_rotorpy
    from imuguard.sim import SimConfig

    preset = load_preset(vehicle("hummingbird"))
    r = simulate_rotorpy(SimConfig(vehicle=preset, duration=8.0, guard=GuardConfig.preset("default", preset),
                                   attacks=["gyro-resonance:amplitude=3,freq=25,accel=5,start=5"]))
    s = r.summary()
    assert s["isolated"] == "imu" and 5.0 <= s["isolation_time"] <= 5.05
    assert not s["crashed"] and not s["false_alarm"]
    assert 0.005 < s["recovery"]["position_error_max"] < 0.15


def test_export_c_no_ins_writes_the_ins_step_test_off(tmp_path):
    """``--no-ins`` (for the Cortex-M4F library, built without the INS step test, whose
    imuguard_init refuses a config that turns it on): the thresholds 1e30, everything else
    as without it."""
    import re

    from imuguard.cli import main

    on, off = tmp_path / "on.h", tmp_path / "off.h"
    assert main(["export-c", "hexa", "--out", str(on)]) == 0
    assert main(["export-c", "hexa", "--no-ins", "--out", str(off)]) == 0
    a, b = on.read_text().splitlines(), off.read_text().splitlines()
    differ = [(x, y) for x, y in zip(a, b) if x != y]
    assert len(a) == len(b) and len(differ) == 1
    thr = lambda line: [float(v) for v in re.search(r"\{([^}]*)\}", line).group(1).replace("f", "").split(",")]
    assert ".ins_threshold" in differ[0][0] and max(thr(differ[0][0])) < 1e3
    assert thr(differ[0][1]) == [1e30, 1e30]


def test_export_c_writes_the_f32_the_python_guard_uses(tmp_path, capsys):
    """The header's initialisers, read back, are the vehicle file's model and the default
    guard's detector, to the f32; it compiles against include/imuguard.h (where a C compiler
    is present). The C library's tick-by-tick parity on a RotorPy flight is
    scripts/export_c_check.py (CI)."""
    import re
    import shutil
    import subprocess
    from pathlib import Path

    from imuguard.cli import main
    from imuguard.cli.args import vehicle
    from imuguard.guard import GuardConfig

    out = tmp_path / "hb.h"
    assert main(["export-c", "hummingbird", "--out", str(out)]) == 0
    text = out.read_text()
    preset = load_preset(vehicle("hummingbird"))
    m, d = preset.model_params(), GuardConfig.preset("default", preset).detector
    got = {k: float(v) for k, v in re.findall(r"\.(\w+) = (-?[0-9.e+-]+)f", text)}
    for k in ("mass", "jx", "jz", "thrust_coeff", "motor_time_constant", "linear_drag"):
        assert np.float32(got[k]) == np.float32(getattr(m, k)), k
    thr = [float(x) for x in re.search(r"\.threshold = \{([^}]*)\}", text).group(1).replace("f", "").split(",")]
    np.testing.assert_array_equal(np.float32(thr), np.float32(d.threshold))
    assert "IMUGUARD_DETECTOR_INNOVATION" in text and "IMUGUARD_RECOVERY_OBSERVER" in text
    with pytest.raises(SystemExit):
        main(["export-c", "hummingbird", "--out", str(out)])  # exists, no --force
    capsys.readouterr()
    cc = shutil.which("cc")
    if cc:
        include = Path(__file__).resolve().parent.parent / "include"
        subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-fsyntax-only", f"-I{include}",
                        "-include", "stdint.h", "-x", "c", str(out)], check=True)


def test_the_vehicle_files_sensor_noise_is_rotorpys_in_our_convention(tmp_path):
    """Our density convention is sigma = density * sqrt(rate); RotorPy's Imu draws its scale
    times sqrt(500 / 2) per sample whatever rate it is called at. The file's densities at
    1 kHz must reproduce the spread RotorPy's sensor actually has (measured, 20,000 samples)."""
    path = tmp_path / "hb.toml"
    path.write_text(vehicle_toml("hummingbird"))
    s = load_preset(str(path)).sensors
    np.random.seed(5)
    imu = Imu()
    state = {"x": np.zeros(3), "v": np.zeros(3), "q": np.array([0.0, 0.0, 0.0, 1.0]), "w": np.zeros(3)}
    m = [imu.measurement(state, {"vdot": np.zeros(3), "wdot": np.zeros(3)}) for _ in range(20000)]
    gyro_sd = np.std([x["gyro"] for x in m], axis=0)
    accel_sd = np.std([x["accel"] for x in m], axis=0)
    rate = s["gyro"]["rate_hz"]
    np.testing.assert_allclose(gyro_sd, s["gyro"]["noise_density"] * np.sqrt(rate), rtol=0.03)
    np.testing.assert_allclose(accel_sd, s["accel"]["noise_density"] * np.sqrt(rate), rtol=0.03)


def test_a_campaign_on_rotorpy_flies_one_flight_per_batch_and_resumes_by_run(tmp_path):
    """``CampaignConfig(engine="rotorpy")``: every run is a RotorPy flight of the vehicle as
    shipped (the built-in engine gives other numbers for the same seeds), the attacked case is
    isolated, the nominal one is not; an interrupted campaign flies only its missing runs, and
    flies them as before (the same seeds give the same row)."""
    from imuguard.campaigns import CampaignConfig, run_campaign
    from imuguard.campaigns.store import read_rows
    from imuguard.rotorpy.vehicle import shipped_file

    suite = tmp_path / "s.toml"
    suite.write_text('name = "s"\n[[case]]\nname = "hover"\nduration = 2.5\n'
                     '[[case]]\nname = "res"\nduration = 2.5\n'
                     'attack = "gyro-resonance:amplitude=3,freq=25,accel=5,start=1.5"\nexpect = "imu"\n')
    cfg = CampaignConfig(suite=str(suite), runs=1, presets=("default",), vehicle="hummingbird",
                         spread=0.0, engine="rotorpy", workers=1)
    csv = tmp_path / "r.csv"
    res = run_campaign(cfg, results=str(csv))
    rows = {r["case"]: r for r in res.rows}
    assert res.to_json()["engine"] == "rotorpy"
    assert rows["res"]["isolated"] == "imu" and 1.5 <= rows["res"]["isolation_time"] <= 1.55
    assert rows["hover"]["isolated"] == "" and not rows["hover"]["crashed"]
    builtin = run_campaign(CampaignConfig(suite=str(suite), runs=1, presets=("default",),
                                          vehicle=shipped_file("hummingbird"), spread=0.0, workers=1))
    assert {r["case"]: r["seed"] for r in builtin.rows} == {k: r["seed"] for k, r in rows.items()}
    assert builtin.rows[0]["position_error_max"] != rows[builtin.rows[0]["case"]]["position_error_max"]
    # Interrupted after the first flight: the second is flown again, to the same row.
    lines = csv.read_text().splitlines()
    csv.write_text("\n".join(lines[:2]) + "\n")
    again = run_campaign(cfg, results=str(csv))
    assert len(again.rows) == 2 and len(read_rows(csv)) == 2
    lost = next(r for r in res.rows if r["case"] not in lines[1])
    redo = next(r for r in again.rows if r["case"] == lost["case"])
    assert {k: str(v) for k, v in redo.items()} == {k: str(v) for k, v in lost.items()}
    with pytest.raises(ValueError, match="spread must be 0"):
        CampaignConfig(engine="rotorpy", spread=0.1)
    with pytest.raises(ValueError, match="unknown engine"):
        CampaignConfig(engine="gazebo")
    with pytest.raises(ValueError, match="needs a RotorPy vehicle file"):
        run_campaign(CampaignConfig(suite=str(suite), runs=1, spread=0.0, engine="rotorpy"))


def test_a_rotorpy_flight_ends_at_its_crash_with_the_same_result():
    """The paper's plain recovery loses RotorPy's crazyflie within a second of the isolation
    (docs/foreign-vehicle.md). Stopping the flight at the crash gives the same summary as flying
    on, with fewer log rows."""
    from imuguard.guard import GuardConfig
    from imuguard.rotorpy.engine import simulate_rotorpy
    from imuguard.rotorpy.vehicle import shipped_file
    from imuguard.sim import SimConfig

    preset = load_preset(shipped_file("crazyflie"))
    cfg = SimConfig(vehicle=preset, duration=3.0, guard=GuardConfig.preset("paper", preset),
                    attacks=["gyro-resonance:amplitude=3,freq=25,accel=5,start=1.5"])
    short, full = simulate_rotorpy(cfg), simulate_rotorpy(cfg, stop_at_crash=False)
    assert full.summary()["crashed"] and full.summary()["isolated"] == "imu"
    # (as JSON text: the crashed flight's error metrics are NaN, which equals nothing)
    assert json.dumps(short.summary(), sort_keys=True) == json.dumps(full.summary(), sort_keys=True)
    assert len(short.t) < len(full.t) - 10


def test_the_nominal_hour_script_counts_held_out_flights(tmp_path, capsys):
    """``scripts/rotorpy_nominal_hour.py`` (the flight-hour check of docs/foreign-vehicle.md),
    one short flight: it reports the flight time, no isolation, and seeds the calibration never
    flew; an attacked suite is refused."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "nominal_hour", Path(__file__).resolve().parent.parent / "scripts" / "rotorpy_nominal_hour.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    suite = tmp_path / "s.toml"
    suite.write_text('name = "s"\n[[case]]\nname = "hover"\nduration = 2.5\n')
    rc = script.main(["--vehicles", "hummingbird", "--wind", "none", "--runs", "1", "--suite", str(suite),
                      "--workers", "1", "--out", str(tmp_path / "out"), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert out["total"]["flight_hours"] == pytest.approx(2.5 / 3600)
    assert out["total"]["isolations"] == 0 and out["campaigns"][0]["flights"] == 1
    assert not 1000 <= out["total"]["seeds"][0] < 11000
    attacked = tmp_path / "a.toml"
    attacked.write_text('name = "a"\n[[case]]\nname = "x"\nduration = 0.5\nattack = "gyro-bias:value=1,start=0.2"\n')
    with pytest.raises(SystemExit, match="attacked cases"):
        script.main(["--vehicles", "hummingbird", "--wind", "none", "--runs", "1", "--suite", str(attacked),
                     "--workers", "1", "--out", str(tmp_path / "out2")])
