"""The decision layer, pinned: which sensor each detector preset isolates and when, what the
vehicle does about it (recovery mode, --no-recovery, --no-fdi), and the metrics that judge it
(false alarm, attack windows, recovery errors, crash rules, campaign summaries, replay
verdicts). Fast on purpose: the mutation run (scripts/mutation-python) reruns these per mutant.

Bounds on simulated values sit at two to three times the value measured (the comment names it,
measured 2026-12-15 on this code, vehicle `paper`, hover, attacks at 5 s, vehicle i of a batch
on seed i), with a lower bound where a value could collapse (a metric in radians, a recovery
that never ran).
Everything built by hand is checked exactly."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from imuguard.attacks import AttackSet, make, parse
from imuguard.attacks.spec import _window_end
from imuguard.campaigns.stats import _median, _quantile, roc, summarize
from imuguard.cli import build_parser, main
from imuguard.cli.simulate import guard_config as _guard_config
from imuguard.guard import DetectorConfig, GuardConfig, detector_for, guard_for
from imuguard.layout import DIAG, FEEDBACK, REFERENCE
from imuguard.logs.replay import _attack_verdict, _held_out, _onsets
from imuguard.sim import SimConfig, simulate
from imuguard.sim.runner import GEOFENCE, SETTLE, SimResult, evaluate, per_vehicle_attacks
from imuguard.vehicles import load_preset

PAPER = load_preset("paper")
ONSET = 5.0
ATTACKS = {
    "accel": "accel-bias:axis=x,value=5,start=5",
    "heading": "heading-bias:value=0.5,start=5",
    "position": "position-bias:axis=x,value=0.5,start=5",
    "gyro": "gyro-bias:axis=y,value=0.5,start=5",
    "resonance": "gyro-resonance:amplitude=3,freq=25,accel=5,start=5",
}
NAMES = list(ATTACKS)


def fly(guard, duration=6.5, attacks=None, **kw):
    specs = [[a] for a in (attacks or ATTACKS.values())]
    return simulate(SimConfig(duration=duration, n=len(specs), attacks=specs, guard=guard, **kw))


@pytest.fixture(scope="module")
def by_preset():
    """The five attacks side by side under each guard preset, 6.5 s (1.5 s after the onset)."""
    return {p: fly(GuardConfig.preset(p, PAPER)) for p in ("paper", "residual-only", "default")}


def outcome(res, name):
    s = res.summary(NAMES.index(name))
    dt = None if s["isolation_time"] is None else s["isolation_time"] - ONSET
    return s["isolated"], dt, s


# --- the detector presets (README, docs/fdi.md "Detectors" and the measured table) ---------------

# (isolated, isolation delay after the onset: upper bound, lower bound); measured delays in the comments.
DEFAULT = {
    # rates anomaly -> IMU: measured 2 ms (gyro bias), 3 ms (resonance)
    "gyro": ("imu", 0.006, 0.0), "resonance": ("imu", 0.008, 0.0),
    # position anomaly -> position sensor: measured 7 ms
    "position": ("position", 0.015, 0.0),
    # heading anomaly -> compass: measured 2 ms
    "heading": ("compass", 0.006, 0.0),
    # roll/pitch anomaly confirmed by the cross-check -> IMU: measured 0.458 s. The lower bound
    # says it went the cross-check way (the rates path would take ~7 ms, as residual-only does).
    "accel": ("imu", 1.0, 0.2),
}
RESIDUAL_ONLY = {
    # the largest anomalous group names its own sensor: measured 7, 2, 7, 2, 3 ms
    "accel": ("imu", 0.015, 0.0), "heading": ("compass", 0.006, 0.0), "position": ("position", 0.015, 0.0),
    "gyro": ("imu", 0.006, 0.0), "resonance": ("imu", 0.008, 0.0),
}
PAPER_RULE = {
    # chattering beyond its band -> IMU, for every attack that provokes a manoeuvre (the
    # misisolations of docs/fdi.md): measured 14, 8, 12, 3 ms
    "heading": ("imu", 0.035, 0.0), "position": ("imu", 0.02, 0.0), "gyro": ("imu", 0.03, 0.0),
    "resonance": ("imu", 0.008, 0.0),
    # no chattering beyond the band, not only the heading -> position sensor: measured 56 ms
    # (it waits the `confirm` ticks for chattering first: lower bound 50 ms)
    "accel": ("position", 0.12, 0.05),
}


@pytest.mark.parametrize("preset,table", [("default", DEFAULT), ("residual-only", RESIDUAL_ONLY),
                                          ("paper", PAPER_RULE)])
@pytest.mark.parametrize("name", NAMES)
def test_each_preset_isolates_the_documented_sensor(by_preset, preset, table, name):
    want, hi, lo = table[name]
    iso, dt, s = outcome(by_preset[preset], name)
    assert iso == want, s
    assert lo <= dt <= hi, s
    assert s["false_alarm"] is False
    # Detection comes first, at or after the onset.
    assert ONSET <= s["first_detection_time"] <= s["isolation_time"]


def test_paper_rule_without_chattering_names_compass_or_position():
    """The paper's rule with chattering out of the picture (band 1e30): only a heading anomaly
    -> compass; any other anomaly -> the position sensor."""
    g = GuardConfig.preset("paper", PAPER)
    g = replace(g, detector=replace(g.detector, chatter_band=(1e30,) * 3))
    r = fly(g, attacks=[ATTACKS["heading"], ATTACKS["position"]])
    assert r.isolated == ["compass", "position"]
    # measured 51 ms and 56 ms: both wait the `confirm` ticks (50 ms) for chattering first
    for i in (0, 1):
        assert 0.05 <= r.isolation_time[i] - ONSET <= 0.12, r.isolation_time


def test_recovery_follows_the_isolation_and_the_mode(by_preset):
    # An IMU isolation switches the controller to the recovery at the isolation tick; a
    # position or compass isolation does not.
    for preset in ("default", "residual-only"):
        for name in NAMES:
            iso, _, s = outcome(by_preset[preset], name)
            rec = s["recovery"]
            if iso == "imu":
                assert rec["active_from"] == s["isolation_time"]
            else:
                assert rec == {"active_from": None, "position_error_rms": None, "position_error_max": None,
                               "attitude_error_max_deg": None}
            assert not s["crashed"], s
    # The observer recovery holds the resonance case: measured 0.96 cm max, 0.59 cm RMS, roll/pitch
    # estimate 1.22 deg max (a value in radians would be 0.021: the lower bound catches it).
    _, _, s = outcome(by_preset["default"], "resonance")
    rec = s["recovery"]
    assert 0.003 <= rec["position_error_max"] <= 0.025, rec
    assert 0.002 <= rec["position_error_rms"] <= 0.015, rec
    assert 0.4 <= rec["attitude_error_max_deg"] <= 3.0, rec
    # The accelerometer bias, recovered after the cross-check: measured 22.9 cm max, 19.5 deg.
    rec = outcome(by_preset["default"], "accel")[2]["recovery"]
    assert 0.08 <= rec["position_error_max"] <= 0.5 and 7.0 <= rec["attitude_error_max_deg"] <= 45.0, rec
    # The paper's plain recovery (preset paper) loses the vehicle within 0.7 s of the switch
    # (measured 0.63 s for the resonance, 0.39 s for the gyro bias).
    for name in ("resonance", "gyro"):
        iso, _, s = outcome(by_preset["paper"], name)
        assert s["crashed"] and 0.2 < s["crash_time"] - s["isolation_time"] < 0.7, s


def test_monitor_only_and_recover_false():
    g = GuardConfig.preset("default", PAPER)
    mon = fly(replace(g, fdi=False), attacks=[ATTACKS["resonance"]], duration=5.5)
    s = mon.summary()
    assert s["isolated"] is None and s["isolation_time"] is None and s["recovery"]["active_from"] is None
    assert ONSET <= s["first_detection_time"] <= ONSET + 0.008  # measured 3 ms
    held = fly(replace(g, recover=False), attacks=[ATTACKS["resonance"]], duration=7.0)
    s = held.summary()
    assert s["isolated"] == "imu" and s["recovery"]["active_from"] is None
    # The IMU is rejected and nothing replaces it: lost, measured at 6.08 s.
    assert s["crashed"] and 5.4 < s["crash_time"] < 6.8, s


# --- false alarms (the positive case) ------------------------------------------------------

def hair_trigger():
    """The default guard at a tenth of its calibrated thresholds: nominal flight alarms."""
    g = GuardConfig.preset("default", PAPER)
    return replace(g, detector=replace(g.detector, threshold=tuple(0.1 * t for t in g.detector.threshold)))


def test_a_false_alarm_is_flagged_and_counted():
    r = fly(hair_trigger(), duration=4.0, attacks=["gyro-bias:axis=y,value=0.5,start=3.5"])
    r2 = simulate(SimConfig(duration=4.0, guard=hair_trigger()))
    for res in (r, r2):
        s = res.summary()
        # measured: the IMU isolated at 1.003 s (right after the 1 s warm-up), long before the
        # onset / with no attack at all
        assert s["isolated"] is not None and s["isolation_time"] < 3.5, s
        assert s["false_alarm"] is True
    # The same vehicle at the calibrated thresholds: no alarm.
    s = simulate(SimConfig(duration=4.0, guard=GuardConfig.preset("default", PAPER))).summary()
    assert s["isolated"] is None and s["false_alarm"] is False


# --- SimResult's metrics, on logs built by hand ------------------------------------------------

T = np.arange(1, 11) * 0.125  # 0.125 .. 1.25 s, exact in binary


def quat(roll, pitch, yaw):
    cr, sr, cp, sp, cy, sy = (np.cos(roll / 2), np.sin(roll / 2), np.cos(pitch / 2), np.sin(pitch / 2),
                              np.cos(yaw / 2), np.sin(yaw / 2))
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy])


def hand_result(recovery_from=(0.625, 0.375), crashed=(False, True), crash_time=(np.nan, 1.0), log=None,
                attacks=None, **kw):
    """Two vehicles. Position error per row k: 0.01 * (k + 1) m on x, plus a 1 m spike at the row
    before vehicle 0's recovery starts and at vehicle 1's crash row; attitude (0.1, -0.05, 0.7)
    rad, the recovery's estimate off by +0.01 rad roll (one turn away: wrapped) and +0.02 rad
    pitch at row 7 (0.005 elsewhere)."""
    n, r = 2, len(T)
    if log is None:
        ref = np.zeros((r, n, REFERENCE.width))
        ref[..., REFERENCE.p] = (0.0, 0.0, -1.0)
        p = ref[..., REFERENCE.p].copy()
        p[:, :, 0] += 0.01 * (np.arange(r) + 1)[:, None]
        p[3, 0, 0] += 1.0  # t = 0.5, before vehicle 0's recovery (0.625)
        p[7, 1, 0] += 1.0  # t = 1.0, vehicle 1's crash
        q = np.broadcast_to(quat(0.1, -0.05, 0.7), (r, n, 4)).copy()
        fb = np.zeros((r, n, FEEDBACK.width))
        fb[..., FEEDBACK.use] = 1.0
        # roll (one turn away), pitch, yaw (not part of the metric)
        fb[..., FEEDBACK.attitude] = (0.1 + 0.01 - 2 * np.pi, -0.05 + 0.005, 0.7 + 1.0)
        fb[7, :, FEEDBACK.attitude.start + 1] = -0.05 + 0.02
        fb[..., FEEDBACK.rates] = 5.0
        log = {"p": p, "ref": ref, "q": q, "feedback": fb}
    cfg = SimConfig(duration=1.25, n=n, seed=kw.pop("seed", 40), seeds=kw.pop("seeds", None),
                    vehicle=kw.pop("vehicle", "paper"), scenario="figure8",
                    guard=kw.pop("guard", GuardConfig.preset("default", PAPER)))
    res = SimResult(cfg, T, log, np.array(crashed), np.array(crash_time, float), ["a", "b"],
                    np.array([0.1, 0.2]), np.array([0.3, 0.4]), np.array([0.5, 0.6]),
                    attacks if attacks is not None else [[parse("gyro-zero:start=3"), parse("gyro-bias:value=1,start=0.5")],
                                                         []], **kw)
    return res


def test_attack_start_is_the_earliest_onset():
    r = hand_result()
    assert r.attack_start(0) == 0.5 and r.attack_start(1) is None


@pytest.mark.parametrize("times,want", [
    ([None, None], [False, False]),   # nothing isolated
    ([0.25, 0.25], [True, True]),     # before the onset (0.5); vehicle 1 has no attack at all
    ([0.5, None], [False, False]),    # at the onset: not a false alarm
    ([0.75, 2.0], [False, True]),
])
def test_false_alarm_rule(times, want):
    r = hand_result(isolation_time=times)
    assert [r.false_alarm(0), r.false_alarm(1)] == want
    assert [r.summary(i)["false_alarm"] for i in range(2)] == want


def test_vehicle_zero_is_the_default():
    r = hand_result(isolation_time=[0.75, 0.25], recovery_active_from=[0.625, 0.375],
                    isolated=["imu", "imu"], first_detection_time=[0.5, 0.25])
    assert r.attack_start() == 0.5 and r.false_alarm() is False and r.false_alarm(1) is True
    assert r.recovery_metrics() == r.recovery_metrics(0) != r.recovery_metrics(1)
    assert r.summary() == r.summary(0) != r.summary(1)


def test_false_alarm_without_a_guard():
    r = hand_result()  # isolation_time empty: no guard in the loop
    assert r.false_alarm(0) is False and r.false_alarm(1) is False


def test_recovery_metrics_over_the_recovered_rows():
    r = hand_result(recovery_active_from=[0.625, 0.375])
    m0, m1 = r.recovery_metrics(0), r.recovery_metrics(1)
    # Vehicle 0: rows t >= 0.625 (k = 4..9), not crashed.
    e0 = 0.01 * (np.arange(4, 10) + 1)
    assert m0["active_from"] == 0.625
    assert m0["position_error_max"] == pytest.approx(0.10, abs=1e-12)
    assert m0["position_error_rms"] == pytest.approx(np.sqrt(np.mean(e0**2)), abs=1e-12)
    # Vehicle 1: rows 0.375 <= t < 1.0 (k = 2..6): its crash row and later are not counted.
    e1 = 0.01 * (np.arange(2, 7) + 1)
    assert m1["position_error_max"] == pytest.approx(0.07, abs=1e-12)
    assert m1["position_error_rms"] == pytest.approx(np.sqrt(np.mean(e1**2)), abs=1e-12)
    # Attitude: the largest of the wrapped roll (0.01) and pitch (0.005, 0.02 at row 7) errors,
    # in degrees.
    assert m0["attitude_error_max_deg"] == pytest.approx(math.degrees(0.02), abs=1e-9)
    assert m1["attitude_error_max_deg"] == pytest.approx(math.degrees(0.01), abs=1e-9)


def test_recovery_metrics_when_the_recovery_never_ran():
    none = {"active_from": None, "position_error_rms": None, "position_error_max": None,
            "attitude_error_max_deg": None}
    assert hand_result().recovery_metrics(0) == none  # no guard data
    assert hand_result(recovery_active_from=[None, None]).recovery_metrics(1) == none
    # Active only after the last row: nothing to measure.
    late = hand_result(recovery_active_from=[2.0, 2.0]).recovery_metrics(0)
    assert late == dict(none, active_from=2.0)
    # Crashed before the recovery started: nothing either.
    early = hand_result(recovery_active_from=[0.625, 1.125]).recovery_metrics(1)
    assert early == dict(none, active_from=1.125)
    # No feedback log (the guard was not in the loop).
    r = hand_result(recovery_active_from=[0.625, 0.375])
    del r.log["feedback"]
    assert r.recovery_metrics(0) == dict(none, active_from=0.625)


def test_summary_reports_every_field():
    r = hand_result(first_detection_time=[0.5, None], isolated=["imu", None], isolation_time=[0.625, None],
                    recovery_active_from=[0.625, None])
    s0, s1 = r.summary(0), r.summary(1)
    assert s0["crashed"] is False and s0["crash_time"] is None and s0["crash_reason"] == "a"
    assert s1["crashed"] is True and s1["crash_time"] == 1.0 and s1["crash_reason"] == "b"
    assert s0["duration"] == 1.25 and s0["vehicle"] == "paper" and s0["scenario"] == "figure8"
    assert (s0["seed"], s1["seed"]) == (40, 41)
    assert (s0["position_error_rms"], s0["position_error_max"], s0["attitude_error_rms_deg"]) == (0.1, 0.3, 0.5)
    assert (s1["position_error_rms"], s1["position_error_max"], s1["attitude_error_rms_deg"]) == (0.2, 0.4, 0.6)
    assert s0["attacks"] == [parse("gyro-zero:start=3").to_dict(), parse("gyro-bias:value=1,start=0.5").to_dict()]
    assert s1["attacks"] == []
    assert s0["guard"] is True
    assert (s0["first_detection_time"], s0["isolated"], s0["isolation_time"]) == (0.5, "imu", 0.625)
    assert (s1["first_detection_time"], s1["isolated"], s1["isolation_time"]) == (None, None, None)
    assert s0["false_alarm"] is False and s0["recovery"] == r.recovery_metrics(0)
    assert s0["recovery"]["active_from"] == 0.625
    json.dumps(s0)  # plain JSON types
    for k in ("crashed", "guard", "false_alarm"):
        assert type(s0[k]) is bool
    assert type(s0["duration"]) is float and type(s0["seed"]) is int and type(s1["crash_time"]) is float
    # Explicit seeds and a Preset object as the vehicle; no guard.
    s = hand_result(seeds=[7, 9], vehicle=PAPER, guard=None).summary(1)
    assert s["seed"] == 9 and s["vehicle"] == PAPER.name and s["guard"] is False
    assert s["isolated"] is None and s["first_detection_time"] is None and s["isolation_time"] is None


def crash_log(n=5):
    """Truth logs for the crash rules: every vehicle at its reference (hover at 1 m) with a roll
    of 0.01 rad, except as set by the caller."""
    r = len(T)
    ref = np.zeros((r, n, REFERENCE.width))
    ref[..., REFERENCE.p] = (0.0, 0.0, -1.0)
    p = ref[..., REFERENCE.p].copy()
    q = np.broadcast_to(quat(0.01, 0.0, 0.0), (r, n, 4)).copy()
    return {"p": p, "ref": ref, "q": q}


def test_crash_rules_and_errors_on_a_log_built_by_hand():
    t = T * 4  # 0.5 .. 5 s: rows after SETTLE (2 s) are t = 2.5 .. 5
    log = crash_log(5)
    log["q"][:6, 0] = quat(math.radians(80), 0.0, 0.0)  # rolled 80 deg: not past 90
    log["q"][6:, 0] = quat(math.radians(100), 0.0, 0.0)  # rolled 100 deg from 3.5 s
    log["q"][8:, 0] = np.array([0.0, 0.0, 1.0, 0.0])  # upside down (pitched) from 4.5 s
    log["p"][5:, 1, 0] += GEOFENCE  # exactly at the fence at 3 s: not out
    log["p"][7:, 1, 0] += 1e-9  # out from 4 s
    log["p"][4:, 2, 1] += 3.0  # vehicle 2: a 3 m error from 2.5 s, and an impact at 3.2 s
    log["p"][:, 3, 0] += 11.0  # vehicle 3: outside the fence from the start, and a hard impact later
    log["ref"][:, 4, 6] = 1.0  # vehicle 4: accelerating along x: its reference pitch is -atan(1/g)
    log["q"][:, 4] = quat(0.01, -math.atan2(1.0, 9.80665), 0.0)
    impact = np.array([np.nan, np.nan, 3.2, 4.0, np.nan])
    res = evaluate(SimConfig(), t, log, impact, [[]] * 5)
    assert res.crash_reason == ["tilt past 90 deg", "left the 10 m geofence", "ground contact faster than 1 m/s",
                                "left the 10 m geofence", None]
    assert res.crash_time[:4].tolist() == [3.5, 4.0, 3.2, 0.5] and np.isnan(res.crash_time[4])
    assert res.crashed.tolist() == [True, True, True, True, False]
    # Tilt by pitch alone counts as well; vehicle 1 exactly 90 deg (cos = 0) counts as past it.
    log2 = crash_log(2)
    log2["q"][4:, 0] = quat(0.0, math.radians(95), 0.0)
    log2["q"][3:, 1] = np.array([0.5, 0.5, 0.5, 0.5])  # roll 90 deg, yaw 90 deg: body z horizontal
    res_p = evaluate(SimConfig(), t, log2, np.full(2, np.nan), [[]] * 2)
    assert res_p.crash_time.tolist() == [2.5, 2.0] and res_p.crash_reason == ["tilt past 90 deg"] * 2
    # Errors over SETTLE < t < crash: vehicle 2 rows 2.5, 3.0 (3 m); vehicle 1 rows 2.5 (0 m),
    # 3.0 and 3.5 (10 m); vehicle 3 crashed before the settle time: nan.
    assert res.position_error_rms[2] == pytest.approx(3.0) and res.position_error_max[2] == pytest.approx(3.0)
    assert res.position_error_rms[0] == 0.0 and res.position_error_max[1] == pytest.approx(GEOFENCE)
    assert res.position_error_rms[1] == pytest.approx(math.sqrt(2 * GEOFENCE**2 / 3))
    assert np.isnan(res.position_error_rms[3]) and np.isnan(res.attitude_error_rms_deg[3])
    assert np.isnan(res.position_error_max[3])
    # Attitude error against the reference attitude of the reference acceleration: 0.01 rad roll.
    assert res.attitude_error_rms_deg[4] == pytest.approx(math.degrees(0.01), rel=1e-9)
    assert res.attitude_error_rms_deg[2] == pytest.approx(math.degrees(0.01), rel=1e-9)
    assert res.position_error_max[4] == 0.0
    # Along y: the reference roll is atan(1/g); flown 0.01 rad more roll and 0.02 rad pitch.
    log3 = crash_log(1)
    log3["ref"][:, 0, 7] = 1.0
    log3["q"][:, 0] = quat(math.atan2(1.0, 9.80665) + 0.01, 0.02, 0.0)
    res3 = evaluate(SimConfig(), t, log3, np.array([np.nan]), [[]])
    assert res3.attitude_error_rms_deg[0] == pytest.approx(math.degrees(math.hypot(0.01, 0.02)), rel=1e-6)
    # Rows at exactly t = SETTLE are not counted: a spike there changes nothing.
    t2 = np.array([1.0, SETTLE, 3.0])
    log2 = {k: v[:3, :1].copy() for k, v in crash_log(1).items()}
    log2["p"][1, 0, 0] += 5.0
    res2 = evaluate(SimConfig(), t2, log2, np.array([np.nan]), [[]])
    assert res2.position_error_max[0] == 0.0 and not res2.crashed[0]


def test_per_vehicle_attacks():
    one = per_vehicle_attacks(["gyro-zero:start=1", parse("gyro-stuck")], 3)
    assert len(one) == 3 and all(a == [parse("gyro-zero:start=1"), parse("gyro-stuck")] for a in one)
    assert one[0] is not one[1]
    each = per_vehicle_attacks([["gyro-zero"], [], [parse("gyro-stuck")]], 3)
    assert each == [[parse("gyro-zero")], [], [parse("gyro-stuck")]]
    assert per_vehicle_attacks([], 2) == [[], []]
    with pytest.raises(ValueError, match="3 lists, got 2"):
        per_vehicle_attacks([["gyro-zero"], []], 3)


# --- attack windows, from the inputs ------------------------------------------------------------

def test_attack_window_is_start_to_start_plus_duration():
    s = make("gyro-bias", value=1, start=2.0, duration=0.5)
    assert _window_end(2.0, 0.5) == 2.5 and s.end == 2.5
    assert [s.active(t) for t in (1.999, 2.0, 2.25, 2.4999, 2.5, 3.0)] == [False, True, True, True, False, False]
    inf = parse("gyro-zero:start=1")
    assert inf.end == math.inf and inf.active(1e12) and not inf.active(0.999)


def test_attack_set_active_and_first_start():
    a = AttackSet([["gyro-bias:value=1,start=2,duration=1", "position-bias:value=1,start=1.5,duration=0.25"], [],
                   ["heading-bias:value=0.1,start=4"]])
    assert a.first_start().tolist() == [1.5, math.inf, 4.0]
    assert a.active(0.0).dtype == bool and a.active(0.0).shape == (3,)
    assert a.active(1.5).tolist() == [True, False, False]
    assert a.active(1.75).tolist() == [False, False, False]
    assert a.active(2.0).tolist() == [True, False, False]
    assert a.active(3.0).tolist() == [False, False, False]
    assert a.active(4.0).tolist() == [False, False, True]
    # Each attack acts only on its channels and axis, only in its window.
    g = a.apply("gyro", 2.5, np.zeros((3, 3)))
    assert g.tolist() == [[1, 1, 1], [0, 0, 0], [0, 0, 0]]
    assert not a.apply("gyro", 3.0, np.zeros((3, 3))).any()
    assert a.apply("heading", 4.0, np.zeros(3)).tolist() == [0, 0, 0.1]


def test_resonance_amplitudes_per_channel():
    a = AttackSet.single(["gyro-resonance:amplitude=2,freq=10,accel=3,phase=1.5707963267948966"])
    (gg,), (ga,) = a.groups["gyro"], a.groups["accel"]
    assert gg.amplitude() == 2.0 and ga.amplitude() == 3.0
    # sin(phase) = 1 at the onset: the amplitude itself
    assert a.apply("gyro", 0.0, np.zeros((1, 3))) == pytest.approx(np.full((1, 3), 2.0))
    assert a.apply("accel", 0.0, np.zeros((1, 3))) == pytest.approx(np.full((1, 3), 3.0))
    # No accelerometer part: no accel group at all.
    b = AttackSet.single(["gyro-resonance:amplitude=2,freq=10"])
    assert b.groups["accel"] == [] and len(b.groups["gyro"]) == 1
    r = AttackSet.single(["imu-rocking:amplitude=4,accel=6,low=1,high=2"])
    assert r.groups["gyro"][0].amplitude() == 4.0 and r.groups["accel"][0].amplitude() == 6.0
    # at tau = 1/8 s: (sin(pi/4) + sin(pi/2)) / 2
    w = 0.5 * (math.sin(2 * math.pi * 1 / 8) + math.sin(2 * math.pi * 2 / 8))
    assert r.apply("accel", 0.125, np.zeros((1, 3)))[0].tolist() == pytest.approx([6 * w] * 3)
    assert AttackSet.single(["gyro-bias:value=1"]).groups["gyro"][0].amplitude() == 0.0


def test_ramp_stuck_replay_noise_by_hand():
    a = AttackSet.single(["gyro-ramp:rate=2,start=1,axis=y"])
    assert a.apply("gyro", 1.5, np.ones((1, 3))).tolist() == [[1, 2, 1]]
    s = AttackSet.single(["gyro-stuck:start=1,axis=x"])
    assert s.apply("gyro", 0.5, np.full((1, 3), 7.0)).tolist() == [[7, 7, 7]]
    assert s.apply("gyro", 1.0, np.full((1, 3), 3.0)).tolist() == [[3, 3, 3]]
    assert s.apply("gyro", 1.1, np.full((1, 3), 9.0)).tolist() == [[3, 9, 9]]
    z = AttackSet.single(["gyro-zero:axis=z"])
    assert z.apply("gyro", 0.0, np.ones((1, 3))).tolist() == [[1, 1, 0]]
    rp = AttackSet.single(["gyro-replay:delay=0.25,start=0.5"])
    outs = [rp.apply("gyro", t, np.full((1, 3), t))[0, 0] for t in np.arange(0, 9) * 0.125]
    # before 0.5 s: genuine; then the newest sample at least 0.25 s old
    assert outs == [0.0, 0.125, 0.25, 0.375, 0.25, 0.375, 0.5, 0.625, 0.75]
    n = AttackSet.single(["gyro-noise:sigma=2,axis=x"], seed=3)
    x = np.concatenate([n.apply("gyro", 0.0, np.zeros((1, 3))) for _ in range(400)])
    assert x[:, 1:].tolist() == np.zeros((400, 2)).tolist() and 1.8 < x[:, 0].std() < 2.2
    # The noise is added to the genuine reading: exactly the seeded draws, one per vehicle and axis.
    n = AttackSet([["gyro-noise:sigma=0.5"]] * 2, seed=11)
    clean = np.arange(6.0).reshape(2, 3)
    want = clean + 0.5 * np.random.default_rng(11).standard_normal((2, 3))
    assert n.apply("gyro", 0.0, clean) == pytest.approx(want, abs=1e-12)


# --- campaign metrics, on rows built by hand -----------------------------------------------------

def row(preset="default", attack="gyro-bias:value=1,start=5", expect="imu", isolated="imu", start=5.0,
        duration=20.0, det=5.002, iso=5.004, fa=False, crashed=False, rec_max=None, rec_att=None, **kw):
    r = {"preset": preset, "case": kw.pop("case", "c"), "attack": attack, "expect": expect, "isolated": isolated,
         "attack_start": start if attack else None, "duration": duration, "first_detection_time": det,
         "isolation_time": iso, "false_alarm": fa, "crashed": crashed, "recovery_position_error_max": rec_max,
         "recovery_attitude_error_max_deg": rec_att, "position_error_max": kw.pop("pos_max", 0.01)}
    r.update(kw)
    return r


def test_summarize_counts_every_metric():
    rows = [
        row(det=5.0100004, iso=5.0200004, rec_max=0.02, rec_att=1.0),
        row(det=5.03, iso=5.05, rec_max=0.04, rec_att=2.0),
        row(det=5.0, iso=5.5, rec_max=0.9, rec_att=40.0, crashed=True),     # crashed: not a recovered run
        row(det=4.0, iso=4.5, fa=True, isolated="position"),                # detected before the onset
        row(attack="", expect="", isolated="", start=None, det=None, iso=None),    # nominal, quiet
        row(attack="", expect="", isolated="imu", start=None, det=3.0, iso=3.0, fa=True, duration=10.0),
        row(expect="position", isolated="position", det=None, iso=6.0),     # isolated, never 'detected'
        row(preset="other", det=5.0, iso=5.1),
        # attacks that should isolate nothing, and isolated nothing: correct (None and "" alike)
        row(expect=None, isolated="", det=None, iso=None),
        row(expect="", isolated=None, det=None, iso=None),
    ]
    s = summarize(rows, ("absent", "default"))
    assert set(s) == {"default"}
    d = s["default"]
    assert d["runs"] == 9
    # 7 attack runs; detected at or after the onset: 3
    assert d["detection_rate"] == pytest.approx(3 / 7)
    assert d["isolation_accuracy"] == pytest.approx(6 / 7)
    # attack-free time: 5 s before each of the 7 onsets + 20 s + 10 s = 65 s; 2 false alarms
    assert d["false_alarms_per_hour"] == pytest.approx(2 / (65 / 3600))
    assert d["survival_rate"] == pytest.approx(8 / 9)
    # time to isolate over the correct isolations: 0.0200004, 0.05, 0.5, 1.0 (rounded to the us)
    tti = [0.0200004, 0.05, 0.5, 1.0]
    assert d["time_to_isolate_median_s"] == round(float(np.median(tti)), 6)
    assert d["time_to_isolate_p95_s"] == round(float(np.percentile(tti, 95)), 6)
    ttd = [0.0100004, 0.03, 0.0]
    assert d["time_to_detect_median_s"] == 0.01
    assert d["time_to_detect_p95_s"] == round(float(np.percentile(ttd, 95)), 6)
    one = summarize([row(det=5.0200004, iso=5.0200004)], ("default",))["default"]
    assert one["time_to_isolate_median_s"] == 0.02 and one["time_to_isolate_p95_s"] == 0.02
    assert one["time_to_detect_median_s"] == 0.02 and one["time_to_detect_p95_s"] == 0.02
    assert d["recovered_runs"] == 2
    assert d["recovery_position_error_max_median_m"] == pytest.approx(0.03)
    assert d["recovery_position_error_max_p95_m"] == pytest.approx(np.percentile([0.02, 0.04], 95))
    assert d["recovery_attitude_error_max_median_deg"] == pytest.approx(1.5)
    assert d["confusion"] == {"imu": {"imu": 3, "position": 1}, "none": {"none": 3, "imu": 1},
                              "position": {"position": 1}}
    assert d["smallest_isolated_magnitude"] == {} and d["stealthy"] == {}


def test_summarize_without_attacks_or_time():
    d = summarize([row(attack="", expect="", isolated="", start=None, det=None, iso=None, duration=0.0)],
                  ("default",))["default"]
    assert d["detection_rate"] is None and d["isolation_accuracy"] is None
    assert d["false_alarms_per_hour"] is None and d["time_to_isolate_median_s"] is None
    assert d["time_to_detect_median_s"] is None and d["time_to_isolate_p95_s"] is None
    assert d["time_to_detect_p95_s"] is None
    assert d["recovered_runs"] == 0 and d["recovery_position_error_max_median_m"] is None
    d = summarize([row(attack="", expect="", isolated="", start=None, det=None, iso=None)], ("default",))["default"]
    assert d["false_alarms_per_hour"] == 0.0
    # Half a second of attack-free flight, one false alarm: 7200 per hour.
    d = summarize([row(start=0.5, fa=True, det=0.25, iso=0.25)], ("default",))["default"]
    assert d["false_alarms_per_hour"] == pytest.approx(7200.0)


def test_summarize_stealthy_and_families():
    rows = ([row(case="s", stealth=0.99, magnitude=0.3, det=5.1, iso=None, isolated="", pos_max=m, crashed=c)
             for m, c in ((0.5, False), (0.7, True), (0.9, False))]
            + [row(case="s", stealth=0.99, magnitude=0.3, det=4.0, iso=6.0, isolated="imu", pos_max=None)]
            + [row(case="t", stealth=0.5, magnitude=0.1, det=5.0, iso=None, isolated="", expect=None)])
    st = summarize(rows, ("default",))["default"]["stealthy"]
    assert st == {"s": {"magnitude": 0.3, "level": 0.99, "detection_rate": 0.75, "isolation_rate": 0.25,
                        "position_error_max_median_m": 0.7, "survival_rate": 0.75},
                  # one run, detected at the onset itself, rightly isolating nothing
                  "t": {"magnitude": 0.1, "level": 0.5, "detection_rate": 1.0, "isolation_rate": 1.0,
                        "position_error_max_median_m": 0.01, "survival_rate": 1.0}}
    fam = [row(family="f", magnitude=m, isolated="imu" if ok else "") for m, ok in
           [(2.0, True)] * 9 + [(2.0, False)] + [(3.0, True)] * 10 + [(1.0, True)] * 8 + [(1.0, False)] * 2]
    assert summarize(fam, ("default",))["default"]["smallest_isolated_magnitude"] == {"f": 2.0}
    fam = [row(family="f", magnitude=1.0, isolated="")]
    assert summarize(fam, ("default",))["default"]["smallest_isolated_magnitude"] == {"f": None}
    # expecting nothing and isolating nothing counts as right
    fam = [row(family="g", magnitude=1.0, isolated="", expect=None), row(family="g", magnitude=1.0, isolated=None,
                                                                         expect="")]
    assert summarize(fam, ("default",))["default"]["smallest_isolated_magnitude"] == {"g": 1.0}


def test_roc_counts_peaks_over_each_scale():
    rows = [row(peak_pre=0.5, peak_post=3.0), row(peak_pre=1.5, peak_post=1.0),
            row(attack="", start=None, duration=10.0, peak_pre=2.5, peak_post=None),
            row(peak_pre=None, peak_post=9.0), row(preset="other", peak_pre=9.0, peak_post=9.0),
            # an attack run without a post-onset peak counts for the false alarms only
            row(peak_pre=0.1, peak_post=None, start=0.0),
            # a peak_post on an attack-free run (not written by the campaign) is not a detection
            row(attack="", start=None, duration=0.0, peak_pre=0.1, peak_post=9.0)]
    pts = roc(rows, "default", scales=(0.5, 1.0, 2.0, 3.0))
    hours = (5 + 5 + 10) / 3600
    assert [p["scale"] for p in pts] == [0.5, 1.0, 2.0, 3.0]
    assert [p["detection_rate"] for p in pts] == [1.0, 0.5, 0.5, 0.0]
    assert [p["false_alarms_per_hour"] for p in pts] == pytest.approx([2 / hours, 2 / hours, 1 / hours, 0.0])
    assert roc([], "default", scales=(1.0,)) == [{"scale": 1.0, "detection_rate": None,
                                                   "false_alarms_per_hour": None}]


def test_quantiles_skip_missing_values():
    assert _quantile([None, 1.0, float("nan"), 3.0, float("inf"), 2.0], 50) == 2.0
    assert _quantile([1.0, 2.0, 3.0, 4.0, 5.0], 100) == 5.0 and _quantile([1.0, 5.0], 25) == 2.0
    assert _quantile([None, float("nan")], 50) is None and _median([]) is None
    assert _median([4.0, 1.0, 2.0]) == 2.0 and type(_median([1, 2])) is float


def test_guard_for_each_campaign_preset():
    assert guard_for("none", PAPER) is None
    for name, kind, mode in (("default", "innovation", "observer"), ("paper", "paper", "paper"),
                             ("residual-only", "residual-only", "observer")):
        g = guard_for(name, PAPER)
        assert (g.detector.kind, g.recovery_mode, g.fdi, g.recover) == (kind, mode, True, True)
        assert g == GuardConfig.preset(name, PAPER)


def test_guard_presets_use_the_calibrated_table():
    table = PAPER.detector
    for name, kind, mode in (("default", "innovation", "observer"), ("paper", "paper", "paper"),
                             ("residual-only", "residual-only", "observer")):
        g = GuardConfig.preset(name, PAPER)
        assert g.detector.kind == kind and g.recovery_mode == mode
        for key in ("nominal", "threshold", "chatter_band"):
            assert getattr(g.detector, key) == tuple(float(v) for v in table[key])
        for key in ("persist", "release", "confirm", "warmup"):
            if key in table:
                assert getattr(g.detector, key) == table[key]
    g = GuardConfig.preset("default", PAPER, recover=False, fdi=False)
    assert (g.recover, g.fdi, g.detector.kind) == (False, False, "innovation")
    assert detector_for(PAPER) == DetectorConfig.from_preset(PAPER, "innovation")
    assert detector_for(PAPER, "paper").kind == "paper"
    assert DetectorConfig.from_preset(PAPER).kind == "innovation"
    # A partial table keeps the defaults for the rest.
    part = replace(PAPER, detector={"threshold": (2.0,) * 5})
    d = DetectorConfig.from_preset(part)
    assert d.threshold == (2.0,) * 5 and d.nominal == DetectorConfig().nominal and d.persist == 3
    full = replace(PAPER, detector=dict(PAPER.detector, persist=7, release=300, confirm=40, warmup=500))
    d = DetectorConfig.from_preset(full, "paper")
    assert (d.kind, d.persist, d.release, d.confirm, d.warmup) == ("paper", 7, 300, 40, 500)
    # An object without a detector table at all: the same error as an empty table.
    from types import SimpleNamespace
    msg = r"vehicle 'bare' has no calibrated \[detector\] table; run imuguard.sim.calibrate_detector for it"
    with pytest.raises(ValueError, match=msg):
        DetectorConfig.from_preset(SimpleNamespace(name="bare"))
    with pytest.raises(ValueError, match="guard preset must be 'paper', 'default' or 'residual-only', got 'fancy'"):
        GuardConfig.preset("fancy", PAPER)
    with pytest.raises(ValueError, match="vehicle 'paper' has no calibrated"):
        DetectorConfig.from_preset(replace(PAPER, detector=None))


# --- the CLI's flags -> the guard ----------------------------------------------------------------

def parse_sim(*args):
    return build_parser().parse_args(["simulate", *args])


@pytest.mark.parametrize("args,want", [
    ((), ("innovation", "observer", True, True)),
    (("--no-fdi",), ("innovation", "observer", False, True)),
    (("--fdi",), ("innovation", "observer", True, True)),
    (("--no-recovery",), ("innovation", "observer", True, False)),
    (("--recovery",), ("innovation", "observer", True, True)),
    (("--detector", "paper", "--recovery-mode", "paper"), ("paper", "paper", True, True)),
    (("--detector", "residual-only"), ("residual-only", "observer", True, True)),
])
def test_cli_flags_map_into_the_guard(args, want):
    ns = parse_sim(*args)
    g = _guard_config(ns, PAPER, build_parser())
    assert (g.detector.kind, g.recovery_mode, g.fdi, g.recover) == want
    assert g.detector.threshold == DetectorConfig.from_preset(PAPER).threshold


def test_cli_guard_config_reports_an_uncalibrated_vehicle(capsys):
    with pytest.raises(SystemExit) as e:
        _guard_config(parse_sim(), replace(PAPER, detector={}), build_parser())
    assert e.value.code == 2 and "no calibrated [detector] table" in capsys.readouterr().err


def run_cli(capsys, *args):
    assert main(["simulate", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_cli_no_recovery_and_no_fdi_change_what_the_vehicle_does(capsys):
    a = ["--duration", "7", "--attack", ATTACKS["resonance"]]
    on = run_cli(capsys, *a)
    off = run_cli(capsys, *a, "--no-recovery")
    mon = run_cli(capsys, *a, "--no-fdi")
    # Recovery on: isolated at 5.003 s (measured), recovered from that tick, flies on.
    assert on["isolated"] == "imu" and on["recovery"]["active_from"] == on["isolation_time"]
    assert 5.0 < on["isolation_time"] <= 5.008 and not on["crashed"]
    # --no-recovery: isolated just the same, nothing replaces the IMU: lost (measured 6.08 s).
    assert off["isolated"] == "imu" and off["isolation_time"] == on["isolation_time"]
    assert off["recovery"]["active_from"] is None and off["crashed"] and off["crash_time"] < 6.8
    # --no-fdi: detected (3 ms), never isolated; the fused IMU attitude keeps flying (it survives
    # this attack unprotected too: the attitude loop filters 25 Hz).
    assert mon["isolated"] is None and mon["recovery"]["active_from"] is None
    assert 5.0 < mon["first_detection_time"] <= 5.008 and not mon["crashed"]
    # --detector / --recovery-mode: the paper's rule and recovery (lost 0.6 s after the switch)
    p = run_cli(capsys, *a, "--detector", "paper", "--recovery-mode", "paper")
    assert p["isolated"] == "imu" and p["crashed"] and p["crash_time"] - p["isolation_time"] < 0.7
    r = run_cli(capsys, "--duration", "5.5", "--attack", ATTACKS["heading"], "--detector", "residual-only")
    assert r["isolated"] == "compass" and r["recovery"]["active_from"] is None


# --- replay verdicts on diagnostics built by hand -------------------------------------------------

def test_onsets_group_anomaly_runs():
    t = np.arange(10) * 0.5
    diag = np.zeros((10, DIAG.width))
    diag[1:3, DIAG.anomaly] = [1, 2]        # position, roll_pitch
    diag[5, DIAG.anomaly] = 8               # rates
    diag[5, DIAG.isolated] = 1              # imu isolated by its end
    diag[7:10, DIAG.anomaly] = 4 | 16       # heading + cross_check, until the end
    diag[9, DIAG.isolated] = 3
    diag[2, DIAG.isolated] = 0
    on = _onsets(diag, t)
    assert on == [
        {"t": 0.5, "until": 1.0, "groups": ["position", "roll_pitch"], "isolated": None},
        {"t": 2.5, "until": 2.5, "groups": ["rates"], "isolated": "imu"},
        {"t": 3.5, "until": 4.5, "groups": ["heading", "cross_check"], "isolated": "compass"},
    ]
    d2 = np.zeros((3, DIAG.width))
    d2[0, DIAG.anomaly], d2[0, DIAG.isolated] = 1, 2
    d2[2, DIAG.anomaly], d2[2, DIAG.isolated] = 1, 7  # an unknown sensor code: none
    assert _onsets(d2, np.array([0.0, 1.0, 2.0])) == [
        {"t": 0.0, "until": 0.0, "groups": ["position"], "isolated": "position"},
        {"t": 2.0, "until": 2.0, "groups": ["position"], "isolated": None}]
    d2[2, DIAG.isolated] = -1
    assert _onsets(d2, np.array([0.0, 1.0, 2.0]))[1]["isolated"] is None
    d2[2, DIAG.isolated] = 4  # the last code: a failing motor
    assert _onsets(d2, np.array([0.0, 1.0, 2.0]))[1]["isolated"] == "actuator"
    d2[2, DIAG.isolated] = 5  # one past the last sensor code
    assert _onsets(d2, np.array([0.0, 1.0, 2.0]))[1]["isolated"] is None
    assert _onsets(np.zeros((4, DIAG.width)), np.arange(4.0)) == []


def test_held_out_and_attack_verdict():
    ons = [{"t": x, "groups": [g], "isolated": None} for x, g in ((1.0, "a"), (2.0, "b"), (3.0, "c"), (4.0, "d"))]
    assert [o["t"] for o in _held_out(ons, 2.0, 4.0)] == [2.0, 3.0]
    assert _held_out(ons, 4.5, 9.0) == []
    v = _attack_verdict(ons, ["gyro-zero:start=2"], 2.0, 3.5, ("imu", 2.25))
    assert v == {"specs": ["gyro-zero:start=2"], "start": 2.0, "window_end": 3.5, "detected_at": 2.0,
                 "delay_s": 0.0, "groups": ["b"], "isolated": "imu", "isolation_delay_s": 0.25}
    v = _attack_verdict(ons, ("x",), 2.5, 3.5, (None, None))
    assert (v["detected_at"], v["delay_s"], v["groups"], v["specs"]) == (3.0, 0.5, ["c"], ["x"])
    assert v["isolated"] is None and v["isolation_delay_s"] is None
    # An isolation before the onset has a negative delay (a false isolation had latched).
    assert _attack_verdict(ons, ["x"], 3.0, 4.0, ("position", 1.5))["isolation_delay_s"] == -1.5
    # A detection at the end of the clean stretch or later is the log's own, not the attack's.
    v = _attack_verdict(ons, ["x"], 3.5, 4.0, (None, None))
    assert v["detected_at"] is None and v["delay_s"] is None and v["groups"] is None
    # Onset after the clean stretch: the window is empty.
    v = _attack_verdict(ons, ["x"], 3.0, 2.0, (None, None))
    assert v["window_end"] == 3.0 and v["detected_at"] is None


def test_gps_faults_are_isolated_as_the_position_never_the_imu():
    """The real position fault shapes (issue 16): a 5 m jump and a GPS glitch (jump +
    multipath wander + noise burst) are the position sensor's, under the default guard."""
    specs = ["position-jump:axis=x,value=5,start=5", "gps-glitch:axis=y,value=3,wander=1,noise=0.5,start=5"]
    res = fly(GuardConfig.preset("default", PAPER), attacks=specs)
    for i in range(len(specs)):
        s = res.summary(i)
        # measured 7 ms for both
        assert s["isolated"] == "position" and 0.0 <= s["isolation_time"] - ONSET <= 0.02, s
