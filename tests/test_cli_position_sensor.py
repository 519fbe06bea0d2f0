"""``--position-sensor`` and ``--altitude`` on the command line (simulate, calibrate, campaign):
bad specs are one-line usage errors, the spec reaches the flights and the JSON, a campaign
directory resumes only with the sensor it was flown with."""

import csv
import json
import pickle
import subprocess
import sys
from importlib import resources

import numpy as np
import pytest

from imuguard.campaigns import CampaignConfig
from imuguard.campaigns.store import check_resume


def run(*args):
    return subprocess.run([sys.executable, "-m", "imuguard.cli", *args], capture_output=True, text=True, timeout=300)


def one_line_error(r, words):
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, (r.returncode, r.stderr[-500:])
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr[-500:]
    assert words in lines[0], lines[0]


def error_max(out_dir):
    """The largest position error of a campaign's runs (m)."""
    with (out_dir / "results.csv").open() as f:
        return max(float(r["position_error_max"]) for r in csv.DictReader(f))


@pytest.fixture
def paper_copy(tmp_path):
    """A copy of the paper preset's file (a --write that went wrong must not touch the package's)."""
    path = tmp_path / "paper.toml"
    path.write_text(resources.files("imuguard.vehicles").joinpath("presets", "paper.toml").read_text())
    return path


@pytest.fixture
def hover_suite(tmp_path):
    path = tmp_path / "hover.toml"
    path.write_text('name = "hover"\n[[case]]\nname = "hover"\nduration = 3.0\n')
    return path


BAD = [
    ("bad kind", ["--position-sensor", "lidar"], "kind must be one of mocap, rtk, gnss, got 'lidar'"),
    ("bad key", ["--position-sensor", "gnss:rte=5"], "unknown key 'rte'"),
    ("value not a number", ["--position-sensor", "gnss:rate=fast"], "rate must be a number, got 'fast'"),
    ("value out of range", ["--position-sensor", "rtk:dropout=1"], "dropout must be in [0, 1)"),
    ("bad nav", ["--position-sensor", "gnss:nav=kalman"], "nav must be one of fixes, ins"),
    ("not key=value", ["--position-sensor", "gnss:rate"], "is not key=value"),
]


@pytest.mark.parametrize("command", ["simulate", "calibrate", "campaign"])
@pytest.mark.parametrize("name,args,words", BAD, ids=[b[0] for b in BAD])
def test_a_bad_spec_is_one_line_naming_it(command, name, args, words):
    r = run(command, *(["paper"] if command == "calibrate" else []), *args)
    one_line_error(r, words)
    assert "--position-sensor" in r.stderr


def test_bad_altitude_is_one_line():
    one_line_error(run("simulate", "--altitude", "0.1"), "0.2 to 500 m")
    one_line_error(run("simulate", "--altitude", "high"), "not a number")


@pytest.mark.parametrize("command", [["simulate"], ["calibrate", "crazyflie"], ["campaign", "--vehicle", "crazyflie"]])
def test_rotorpy_refuses_a_position_sensor(command):
    r = run(*command, "--engine", "rotorpy", "--position-sensor", "rtk")
    one_line_error(r, "--position-sensor rtk: the rotorpy engine flies RotorPy's own motion capture")


def test_rotorpy_refuses_another_altitude():
    one_line_error(run("simulate", "--engine", "rotorpy", "--vehicle", "crazyflie", "--altitude", "10"),
                   "--altitude 10: the rotorpy engine")


def test_simulate_json_carries_the_spec_and_the_altitude():
    r = run("simulate", "--duration", "2", "--position-sensor", "rtk:rate=5", "--no-fdi", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    # rate given, the rest rtk's defaults
    assert s["position_sensor"] == {"kind": "rtk", "rate": 5.0, "noise": 0.01, "vel_noise": 0.05, "delay": 0.11,
                                    "dropout": 0.0, "nav": "ins"}
    assert s["altitude"] == 1.0
    # Without the flag: the preset's own motion capture (paper: 50 Hz, 0.5 mm, 25 ms).
    s = json.loads(run("simulate", "--duration", "2", "--json").stdout)
    assert s["position_sensor"] == {"kind": "mocap", "rate": 50.0, "noise": 0.0005, "vel_noise": None,
                                    "delay": 0.025, "dropout": 0.0, "nav": "fixes"}


def test_simulate_text_names_the_sensor_in_one_line():
    r = run("simulate", "--duration", "2", "--position-sensor", "rtk:dropout=0.1", "--no-fdi")
    assert r.returncode == 0, r.stderr
    lines = [x for x in r.stdout.splitlines() if "position sensor" in x]
    assert lines == ["  position sensor: rtk:rate=10,noise=0.01,vel_noise=0.05,delay=0.11,dropout=0.1,nav=ins"]


def test_altitude_moves_the_flight(tmp_path):
    log = tmp_path / "f.npz"
    r = run("simulate", "--duration", "3", "--altitude", "10", "--log", str(log), "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["altitude"] == 10.0
    with np.load(log) as d:
        z, ref_z = d["p"][:, 0, 2], d["ref"][:, 0, 2]
    assert np.abs(z + 10).max() < 0.1 and np.abs(ref_z + 10).max() < 1e-9


def test_the_spec_changes_the_flight():
    """0.5 m fixes at 2 Hz move the hovering vehicle far more than motion capture's (measured
    5.6 cm against 1.5 cm; 14 cm before the simulated INS corrected its tilt from the fixes)."""
    mocap = json.loads(run("simulate", "--duration", "3", "--no-fdi", "--json").stdout)
    coarse = json.loads(run("simulate", "--duration", "3", "--no-fdi", "--json", "--position-sensor",
                            "rtk:rate=2,noise=0.5").stdout)
    assert coarse["position_error_max"] > 2 * mocap["position_error_max"]


@pytest.mark.parametrize("spec", ["gnss:rate=5", "mocap:rate=100", "rtk:dropout=0.1"])
def test_calibrate_write_refuses_a_sensor_off_its_tables(paper_copy, spec):
    """The file's [detector] table is the motion-capture calibration, a [detector.KIND] table a
    kind's at its defaults: another sensor's calibration is refused before anything flies."""
    before = paper_copy.read_text()
    r = run("calibrate", str(paper_copy), "--write", "--position-sensor", spec)
    one_line_error(r, f"--write with --position-sensor {spec}")
    assert "motion capture" in r.stderr and "[detector]" in r.stderr
    assert paper_copy.read_text() == before


def test_calibrate_write_of_a_kind_writes_its_own_table(paper_copy):
    """A tiny calibration (1 flight per case, 3 s) of gnss at its defaults goes into
    [detector.gnss]; the motion-capture [detector] table is kept as it was."""
    from imuguard.vehicles import load_preset

    mocap = dict(load_preset(str(paper_copy)).detector)
    r = run("calibrate", str(paper_copy), "--vehicles", "1", "--duration", "3", "--position-sensor", "gnss", "--write")
    assert r.returncode == 0, r.stderr
    assert "[detector.gnss]" in r.stdout and "[detector.gnss]" in r.stderr
    d = load_preset(str(paper_copy)).detector
    assert d["gnss"]["ins_fix_dt"] == pytest.approx(0.1)
    assert {k: v for k, v in d.items() if k != "gnss"} == {k: v for k, v in mocap.items() if k != "gnss"}


def test_calibrate_from_logs_refuses_a_position_sensor(tmp_path):
    r = run("calibrate", "--from-logs", str(tmp_path / "f.ulg"), "--out", str(tmp_path / "v.toml"),
            "--position-sensor", "gnss")
    one_line_error(r, "--position-sensor goes with simulated calibration")


def test_calibrate_flies_the_sensor_and_says_so():
    """A tiny calibration (1 flight per case, 3 s): the JSON names the sensor, and the position
    group's nominal is the GNSS fixes' (0.5 m: ~1e-1 m^2 and more), not motion capture's 1e-6 m^2."""
    r = run("calibrate", "paper", "--vehicles", "1", "--duration", "3", "--position-sensor", "gnss:rate=5", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["position_sensor"]["kind"] == "gnss" and s["position_sensor"]["rate"] == 5.0
    assert s["nominal"][0] > 1e-2


def test_campaign_config_spells_the_sensor_out_and_carries_it():
    cfg = CampaignConfig(runs=1, position_sensor="gnss:rate=5")
    assert cfg.position_sensor == "gnss:rate=5,noise=0.5,vel_noise=0.05,delay=0.15,dropout=0,nav=ins"
    # As a process pool or a Dask worker gets it: the vehicle flies the sensor.
    pos = pickle.loads(pickle.dumps(cfg)).vehicle_preset().sensors["position"]
    assert pos["kind"] == "gnss" and pos["rate_hz"] == 5.0 and pos["noise_sigma"] == 0.5 and pos["nav"] == "ins"
    # The vehicle's own sensor is no sensor at all (a campaign without the flag resumes it).
    assert CampaignConfig(runs=1, position_sensor="mocap").position_sensor is None
    # Digits that str() would round away are kept.
    exact = CampaignConfig(runs=1, position_sensor="rtk:noise=0.0123456789").position_sensor
    assert "noise=0.0123456789" in exact and "rate=10" in exact
    with pytest.raises(ValueError, match="engine rotorpy"):
        CampaignConfig(vehicle="crazyflie", engine="rotorpy", spread=0.0, position_sensor="rtk")


def test_results_resume_only_with_their_sensor(tmp_path):
    path = tmp_path / "r.csv"
    check_resume(path, CampaignConfig(runs=1, position_sensor="gnss"))  # a new file: its settings recorded
    path.write_text("preset,case\n")
    check_resume(path, CampaignConfig(runs=1, position_sensor="gnss:rate=10"))  # the same sensor, spelled shorter
    with pytest.raises(ValueError, match="position_sensor='gnss:rate=10,noise=0.5"):
        check_resume(path, CampaignConfig(runs=1))
    with pytest.raises(ValueError, match="position_sensor='gnss"):
        check_resume(path, CampaignConfig(runs=1, position_sensor="gnss:dropout=0.1"))
    # A settings file from before the key: the vehicle's own sensor.
    meta = tmp_path / "r.csv.json"
    old = json.loads(meta.read_text())
    del old["position_sensor"]
    meta.write_text(json.dumps(old))
    check_resume(path, CampaignConfig(runs=1))
    with pytest.raises(ValueError, match="position_sensor=the vehicle's own"):
        check_resume(path, CampaignConfig(runs=1, position_sensor="rtk"))


def test_campaign_flies_the_sensor_and_refuses_to_resume_with_another(tmp_path, hover_suite):
    common = ["campaign", "--suite", str(hover_suite), "--runs", "1", "--presets", "none", "--workers", "1",
              "--spread", "0", "--json"]
    out = tmp_path / "c"
    r = run(*common, "--out", str(out), "--position-sensor", "gnss:rate=2")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["position_sensor"]["kind"] == "gnss" and s["position_sensor"]["rate"] == 2.0
    meta = json.loads((out / "results.csv.json").read_text())
    assert meta["position_sensor"] == "gnss:rate=2,noise=0.5,vel_noise=0.05,delay=0.15,dropout=0,nav=ins"
    assert "position sensor `gnss:rate=2" in (out / "report.md").read_text()
    # The runs flew it: far off their reference (measured 13 cm), motion capture's 1 to 2 cm.
    mocap = run(*common, "--out", str(tmp_path / "m"))
    assert mocap.returncode == 0, mocap.stderr
    assert error_max(out) > 3 * error_max(tmp_path / "m")
    # Resumed without the sensor, or with another: refused, naming the sensor it was flown with.
    one_line_error(run(*common, "--out", str(out)), "position_sensor='gnss:rate=2")
    one_line_error(run(*common, "--out", str(out), "--position-sensor", "rtk"), "position_sensor='gnss:rate=2")
    one_line_error(run(*common, "--out", str(tmp_path / "m"), "--position-sensor", "rtk"),
                   "position_sensor=the vehicle's own")
    # With the same sensor: resumed, nothing flown again.
    r = run(*common, "--out", str(out), "--position-sensor", "gnss:rate=2,nav=ins")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["vehicle_seconds_per_wall_second"] == 0


def test_simulate_lands_on_imu_loss_and_says_so():
    r = run("simulate", "--position-sensor", "gnss", "--altitude", "3", "--duration", "12", "--attack",
            "imu-rocking:start=2", "--on-imu-loss", "land", "--json")
    assert r.returncode == 0, r.stderr[-500:]
    s = json.loads(r.stdout)
    assert s["on_imu_loss"] == "land" and s["isolated"] == "imu"
    assert s["landed"] is True and s["touchdown_speed"] < 1.0 and s["touchdown_offset"] < 1.0, s
    one_line_error(run("simulate", "--on-imu-loss", "land", "--no-fdi"), "--on-imu-loss land")
    one_line_error(run("simulate", "--on-imu-loss", "crash"), "invalid choice")
