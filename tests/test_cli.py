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
    assert s["isolated"] == "imu" and 5.0 < s["isolation_time"] <= 5.006  # measured 2 ms
    assert s["first_detection_time"] <= s["isolation_time"] and s["false_alarm"] is False
    rec = s["recovery"]
    assert set(rec) == {"active_from", "position_error_rms", "position_error_max", "attitude_error_max_deg"}
    # measured 1.36 cm max, 1.44 deg over the 2 s of recovery
    assert rec["active_from"] == s["isolation_time"] and 0.0045 <= rec["position_error_max"] <= 0.035
    assert 0.48 <= rec["attitude_error_max_deg"] <= 3.6


def test_simulate_no_fdi_and_paper_detector():
    r = run("simulate", "--duration", "6", "--attack", "gyro-bias:axis=y,value=0.5,start=5", "--no-fdi", "--json")
    s = json.loads(r.stdout)
    assert s["isolated"] is None and s["first_detection_time"] is not None
    r = run("simulate", "--duration", "6", "--attack", "position-bias:axis=x,value=0.5,start=5",
            "--detector", "paper", "--recovery-mode", "paper", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["isolated"] == "imu"  # the paper's rule on our chattering: see docs/fdi.md
    # --no-recovery: the IMU is isolated, nothing replaces it (no recovery ran), and the text
    # report says so (tests/test_decisions.py flies the consequence: the vehicle is lost).
    r = run("simulate", "--duration", "6", "--attack", "gyro-bias:axis=y,value=0.5,start=5", "--no-recovery",
            "--json")
    s = json.loads(r.stdout)
    assert r.returncode == 0 and s["isolated"] == "imu" and s["recovery"]["active_from"] is None
    on = json.loads(run("simulate", "--duration", "6", "--attack", "gyro-bias:axis=y,value=0.5,start=5",
                        "--json").stdout)
    assert on["recovery"]["active_from"] == on["isolation_time"] == s["isolation_time"]
    r = run("simulate", "--duration", "6", "--attack", "gyro-bias:axis=y,value=0.5,start=5", "--no-recovery")
    assert r.returncode == 0 and "isolated imu" in r.stdout and "recovery from" not in r.stdout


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
    # The statistics of these 2 x 3 cases x 2 gust levels x 8 s, pinned (measured 2026-12-21,
    # each threshold the largest of the six cases' fits: thresholds 13.4, 16.3, 36.4, 3.50,
    # 32.7; nominals 1.56e-6 m^2, 1.97e-8, 1.98e-4, 1.53e-5, 3.12e-3 rad^2; bands 1.25e-3,
    # 1.58e-3, 2.91e-3 rad/s per tick; pooled over the cases they were 12.0, 20.7, 35.0,
    # 3.06, 16.9 and 0.82e-3, 1.09e-3, 2.37e-3), within 25 %: a change that shifts a
    # statistic or the fit moves them further.
    want = {"threshold": (13.4, 16.3, 36.4, 3.50, 32.7), "nominal": (1.56e-6, 1.97e-8, 1.98e-4, 1.53e-5, 3.12e-3),
            "chatter_band": (1.25e-3, 1.58e-3, 2.91e-3)}
    for key, values in want.items():
        assert s[key] == pytest.approx(values, rel=0.25), (key, s[key])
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


#: docs/fdi.md's table of the paper's cases, as measured (seed 0): (case, guard) -> (isolated,
#: isolation delay after the onset s, crashed, the recovery's largest position error m; None where
#: there is none, and for the paper preset's recoveries that crash anyway).
_CASES = ("resonance (acceptance)", "gyro bias q +0.5", "gyro bias q -0.7 (fig. isolation)", "position bias x 0.5 m",
          "imu-rocking (experiment)", "gyro zeroed", "accel bias x 5 m/s^2", "heading bias 0.5 rad", "no attack")
_MEASURED = {
    # case: none, paper, residual-only, default
    "resonance (acceptance)": [(None, None, False, None), ("imu", 0.003, True, None), ("imu", 0.003, False, 0.014),
                               ("imu", 0.003, False, 0.014)],
    "gyro bias q +0.5": [(None, None, False, None), ("imu", 0.013, True, None), ("imu", 0.002, False, 0.014),
                         ("imu", 0.002, False, 0.014)],
    "gyro bias q -0.7 (fig. isolation)": [(None, None, False, None), ("imu", 0.004, True, None),
                                          ("imu", 0.002, False, 0.006), ("imu", 0.002, False, 0.006)],
    # the paper's rule: position bias -> imu (wrong), accel bias -> position (wrong), heading -> imu (wrong)
    "position bias x 0.5 m": [(None, None, False, None), ("imu", 0.008, True, None), ("position", 0.007, False, None),
                              ("position", 0.007, False, None)],
    "imu-rocking (experiment)": [(None, None, True, None), ("imu", 0.003, True, None), ("imu", 0.003, False, 0.030),
                                 ("imu", 0.003, False, 0.030)],
    # the default: the long-window heading test rises first (0.72 s) and waits; the rates test
    # names the IMU (without the wait: the compass)
    "gyro zeroed": [(None, None, True, None), ("imu", 0.74, True, None), ("imu", 0.74, False, 0.317),
                    ("imu", 0.757, False, 0.334)],
    # the default isolates the accelerometer bias through the cross-check: 0.46 s, not 7 ms
    "accel bias x 5 m/s^2": [(None, None, False, None), ("position", 0.056, False, None), ("imu", 0.007, False, 0.008),
                             ("imu", 0.46, False, 0.238)],
    "heading bias 0.5 rad": [(None, None, False, None), ("imu", 0.012, True, None), ("compass", 0.002, False, None),
                             ("compass", 0.002, False, None)],
    "no attack": [(None, None, False, None)] * 4,
}
REPRODUCED = {(case, guard): _MEASURED[case][k] for case in _CASES
              for k, guard in enumerate(("none", "paper", "residual-only", "default"))}


def test_reproduce_writes_figures_and_table(tmp_path):
    out = tmp_path / "res"
    r = run("reproduce", "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    table = json.loads(r.stdout)
    rows = {(row["case"], row["guard"]): row for row in table["rows"]}
    assert len(rows) == len(REPRODUCED) == 36
    for key, (iso, delay, crashed, rec) in REPRODUCED.items():
        row = rows[key]
        assert row["isolated"] == iso, (key, row)
        assert row["crashed"] is crashed, (key, row)
        if delay is None:
            assert row["isolation_after_onset_s"] is None, (key, row)
        else:
            # within 2.5x the measured delay (+3 ms for the 1 ms tick), and not below a third of
            # it where the delay is long (a different path would be faster)
            d = row["isolation_after_onset_s"]
            assert delay / 3 - 0.003 <= d <= 2.5 * delay + 0.003, (key, d)
        if rec is not None:
            # the recovery's largest position error: 2.5x the measured value, a third of it below
            assert rec / 3 <= row["recovery_position_error_max_m"] <= 2.5 * rec, (key, row)
        assert row["false_alarm"] is False
        assert row["correct"] is (row["isolated"] == row["expected"])
    for f in ("fig_isolation_sim_result.png", "fig_recovery_sim_result.png", "fig_exp_result1_sensorfault.png",
              "recovery_comparison.png"):
        assert (out / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "| resonance (acceptance) | default |" in (out / "results.md").read_text()
    r = run("reproduce", "--out", str(out))
    assert r.returncode == 2 and "--force" in r.stderr
