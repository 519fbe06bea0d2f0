"""Replay of flight logs: the CSV layout, attack injection, the guard's recorded-sequence run,
the replay on a simulated flight, and on the shared real logs (skipped when absent)."""

import json
import subprocess
import sys

import numpy as np
import pytest

from imuguard.guard import DetectorConfig
from imuguard.layout import BUS, CONTROL, DIAG, FEEDBACK, FRAME, FRESH
from imuguard.logs import from_simulation, read_log
from imuguard.logs.csvlog import write_csv
from imuguard.logs.frames import frames_from_record, inject
from imuguard.logs.replay import ReplayConfig, replay
from imuguard.sim import SimConfig, simulate

from conftest import data_file  # the shared real logs


_SIM = {}


def sim_record(duration=100.0, seed=4, scenario="figure8"):
    key = (duration, seed, scenario)
    if key not in _SIM:
        res = simulate(SimConfig(vehicle="paper", scenario=scenario, duration=duration, n=1, seed=seed,
                                 record_every=1))
        _SIM[key] = from_simulation(res)
    return _SIM[key]


def cli(*args):
    return subprocess.run([sys.executable, "-m", "imuguard.cli", *args], capture_output=True, text=True)


# --- the CSV layout ------------------------------------------------------------------------

def test_csv_layout_round_trip(tmp_path):
    rec = sim_record(12.0, 1, "hover").between(0.0, 3.0)
    path = write_csv(rec, tmp_path / "f.csv")
    back = read_log(path)
    assert back.format == "csv" and set(back.streams()) == set(rec.streams())
    t0 = min(x.t.min() for x in rec.streams().values())
    for name, s in rec.streams().items():
        b = back.streams()[name]
        assert np.allclose(b.t, s.t - t0), name
        for k in s.values:
            cols = slice(0, 2) if name == "attitude" else slice(None)  # its yaw is the heading's
            assert np.allclose(b[k][:, cols], s[k][:, cols]), (name, k)


def test_csv_minimal_and_bad_files(tmp_path):
    f = tmp_path / "m.csv"
    f.write_text("t,px,py,pz,yaw\n0,0,0,-1,0.1\n0.1,0.01,0,-1,0.1\n0.2,0.03,0,-1,0.1\n")
    r = read_log(f)
    assert r.imu is None and r.motors is None and r.attitude is None and len(r.position) == 3
    assert any("reference attitude" in n for n in r.notes)
    cases = {
        "t,px,py,yaw\n0,0,0,0\n": "missing required columns pz",
        "": "empty file",
        "t,px,py,pz,yaw\n": "no data rows",
        "t,px,py,pz,yaw,gx,gy\n0,0,0,0,0,0,0\n": "go together",
        "t,px,py,pz,yaw,m1,m2,m3,m4\n0,0,0,0,0,1500,0,0,0\n": "within 0..1",
    }
    for text, msg in cases.items():
        f.write_text(text)
        with pytest.raises(ValueError, match=msg) as e:
            read_log(f)
        assert str(f) in str(e.value)
    with pytest.raises(FileNotFoundError):
        read_log(tmp_path / "absent.csv")
    with pytest.raises(ValueError, match="unknown log type"):
        read_log(tmp_path / "x.txt")


# --- injection and the recorded-sequence run -------------------------------------------------

def test_injection_uses_the_simulator_attacks():
    rec = sim_record(12.0, 1, "hover")
    att = inject(rec, ["gyro-bias:axis=y,value=0.5,start=5", "position-bias:axis=x,value=2,start=6"])
    g0, g1 = rec.imu["gyro"], att.imu["gyro"]
    before, after = rec.imu.t < 5, rec.imu.t >= 5
    assert np.array_equal(g0[before], g1[before])
    assert np.allclose(g1[after, 1] - g0[after, 1], 0.5) and np.array_equal(g1[after, 0], g0[after, 0])
    d = att.position["p"] - rec.position["p"]
    assert np.allclose(d[att.position.t >= 6, 0], 2.0) and np.allclose(d[att.position.t < 6], 0.0)
    with pytest.raises(ValueError, match="unknown attack kind"):
        inject(rec, ["gyro-wobble:value=1"])
    bare = read_log_minimal()
    with pytest.raises(ValueError, match="no gyro stream"):
        inject(bare, ["gyro-bias:value=0.1"])


def read_log_minimal():
    from imuguard.logs.record import FlightRecord, stream

    t = np.arange(10) * 0.1
    return FlightRecord("x", "csv", position=stream(t, p=np.zeros((10, 3))), heading=stream(t, yaw=np.zeros(10)))


def test_guard_run_equals_step_by_step():
    """Guard.run over recorded frames gives the diagnostics of the same frames stepped one by
    one through the per-tick API (its attitude-fresh rule reproduced in the frames)."""
    rec = sim_record(12.0, 1, "hover")
    fr = frames_from_record(rec, 0.0, 4.0)
    t = fr[:, FRAME.t]
    # The per-tick API decides attitude freshness from its rate and its (f32) tick: make the
    # frames agree.
    dt = float(np.float32(1e-3))
    att = np.floor(t * 400 + 1e-9) != np.floor((t - dt) * 400 + 1e-9)
    fr[:, FRAME.fresh] = (fr[:, FRAME.fresh].astype(int) & ~FRESH.attitude) | (att * FRESH.attitude)
    from imuguard.vehicles import load_preset

    preset = load_preset("paper")
    det = DetectorConfig.from_preset(preset)
    from imuguard.guard import GuardConfig, make_guard

    g = GuardConfig(detector=det)
    mk = lambda: make_guard([preset.model_params()], g, 400.0)  # noqa: E731
    diag_run, fb_run = mk().run(fr)
    one = mk()
    bus = np.zeros((1, BUS.width))
    out = np.zeros((1, CONTROL.width))
    fb, dg = np.zeros((1, FEEDBACK.width)), np.zeros((1, DIAG.width))
    rows = []
    for k in range(fr.shape[0]):
        f = fr[k]
        bus[0, BUS.gyro] = f[FRAME.gyro]
        bus[0, BUS.accel] = f[FRAME.accel]
        bus[0, BUS.heading] = f[FRAME.heading]
        bus[0, BUS.heading_fresh] = float(int(f[FRAME.fresh]) & FRESH.heading != 0)
        bus[0, BUS.position] = f[FRAME.position]
        bus[0, BUS.position_time] = f[FRAME.position_time]
        bus[0, BUS.position_fresh] = float(int(f[FRAME.fresh]) & FRESH.position != 0)
        out[0, CONTROL.u] = f[FRAME.u_prev]
        out[0, CONTROL.fused] = f[FRAME.attitude]
        one.step(f[FRAME.t], bus, out, fb, dg)
        rows.append(dg[0].copy())
    assert np.array_equal(np.array(rows), diag_run)
    with pytest.raises(ValueError, match="frames"):
        mk().run(np.zeros((3, 5)))


# --- the replay on a simulated flight --------------------------------------------------------

def test_replay_of_a_simulated_flight():
    rec = sim_record()
    r = replay(rec, ReplayConfig(vehicle="paper"))
    assert r["skipped"] == {}
    ar = r["attitude_recovery"]
    # measured 2026-12-15: 2.55 deg roll, 1.68 deg pitch RMS, all valid; bounds 1.5x above, a
    # third below (an error near zero would mean the log's own attitude leaked into the estimate)
    assert 0.85 <= ar["roll_rms_deg"] <= 3.8 and 0.55 <= ar["pitch_rms_deg"] <= 2.5 and ar["valid_fraction"] > 0.95
    assert r["guard"]["false_alarms_held_out"] == 0 and r["isolated"] is None
    hit = replay(rec, ReplayConfig(vehicle="paper"), ["gyro-resonance:amplitude=3,freq=25,start=75"])
    assert hit["attack"]["delay_s"] is not None and 0.0 <= hit["attack"]["delay_s"] <= 0.008  # measured 3 ms
    assert hit["isolated"] == "imu" and hit["attack"]["isolated"] == "imu"
    with pytest.raises(ValueError, match="inside the calibration part"):
        replay(rec, ReplayConfig(vehicle="paper"), ["gyro-bias:value=0.1,start=10"])
    with pytest.raises(TypeError, match="FlightRecord"):
        replay({"t": [0.0]})
    with pytest.raises(TypeError, match="ReplayConfig"):
        replay(rec, {"vehicle": "paper"})
    with pytest.raises(TypeError, match="not one string"):
        inject(rec, "gyro-bias:value=1")
    with pytest.raises(ValueError, match="calibration_fraction"):
        ReplayConfig(calibration_fraction=0.0)


# --- the shared real logs ----------------------------------------------------------------

_REAL = {}


def real(rel, *attacks):
    key = (rel, attacks)
    if key not in _REAL:
        r = replay(read_log(data_file(rel)), ReplayConfig(), list(attacks))
        r.pop("_series")
        _REAL[key] = r
    return _REAL[key]


def test_ardupilot_log_replay_and_the_crash():
    r = real("ardupilot_log171/log171.bin")
    ns = r["nominal_stretch"]
    assert 60 < ns["from"] < 90 and 200 < ns["to"] < 225  # airborne, before the loss of control
    ar = r["attitude_recovery"]
    # measured 2026-12-15: 1.31 / 1.73 deg (held out 1.13 / 1.35); 1.5x above, a third below
    assert 0.43 <= ar["roll_rms_deg"] <= 2.0 and 0.57 <= ar["pitch_rms_deg"] <= 2.6
    assert 0.37 <= ar["held_out"]["roll_rms_deg"] <= 1.7 and 0.45 <= ar["held_out"]["pitch_rms_deg"] <= 2.0
    g = r["guard"]
    assert g["false_alarms_held_out"] == 0 and g["rate_hz"] == pytest.approx(50, abs=1)
    # The crash at the end of the log (pitch to 86 deg at ~227.5 s) is a loss of control, not
    # judged: the guard judges controlled flight only, and says so.
    assert 220 < g["loss_of_control_at"] < 229 and r["detections"] == [] and r["isolated"] is None
    lost = [x for x in g["stretches"] if x["reason"] == "loss of control"]
    assert len(lost) == 1 and lost[0]["from"] == pytest.approx(g["loss_of_control_at"], abs=0.05)
    # judged: the held-out part of the airborne stretch (the first half calibrates), less nothing
    assert 0.35 < g["judged_fraction"] < 0.5 and g["judged_s"] == pytest.approx(g["held_out"][1] - g["held_out"][0], abs=1.0)
    assert set(g["not_judged_s"]) == {"on the ground", "take-off or landing", "calibration part (self-calibration)",
                                      "loss of control"}


def test_injected_resonance_in_the_real_ardupilot_log():
    r = real("ardupilot_log171/log171.bin", "gyro-resonance:amplitude=3,freq=7,start=180")
    a = r["attack"]
    # measured 0.137 s (the log's 50 Hz IMU sees a 7 Hz tone late)
    assert a["delay_s"] is not None and 0.0 <= a["delay_s"] <= 0.3 and a["isolated"] == "imu"
    assert r["guard"]["false_alarms_held_out"] == 0


#: measured 2026-12-15 (roll, pitch RMS deg): Horizontal 5.43 / 3.66, Vertical 5.69 / 5.48,
#: StraightLine 2.53 / 2.20 (docs/logs.md); the bounds sit 1.3x above (the old 7 deg allowed
#: 1.9x on Horizontal's pitch) and a third below.
PHANTOM = {"Horizontal": (5.43, 3.66), "Vertical": (5.69, 5.48), "StraightLine": (2.53, 2.20)}


@pytest.mark.parametrize("path", sorted(PHANTOM))
def test_phantom_paths_attitude_recovery(path):
    r = real(f"ansfl_phantom4/{path}/path_1/GT.csv")
    ar = r["attitude_recovery"]
    # The paper's 3 deg target holds on none of the three paths over both axes; these bounds
    # catch a regression, not a success.
    roll, pitch = PHANTOM[path]
    assert roll / 3 <= ar["roll_rms_deg"] <= 1.3 * roll and pitch / 3 <= ar["pitch_rms_deg"] <= 1.3 * pitch, ar
    assert ar["valid_fraction"] > 0.9
    assert "guard" in r["skipped"] and "imu" in r["skipped"]["guard"]


def test_phantom_whole_flight_with_wind():
    r = real("ansfl_phantom4/StraightLine/RAW/Jul-7th-2022-11-10AM-Flight-Airdata.csv")
    ar = r["attitude_recovery"]
    assert ar["calibration"]["wind_specific_force"] is not None
    # measured 2026-12-15: held out 1.88 / 2.90 deg (1.3x and 1.2x below the bounds)
    assert 0.6 <= ar["held_out"]["roll_rms_deg"] < 2.5 and 0.95 <= ar["held_out"]["pitch_rms_deg"] < 3.5


def test_px4_logs_say_what_was_skipped():
    # x, y never aided (xy_valid false): nothing position-based runs, and the report says why
    for rel in ("px4_ulog/sample_log_small.ulg", "px4_ulog/sample.ulg", "px4_ulog/sample_appended_multiple.ulg"):
        r = real(rel)
        assert r["samples"] > 1000 and r["duration"] > 5
        assert "xy_valid false" in r["skipped"]["guard"] and "xy_valid false" in r["skipped"]["attitude_recovery"]
        assert r["guard"]["judged_s"] == 0


# --- the command line ------------------------------------------------------------------------

def test_cli_replay_json_plot_and_errors(tmp_path):
    csv = write_csv(sim_record(12.0, 1, "hover"), tmp_path / "f.csv")
    png = tmp_path / "r.png"
    r = cli("replay", str(csv), "--json", "--plot", str(png))
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert {"samples", "duration", "detections", "isolated", "attitude_recovery", "skipped"} <= set(s)
    assert {"roll_rms_deg", "pitch_rms_deg", "valid_fraction"} <= set(s["attitude_recovery"])
    assert "guard" in s["skipped"]  # 12 s is too short to calibrate the detector; it says so
    assert png.read_bytes()[:4] == b"\x89PNG"
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    for args in (["replay", str(bad)], ["replay", str(tmp_path / "none.ulg")], ["replay", str(csv), "--inject", "x"],
                 ["replay", str(csv), "--plot", str(png)], ["replay", str(csv), "--nominal", "5:1"]):
        r = cli(*args)
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, (args, r.stderr)
