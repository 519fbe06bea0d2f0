"""The command line: the demo's JSON, the figure, and usage errors (exit 2, one line)."""

import json
import subprocess
import sys

import pytest


def run(*args):
    return subprocess.run([sys.executable, "-m", "imuguard.cli", *args], capture_output=True, text=True)


def test_demo_json_reports_detection_and_recovery(tmp_path):
    png = tmp_path / "demo.png"
    r = run("demo", "--duration", "4", "--attack-start", "3", "--json", "--plot", str(png))
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["residual_q_ratio_attack_to_nominal"] > 100
    assert s["ch_q_max_attack"] > 10 * s["ch_q_max_nominal"]
    assert s["ch_q_first_above_3x_nominal_s"] is not None and s["ch_q_first_above_3x_nominal_s"] < 0.05
    rec = s["attitude_recovery"]
    assert rec["valid_fraction"] > 0.9 and rec["roll_rms_deg"] < 3 and rec["pitch_rms_deg"] < 3
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # An existing figure is not overwritten without --force.
    r = run("demo", "--duration", "2", "--attack-start", "1", "--plot", str(png))
    assert r.returncode == 2 and "--force" in r.stderr


@pytest.mark.parametrize(
    "args",
    [
        ("demo", "--duration", "-1"),
        ("demo", "--duration", "abc"),
        ("demo", "--plot", "x.jpg"),
        ("demo", "--duration", "2", "--attack-start", "5"),
        ("frobnicate",),
        ("demo", "--no-such-flag"),
    ],
)
def test_bad_usage_exits_2_with_one_line(args):
    r = run(*args)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "error" in r.stderr


def test_help():
    r = run("--help")
    assert r.returncode == 0 and "demo" in r.stdout


def test_simulate_json_has_the_guard_keys():
    r = run("simulate", "--duration", "7", "--attack", "gyro-bias:axis=y,value=0.5,start=5", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["isolated"] == "imu" and 5.0 <= s["isolation_time"] < 5.05
    assert s["first_detection_time"] <= s["isolation_time"] and s["false_alarm"] is False
    rec = s["recovery"]
    assert set(rec) == {"active_from", "position_error_rms", "position_error_max", "attitude_error_max_deg"}
    assert rec["active_from"] == s["isolation_time"] and rec["position_error_max"] < 0.1


def test_simulate_no_fdi_and_paper_detector():
    r = run("simulate", "--duration", "6", "--attack", "gyro-bias:axis=y,value=0.5,start=5", "--no-fdi", "--json")
    s = json.loads(r.stdout)
    assert s["isolated"] is None and s["first_detection_time"] is not None
    r = run("simulate", "--duration", "6", "--attack", "position-bias:axis=x,value=0.5,start=5",
            "--detector", "paper", "--recovery-mode", "paper", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["isolated"] == "imu"  # the paper's rule on our chattering: see docs/fdi.md
    r = run("simulate", "--duration", "6", "--attack", "gyro-bias:axis=y,value=0.5,start=5", "--no-recovery")
    assert r.returncode == 0 and "isolated imu" in r.stdout


@pytest.mark.parametrize(
    "args",
    [
        ("simulate", "--detector", "cusum"),
        ("simulate", "--recovery-mode", "magic"),
        ("simulate", "--attack", "gyro-bias:value=abc"),
        ("calibrate", "nosuchvehicle"),
        ("calibrate", "paper", "--vehicles", "0"),
        ("reproduce", "--no-such-flag"),
    ],
)
def test_guard_commands_bad_usage_exits_2(args):
    r = run(*args)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_calibrate_prints_a_detector_table():
    r = run("calibrate", "paper", "--vehicles", "2", "--duration", "8", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert len(s["nominal"]) == 5 and len(s["threshold"]) == 5 and len(s["chatter_band"]) == 3
    assert all(t > 1 for t in s["threshold"])  # above the nominal mean by construction
    assert s["flight_seconds"] >= 2 * 3 * 2 * 6


def test_calibrate_flies_the_cases_of_a_suite(tmp_path):
    suite = tmp_path / "calm.toml"
    suite.write_text('[[case]]\nname = "h"\nscenario = "hover"\nduration = 5.0\n')
    r = run("calibrate", "paper", "--vehicles", "2", "--suite", str(suite), "--json")
    assert r.returncode == 0, r.stderr
    # 2 vehicles x 1 case x 2 gust levels x 4 s after the warm-up
    assert json.loads(r.stdout)["flight_seconds"] == 2 * 2 * 4
    suite.write_text('[[case]]\nname = "a"\nattack = "gyro-bias:value=0.1"\nduration = 5.0\n')
    r = run("calibrate", "paper", "--suite", str(suite))
    assert r.returncode == 2 and "attack-free" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_reproduce_writes_figures_and_table(tmp_path):
    out = tmp_path / "res"
    r = run("reproduce", "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    table = json.loads(r.stdout)
    rows = {(row["case"], row["guard"]): row for row in table["rows"]}
    acc = rows[("resonance (acceptance)", "default")]
    assert acc["isolated"] == "imu" and acc["isolation_after_onset_s"] <= 0.05 and not acc["crashed"]
    assert acc["recovery_position_error_max_m"] <= 0.10
    assert not rows[("imu-rocking (experiment)", "default")]["crashed"]
    assert rows[("imu-rocking (experiment)", "none")]["crashed"]
    assert all(not row["false_alarm"] for row in table["rows"])
    for f in ("fig_isolation_sim_result.png", "fig_recovery_sim_result.png", "fig_exp_result1_sensorfault.png",
              "recovery_comparison.png"):
        assert (out / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "| resonance (acceptance) | default |" in (out / "results.md").read_text()
    r = run("reproduce", "--out", str(out))
    assert r.returncode == 2 and "--force" in r.stderr
