"""Campaigns: suites as data, metrics, resume, the CLI."""

import json
import subprocess
import sys

import pytest

from imuguard.campaigns import CampaignConfig, load_suite, run_campaign, summarize


def test_suites_load_and_name_their_cases():
    for name in ("paper", "literature", "nominal"):
        s = load_suite(name)
        assert s.cases and all(c.duration > 0 for c in s.cases)
    lit = load_suite("literature")
    freqs = {c.attack.split("freq=")[1].split(",")[0] for c in lit.cases if c.attack and "freq=" in c.attack}
    assert {"19.7", "205.9", "250"} <= freqs


def test_bad_suite_files_are_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[[case]]\nname = "x"\nduration = 5\nattack = "gyro-bias:value=abc"\n')
    with pytest.raises(ValueError, match="case 'x'"):
        load_suite(str(bad))
    bad.write_text('[[case]]\nname = "x"\nduration = 5\nexpect = "lidar"\n')
    with pytest.raises(ValueError, match="expect"):
        load_suite(str(bad))
    bad.write_text('[[case]]\nname = "x"\nduration = 5\ncolour = "red"\n')
    with pytest.raises(ValueError, match="unknown keys"):
        load_suite(str(bad))
    with pytest.raises(ValueError, match="unknown suite"):
        load_suite("nope")
    with pytest.raises(ValueError, match="presets"):
        CampaignConfig(presets=("magic",))


def test_small_campaign_metrics_and_resume(tmp_path):
    cfg = CampaignConfig(suite="paper", runs=2, presets=("paper", "default"), workers=2)
    csv = tmp_path / "r.csv"
    res = run_campaign(cfg, results=str(csv))
    assert len(res.rows) == 2 * 5 * 2
    d = res.summary["default"]
    assert d["isolation_accuracy"] == 1.0 and d["false_alarms_per_hour"] == 0.0 and d["survival_rate"] == 1.0
    assert d["confusion"]["position"] == {"position": 2}
    p = res.summary["paper"]
    # The paper's rule puts the position bias on the IMU (docs/fdi.md), and its plain recovery
    # loses the vehicle.
    assert p["confusion"]["position"].get("imu", 0) == 2
    assert p["survival_rate"] < 1.0
    # Resume: nothing left to run, the same rows back from the file.
    again = run_campaign(cfg, results=str(csv))
    assert again.simulated_seconds == 0
    assert summarize(again.rows, cfg.presets) == res.summary
    # Resuming with other settings would mix two campaigns: refused, naming the difference.
    with pytest.raises(ValueError, match="runs=2"):
        run_campaign(CampaignConfig(suite="paper", runs=3, presets=("default",)), results=str(csv))
    # Time to detect <= time to isolate; the recovery errors come from the recovered runs.
    assert d["time_to_detect_median_s"] <= d["time_to_isolate_median_s"]
    assert d["recovered_runs"] == 2 * 3  # resonance, gyro bias, imu-rocking: the IMU cases
    # measured 2026-12-15: 5.3 cm (p95 8.4 cm) and 1.60 deg; isolation 3 ms median, 7 ms p95
    assert 0.02 <= d["recovery_position_error_max_median_m"] <= 0.13
    assert 0.03 <= d["recovery_position_error_max_p95_m"] <= 0.2
    assert 0.5 <= d["recovery_attitude_error_max_median_deg"] <= 4.0  # 0.028 if it were radians
    assert 0.0 < d["time_to_isolate_median_s"] <= 0.008 and d["time_to_isolate_p95_s"] <= 0.02
    assert d["detection_rate"] == 1.0 and p["detection_rate"] == 1.0
    # the paper preset: position bias on the IMU (2 of 8 attack runs wrong), and 8 of 10 lost
    assert p["isolation_accuracy"] == 0.75 and p["survival_rate"] == pytest.approx(0.2)
    assert p["recovered_runs"] == 0  # its recoveries all crash: no surviving recovered run
    # The same vehicles for every preset (perturbations depend on case and run only).
    ms = {(r["case"], r["run"]): r["mass_scale"] for r in res.rows if r["preset"] == "paper"}
    assert all(abs(ms[(r["case"], r["run"])] - r["mass_scale"]) < 1e-12 for r in res.rows)


def test_cli_campaign_json_and_report(tmp_path):
    out = tmp_path / "c"
    r = subprocess.run([sys.executable, "-m", "imuguard.cli", "campaign", "--suite", "paper", "--runs", "2",
                        "--presets", "none,default", "--json", "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert set(s["presets"]) == {"none", "default"} and s["runs"] == 20
    assert {"detection_rate", "false_alarms_per_hour", "isolation_accuracy", "survival_rate",
            "time_to_isolate_median_s"} <= set(s["presets"]["default"])
    assert s["vehicle_seconds_per_wall_second"] > 0
    assert (out / "report.png").read_bytes()[:4] == b"\x89PNG"
    assert "| default |" in (out / "report.md").read_text()
    r = subprocess.run([sys.executable, "-m", "imuguard.cli", "campaign", "--suite", "paper", "--runs", "3",
                        "--presets", "default", "--json", "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 2 and "runs=2" in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    r = subprocess.run([sys.executable, "-m", "imuguard.cli", "campaign", "--suite", "paper", "--runs", "1",
                        "--presets", "default", "--json", "--force", "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0 and json.loads(r.stdout)["runs"] == 5, r.stderr
    for bad in (["--suite", "nope"], ["--runs", "0"], ["--presets", "magic"]):
        r = subprocess.run([sys.executable, "-m", "imuguard.cli", "campaign", *bad, "--out", str(out)],
                           capture_output=True, text=True)
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_campaign_on_a_local_dask_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        cfg = CampaignConfig(suite="paper", runs=2, presets=("default",))
        res = run_campaign(cfg, results=str(tmp_path / "d.csv"), scheduler=cluster.scheduler_address)
    local = run_campaign(cfg)
    assert len(res.rows) == 10
    key = lambda r: (r["case"], r["run"])  # noqa: E731
    a = {key(r): (r["isolated"], r["crashed"]) for r in res.rows}
    b = {key(r): (r["isolated"], r["crashed"]) for r in local.rows}
    assert a == b  # the same runs, wherever they ran
    assert res.summary["default"]["isolation_accuracy"] == 1.0


def test_roc_over_threshold_scales(tmp_path):
    from imuguard.campaigns.stats import ROC_SCALES, roc

    cfg = CampaignConfig(suite="paper", runs=2, presets=("default",), roc=True, workers=1)
    res = run_campaign(cfg, results=str(tmp_path / "r.csv"))
    pts = roc(res.rows, "default")
    assert [q["scale"] for q in pts] == list(ROC_SCALES)
    det = [q["detection_rate"] for q in pts]
    fa = [q["false_alarms_per_hour"] for q in pts]
    # Monotone: a higher threshold detects no more and alarms no more.
    assert all(a >= b for a, b in zip(det, det[1:])) and all(a >= b for a, b in zip(fa, fa[1:]))
    at1 = pts[list(ROC_SCALES).index(1.0)]
    assert at1["false_alarms_per_hour"] == 0 and at1["detection_rate"] == 1.0
    assert fa[0] > 0  # a quarter of the calibrated thresholds does alarm in nominal flight
    # The peaks survive the CSV round trip (resume).
    again = run_campaign(cfg, results=str(tmp_path / "r.csv"))
    assert roc(again.rows, "default") == pts


def test_smallest_isolated_magnitude_from_rows():
    def row(mag, ok):
        return {"preset": "default", "case": f"r{mag}", "attack": "gyro-ramp:rate=1,start=5", "expect": "imu",
                "isolated": "imu" if ok else "", "attack_start": 5.0, "duration": 20.0, "first_detection_time": None,
                "isolation_time": 6.0 if ok else None, "false_alarm": False, "crashed": False,
                "family": "gyro-ramp", "magnitude": mag}
    rows = [row(0.01, False)] * 10 + [row(0.1, True)] * 9 + [row(0.1, False)] + [row(1.0, True)] * 10
    s = summarize(rows, ("default",))["default"]
    assert s["smallest_isolated_magnitude"] == {"gyro-ramp": 0.1}
    rows = [row(0.1, True)] * 8 + [row(0.1, False)] * 2 + [row(1.0, True)] * 10
    assert summarize(rows, ("default",))["default"]["smallest_isolated_magnitude"] == {"gyro-ramp": 1.0}
    assert load_suite("ramps").cases[0].family == "gyro-ramp"


STEALTHY = '''
[[case]]
name = "drift"
attack = "position-drift:axis=x,rate={magnitude},start=2"
stealth = 0.99
search = [0.001, 3.0]
duration = 6.0
expect = "position"

[[case]]
name = "bias"
attack = "position-bias:axis=x,value=0.3,start=2"
duration = 6.0
expect = "position"
'''


def test_stealthy_attack_is_sized_to_the_level(tmp_path):
    from imuguard.campaigns.stealth import design_peaks, size_stealthy

    suite = tmp_path / "s.toml"
    suite.write_text(STEALTHY)
    cfg = CampaignConfig(suite=str(suite))
    cases = load_suite(str(suite)).cases
    assert cases[0].stealth == 0.99 and cases[0].search == (0.001, 3.0) and cases[1].stealth is None
    size = size_stealthy(cases, cfg, runs=3, steps=9)["drift"]
    assert size.note == "" and 0.001 < size.magnitude < 3.0
    # At the size found, the design flights stay under the level; 30 % more crosses it.
    below, above = design_peaks(cases[:1] * 2, cfg, [size.magnitude, 1.3 * size.magnitude], runs=3)
    assert below <= 0.99 < above
    assert 0.9 < size.peak <= 0.99


def test_stealthy_case_in_a_campaign_and_resume(tmp_path):
    suite = tmp_path / "s.toml"
    suite.write_text(STEALTHY)
    cfg = CampaignConfig(suite=str(suite), runs=2, presets=("none", "default"), workers=1)
    csv = tmp_path / "r.csv"
    res = run_campaign(cfg, results=str(csv))
    m = res.stealth["drift"].magnitude
    drift = [r for r in res.rows if r["case"] == "drift"]
    assert len(drift) == 4 and all(r["magnitude"] == m and r["stealth"] == 0.99 for r in drift)
    assert all(r["attack"] == f"position-drift:axis=x,rate={m!r},start=2" for r in drift)
    st = res.summary["default"]["stealthy"]
    assert set(st) == {"drift"} and st["drift"]["magnitude"] == m
    # The attack moves the vehicle about rate x time (4 s of drift) without being caught.
    assert st["drift"]["position_error_max_median_m"] > 2.0 * m
    assert res.simulated_seconds > 2 * 2 * 2 * 6.0  # the design flights count as flown
    # Resumed: the size comes from the file, nothing is searched or flown again.
    again = run_campaign(cfg, results=str(csv))
    assert again.stealth == {} and again.simulated_seconds == 0
    assert summarize(again.rows, cfg.presets) == res.summary


def test_bad_stealthy_cases_are_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    for body in ('attack = "position-drift:rate={magnitude}"\nstealth = 0.99\n',
                 'attack = "position-drift:rate=0.1"\nstealth = 0.99\nsearch = [0.1, 1]\n',
                 'attack = "position-drift:rate={magnitude}"\nstealth = 0.99\nsearch = [1, 0.1]\n',
                 'attack = "position-drift:rate={magnitude}"\nsearch = [0.1, 1]\n',
                 'attack = "position-drift:rate={magnitude}"\nstealth = 0.99\nsearch = [0.1, 1]\nmagnitude = 1\n'):
        bad.write_text('[[case]]\nname = "x"\nduration = 5\n' + body)
        with pytest.raises(ValueError, match="case 'x'"):
            load_suite(str(bad))
    assert sum(1 for c in load_suite("literature").cases if c.stealth == 0.99) >= 4


def test_a_campaign_in_a_wind_model(tmp_path):
    """--wind reaches every run: a steady 3 m/s wind moves the hovering vehicles off their
    reference more than calm air does; it replaces the gusts, and a resumed file must share it."""
    suite = tmp_path / "w.toml"
    suite.write_text('name = "w"\n[[case]]\nname = "hover"\nduration = 4.0\n')
    calm = run_campaign(CampaignConfig(suite=str(suite), runs=2, presets=("none",), workers=1))
    windy_cfg = CampaignConfig(suite=str(suite), runs=2, presets=("none",), workers=1, wind="steady:x=3")
    csv = tmp_path / "r.csv"
    windy = run_campaign(windy_cfg, results=str(csv))
    err = lambda r: max(x["position_error_max"] for x in r.rows)  # noqa: E731
    assert err(windy) > 2 * err(calm)
    with pytest.raises(ValueError, match="wind replaces gust_sigma"):
        CampaignConfig(wind="steady:x=3", gust_sigma=0.5)
    with pytest.raises(ValueError, match="unknown wind kind"):
        CampaignConfig(wind="tornado")
    with pytest.raises(ValueError, match="wind="):
        run_campaign(CampaignConfig(suite=str(suite), runs=2, presets=("none",), workers=1), results=str(csv))


def test_a_case_flies_its_own_wind(tmp_path):
    """A suite case's ``wind`` replaces the campaign's for that case only (its runs fly in a
    batch of their own); a bad spec is an error naming the case."""
    suite = tmp_path / "w.toml"
    suite.write_text('name = "w"\n[[case]]\nname = "calm"\nduration = 4.0\n'
                     '[[case]]\nname = "windy"\nduration = 4.0\nwind = "steady:x=3"\n')
    assert [c.wind for c in load_suite(str(suite)).cases] == [None, "steady:x=3"]
    res = run_campaign(CampaignConfig(suite=str(suite), runs=2, presets=("none",), workers=1))
    err = {c: max(r["position_error_max"] for r in res.rows if r["case"] == c) for c in ("calm", "windy")}
    assert err["windy"] > 2 * err["calm"]
    # The campaign's wind reaches the case without one, not the case with its own.
    both = run_campaign(CampaignConfig(suite=str(suite), runs=2, presets=("none",), workers=1, wind="steady:x=3"))
    err2 = {c: max(r["position_error_max"] for r in both.rows if r["case"] == c) for c in ("calm", "windy")}
    assert err2["calm"] > 2 * err["calm"] and err2["windy"] == err["windy"]
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "b"\n[[case]]\nname = "x"\nduration = 4.0\nwind = "tornado"\n')
    with pytest.raises(ValueError, match="case 'x': unknown wind kind"):
        load_suite(str(bad))


def test_an_empty_results_file_gets_its_header(tmp_path):
    """A campaign interrupted before its first batch leaves an empty results file; the resumed
    campaign writes the header into it (it had appended headerless rows)."""
    from imuguard.campaigns.store import Appender, read_rows

    path = tmp_path / "r.csv"
    path.write_text("")
    a = Appender(path)
    a.write([{"preset": "default", "case": "x", "run": 0}])
    a.close()
    assert [r["case"] for r in read_rows(path)] == ["x"]


def test_gps_fault_kinds_in_a_campaign_suite(tmp_path):
    """The real position fault shapes (issue 16) run in a campaign like any attack: a 5 m jump
    and a GPS glitch are isolated as the position by the default guard."""
    suite = tmp_path / "gps.toml"
    suite.write_text('name = "gps"\n'
                     '[[case]]\nname = "jump"\nduration = 6.0\nattack = "position-jump:axis=x,value=5,start=4"\n'
                     'expect = "position"\n'
                     '[[case]]\nname = "glitch"\nduration = 6.0\n'
                     'attack = "gps-glitch:axis=y,value=3,wander=1,noise=0.5,start=4"\nexpect = "position"\n')
    res = run_campaign(CampaignConfig(suite=str(suite), runs=2, presets=("default",), workers=1))
    assert len(res.rows) == 4
    assert all(r["isolated"] == "position" for r in res.rows), [(r["case"], r["isolated"]) for r in res.rows]
