"""Calibration across flights (imuguard calibrate --from-logs; imuguard.logs.fleet) and attacks
injected at random judged times of real flights (imuguard.logs.injections), on the two shared
flights of one ArduPilot quad (skipped when the shared data folder is absent)."""

import json
import subprocess
import sys

import pytest

from imuguard.logs import from_simulation
from imuguard.logs.fleet import LogDetector, calibrate_from_logs, write_vehicle
from imuguard.logs.injections import DEFAULT_ATTACKS, inject_at_random, judge, onsets
from imuguard.logs.replay import ReplayConfig, replay
from imuguard.sim import SimConfig, simulate
from imuguard.vehicles import load_preset

from conftest import data_file, shared_log

A = "ardupilot_text/2015-10-11_19-53-46.log"
B = "ardupilot_text/2015-10-11_20-17-22.log"
_V = {}
rec = shared_log


def vehicle_from(rel, tmp_path_factory):
    if rel not in _V:
        params, det, report = calibrate_from_logs([rec(rel)])
        _V[rel] = (write_vehicle(tmp_path_factory.mktemp("v") / "quad.toml", "f450", params, det), det, report)
    return _V[rel]


def cli(*args):
    return subprocess.run([sys.executable, "-m", "imuguard.cli", *args], capture_output=True, text=True)


@pytest.mark.parametrize("cal,new", [(A, B), (B, A)])
def test_calibrated_on_one_flight_judges_the_other_whole(cal, new, tmp_path_factory):
    path, det, report = vehicle_from(cal, tmp_path_factory)
    assert det.logs == (cal.split("/")[-1],) and 45 < det.rate_hz < 52 and det.seconds > 80
    assert load_preset(path).log_detector["rate_hz"] == pytest.approx(det.rate_hz)
    r = replay(rec(new), ReplayConfig(vehicle=path))
    g = r["guard"]
    assert g["calibration"]["mode"] == "vehicle file" and g["calibration"]["logs"] == [cal.split("/")[-1]]
    assert r["isolated"] is None
    # no calibration part: all of the airborne part but take-off, landing and warm-up is judged
    # (measured 0.93 and 0.92)
    assert g["judged_fraction"] > 0.85 and "calibration part (self-calibration)" not in g["not_judged_s"]
    # self-calibrated, the same flight is judged on half of it
    own = replay(rec(new), ReplayConfig(vehicle=path, self_calibrate=True))["guard"]
    assert own["calibration"]["mode"] == "self" and own["judged_fraction"] < 0.5


@pytest.mark.parametrize("onset", [87.479, 95.607])
def test_imu_confirm_keeps_a_resonance_off_the_compass(onset, tmp_path_factory):
    """Calibrated on B, a resonance injected into A at these times crosses the heading test
    first (the estimator's yaw integrates the injected r): isolated at once (imu_confirm 0)
    the rule names the compass (measured 92 and 85 ms); waiting 0.3 s for the rates test,
    the IMU (measured 0.39 and 0.37 s)."""
    from dataclasses import replace

    params, det, _ = calibrate_from_logs([rec(B)])
    spec = [f"gyro-resonance:amplitude=3,freq=7,start={onset}"]
    got = {}
    for wait in (0.0, 0.3):
        path = write_vehicle(tmp_path_factory.mktemp("w") / "q.toml", "f450", params, replace(det, imu_confirm_s=wait))
        a = replay(rec(A), ReplayConfig(vehicle=path), spec)["attack"]
        got[wait] = (a["isolated"], a["isolation_delay_s"])
    assert got[0.0][0] == "compass" and 0 < got[0.0][1] < 0.2
    assert got[0.3][0] == "imu" and 0.3 <= got[0.3][1] < 0.8


def test_a_vehicle_file_is_not_used_at_another_imu_rate(tmp_path_factory):
    path, det, _ = vehicle_from(A, tmp_path_factory)
    sim = from_simulation(simulate(SimConfig(vehicle="paper", scenario="hover", duration=40.0, n=1, seed=2,
                                             record_every=1)))
    g = replay(sim, ReplayConfig(vehicle=path))["guard"]
    assert "calibrated at 48.6 Hz" in g["skipped"] and g["judged_s"] == 0
    with pytest.raises(ValueError, match="nominal and threshold"):
        LogDetector.from_table({"rate_hz": 50, "nominal": [1, 2], "threshold": [1, 2]}, "x.toml")


def test_injections_name_the_right_sensor_on_a_real_flight():
    out = inject_at_random(rec(B), n=4, seed=1)
    assert out["clean"]["isolated"] is None and out["clean"]["judged_s"] > 40
    for template, expect in DEFAULT_ATTACKS:
        rate = out["rates"][template]
        # measured 20/20 for both at n = 20 (docs/logs.md)
        assert rate["n"] == 4 and rate["correct"] == 1.0, (template, out["injections"])
    for x in out["injections"]:
        assert x["isolated"] == x["expect"] and 0 <= x["delay_s"] <= 0.5


def test_onsets_lie_in_judged_time_and_outcomes():
    report = {"guard": {"stretches": [{"from": 0.0, "to": 10.0, "judged": False},
                                      {"from": 10.0, "to": 12.0, "judged": True},
                                      {"from": 20.0, "to": 20.5, "judged": True}]}}
    t = onsets(report, 50, 1.0, 0)
    assert t.size == 50 and ((t >= 10.0) & (t <= 11.0)).all()  # 20-20.5 is shorter than the horizon
    assert onsets({"guard": {"stretches": []}}, 5, 1.0, 0).size == 0

    def verdict(iso, delay):
        return {"attack": {"specs": ["x"], "isolated": iso, "isolation_delay_s": delay}}

    assert judge(verdict("imu", 0.1), "imu", 5.0, 1.0).outcome == "correct"
    assert judge(verdict("position", 0.1), "imu", 5.0, 1.0).outcome == "wrong"
    assert judge(verdict("imu", -3.0), "imu", 5.0, 1.0).outcome == "earlier"
    assert judge(verdict("imu", 1.5), "imu", 5.0, 1.0).outcome == "missed"
    assert judge(verdict(None, None), "imu", 5.0, 1.0).outcome == "missed"


def test_cli_calibrate_from_logs_and_its_errors(tmp_path):
    out = tmp_path / "quad.toml"
    r = cli("calibrate", "--from-logs", str(data_file(A)), "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["out"] == str(out) and s["logs"][0]["used"] and len(s["threshold"]) == 5
    r = cli("replay", str(data_file(B)), "--vehicle", str(out), "--json")
    assert r.returncode == 0, r.stderr
    assert "Infinity" not in r.stdout and "NaN" not in r.stdout  # strict JSON
    g = json.loads(r.stdout)["guard"]
    assert g["calibration"]["mode"] == "vehicle file" and {"judged_s", "judged_fraction"} <= set(g)
    assert g["held_out"][1] is None
    for args in (["calibrate", "--from-logs", str(data_file(A))],  # no --out
                 ["calibrate", "--from-logs", str(data_file(A)), "--out", str(out)],  # exists
                 ["calibrate", "--from-logs", str(data_file(A)), "--out", str(tmp_path / "x.txt")],
                 ["calibrate", "f450", "--from-logs", str(data_file(A)), "--out", str(tmp_path / "y.toml")],
                 ["calibrate", "--from-logs", str(tmp_path / "none.bin"), "--out", str(tmp_path / "z.toml")],
                 ["calibrate"]):
        r = cli(*args)
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, (args, r.stderr)
