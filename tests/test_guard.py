"""The guard in the simulator's loop: the acceptance cases (README), the paper's claims as they
hold (or do not) in this implementation, and the guard's configuration contract.

Vehicle `paper`, default noise and delay, hover; attacks at 5 s. Thresholds: the preset's
calibrated [detector] table (imuguard calibrate paper --write)."""

from dataclasses import replace

import numpy as np
import pytest

from imuguard.guard import DIAG_COLUMNS, INS_SETTLE_S, DetectorConfig, GuardConfig, make_guard
from imuguard.layout import DIAG
from imuguard.sim import SimConfig, simulate
from imuguard.vehicles import load_preset

PAPER = load_preset("paper")
RESONANCE = "gyro-resonance:amplitude=3,freq=25,accel=5,start=5"
COL = {name: k for k, name in enumerate(DIAG_COLUMNS)}


def default_guard(**kw):
    return GuardConfig.preset("default", PAPER, **kw)


@pytest.fixture(scope="module")
def acceptance():
    """The three acceptance attacks in one batch, 65 s, default guard."""
    attacks = [[RESONANCE], ["gyro-bias:axis=y,value=0.5,start=5"], ["position-bias:axis=x,value=0.5,start=5"]]
    return simulate(SimConfig(duration=65.0, n=3, attacks=attacks, guard=default_guard()))


def test_resonance_isolates_the_imu_within_50_ms_and_recovery_holds_within_10_cm(acceptance):
    s = acceptance.summary(0)
    assert s["isolated"] == "imu"
    # The acceptance bound is 50 ms; measured 3 ms.
    assert 5.0 < s["isolation_time"] <= 5.008
    assert not s["crashed"] and not s["false_alarm"]
    rec = s["recovery"]
    assert rec["active_from"] == s["isolation_time"]
    # The acceptance bound is 10 cm; measured 1.44 cm max, 0.18 cm RMS over the 60 s of recovery
    # (a recovery started from the wrong sample measured 5.0 cm). The roll/pitch estimate:
    # measured 1.53 deg max (0.027 if it were reported in radians: the lower bound).
    assert 0.004 <= rec["position_error_max"] <= 0.03
    assert 0.0005 <= rec["position_error_rms"] <= 0.005
    assert 0.5 <= rec["attitude_error_max_deg"] <= 3.5


def test_gyro_bias_isolates_the_imu_and_position_bias_the_position_sensor(acceptance):
    g, p = acceptance.summary(1), acceptance.summary(2)
    # measured 2 ms and 7 ms after the onset
    assert g["isolated"] == "imu" and 5.0 < g["isolation_time"] <= 5.006 and not g["crashed"]
    assert p["isolated"] == "position" and 5.0 < p["isolation_time"] <= 5.015 and not p["crashed"]
    # The gyro bias recovered: measured 0.63 cm max, 1.46 deg.
    rec = g["recovery"]
    assert 0.002 <= rec["position_error_max"] <= 0.015 and 0.5 <= rec["attitude_error_max_deg"] <= 3.5
    # No recovery for a position isolation: the IMU's feedback stays.
    assert p["recovery"]["active_from"] is None


def test_no_isolation_over_60_s_for_20_seeds():
    r = simulate(SimConfig(duration=60.0, n=20, seed=0, guard=default_guard()))
    assert r.isolated == [None] * 20
    assert not any(r.summary(i)["false_alarm"] for i in range(20))
    assert not r.crashed.any()


def test_without_recovery_the_isolated_imu_leaves_the_vehicle_falling():
    # The paper's fig. recovery_sim_result (a): IMU rejected, nothing in its place.
    r = simulate(SimConfig(duration=12.0, attacks=[RESONANCE], guard=default_guard(recover=False)))
    s = r.summary()
    assert s["isolated"] == "imu" and s["recovery"]["active_from"] is None
    assert s["crashed"] and 5.4 < s["crash_time"] < 6.8  # measured 6.08 s (1.08 s after the onset)
    src = r.log["guard"][:, 0, COL["source"]]
    assert (src[r.t > 5.1] == 2).all()  # held feedback


def test_the_papers_plain_recovery_is_lost_in_this_loop():
    # Recorded, not flattered: 50 Hz attitude delayed by the fit lag + 25 ms, rates by
    # differencing, under the cascade PD tuned for the 400 Hz fusion, diverges (docs/recovery.md).
    r = simulate(SimConfig(duration=10.0, attacks=[RESONANCE], guard=GuardConfig.preset("paper", PAPER)))
    s = r.summary()
    assert s["isolated"] == "imu" and s["crashed"]
    assert 0.2 < s["crash_time"] - s["isolation_time"] < 1.2  # measured 0.61 s


@pytest.fixture(scope="module")
def isolation_pair():
    """The paper's fig. isolation_sim_result: x-position bias against a q-gyro bias chosen to
    give a similar path, unprotected (monitor only), logged every tick."""
    g = replace(GuardConfig.preset("paper", PAPER), fdi=False)
    specs = [["position-bias:axis=x,value=0.5,start=5"], ["gyro-bias:axis=y,value=-0.7,start=5"]]
    return simulate(SimConfig(duration=9.0, n=2, attacks=specs, guard=g, record_every=1)), g


def test_isolation_pair_flies_similar_paths(isolation_pair):
    r, _ = isolation_pair
    x = r.log["p"][:, :, 0]
    at9 = x[-1]
    assert at9[0] == pytest.approx(at9[1], abs=0.1)  # both end near -0.5 m
    assert abs(at9[0]) > 0.4


def test_isolation_pair_residuals_and_chattering_as_they_are(isolation_pair):
    r, g = isolation_pair
    d = r.log["guard"]
    after = (r.t >= 5.0) & (r.t < 9.0)
    mean = d[after].mean(axis=0)  # (N, columns), over the 4 s of the figure
    # The attitude residual is ambiguous, as the paper says: both rise ~50x, within 2x.
    rp = mean[:, COL["ratio_roll_pitch"]]
    assert (rp > 10).all() and max(rp) / min(rp) < 2.0
    # But the position and rate residuals are not: they separate the attacks (the paper's
    # fig. (c) claims the residuals cannot; here they can, and the default detector uses it).
    pos = mean[:, COL["ratio_position"]]
    assert pos[0] > 100 * pos[1]
    rates = d[after].max(axis=0)[:, COL["ratio_rates"]]
    assert rates[1] > 10 * rates[0]
    # And CH_q (eq. 6) does not single out the gyro attack: the position bias chatters at
    # least as much (CH scales with the excitation the manoeuvre gives), so the paper's rule
    # points at the IMU for both (docs/fdi.md).
    ch = np.abs(d[after][:, :, COL["ch_q"]]).max(axis=0)
    band = g.detector.chatter_band[1]
    assert (ch > band).all()
    assert ch[0] >= ch[1]


def test_paper_rule_misisolates_the_position_bias_and_the_default_does_not():
    attacks = [["position-bias:axis=x,value=0.5,start=5"], ["heading-bias:value=0.5,start=5"]]
    paper = simulate(SimConfig(duration=7.0, n=2, attacks=attacks, guard=GuardConfig.preset("paper", PAPER)))
    ours = simulate(SimConfig(duration=7.0, n=2, attacks=attacks, guard=default_guard()))
    assert paper.isolated == ["imu", "imu"]
    assert ours.isolated == ["position", "compass"]


def test_monitor_only_reports_detection_but_never_isolates():
    r = simulate(SimConfig(duration=7.0, attacks=[RESONANCE], guard=default_guard(fdi=False)))
    s = r.summary()
    assert s["isolated"] is None and s["isolation_time"] is None
    assert s["first_detection_time"] is not None and 5.0 < s["first_detection_time"] <= 5.008  # measured 3 ms
    assert s["recovery"]["active_from"] is None


def test_without_a_guard_the_fdi_keys_are_empty():
    s = simulate(SimConfig(duration=1.0)).summary()
    assert s["guard"] is False
    assert s["isolated"] is None and s["first_detection_time"] is None and s["false_alarm"] is False
    assert s["recovery"] == {"active_from": None, "position_error_rms": None, "position_error_max": None,
                             "attitude_error_max_deg": None}


def test_detector_config_validates_and_names_the_argument():
    with pytest.raises(ValueError, match="kind"):
        DetectorConfig(kind="cusum")
    with pytest.raises(ValueError, match="threshold"):
        DetectorConfig(threshold=(1, 2, 3, 4))
    with pytest.raises(ValueError, match="nominal"):
        DetectorConfig(nominal=(1, 1, 1, -1, 1))
    with pytest.raises(TypeError, match="chatter_band"):
        DetectorConfig(chatter_band=3)
    with pytest.raises(ValueError, match="persist"):
        DetectorConfig(persist=0)
    with pytest.raises(ValueError, match="recovery_mode"):
        GuardConfig(recovery_mode="magic")
    with pytest.raises(TypeError, match="detector"):
        GuardConfig(detector={"kind": "paper"})
    with pytest.raises(ValueError, match="guard preset"):
        GuardConfig.preset("fancy", PAPER)
    bare = replace(PAPER, detector={})
    with pytest.raises(ValueError, match="calibrat"):
        DetectorConfig.from_preset(bare)


#: The INS step test's steady-state gain and innovation variance for the paper preset's fixes
#: (0.5 mm at 50 Hz; accelerometer 0.005 m/s^2/sqrt(Hz), 0.005 and 0.01 on the error and its
#: rate), as the core's own tests compute them (ins.rs), and a threshold.
INS = dict(ins_gain=(0.2454962, 1.7246579, -3.1596522, -2.4568334), ins_innovation_var=3.3134359e-07,
           ins_fix_dt=0.02, ins_threshold=(40.0, 40.0))


def test_ins_settings_are_validated_by_name():
    # A bad fix interval with the test on (and off) is refused, naming the field.
    for bad in (0.0, -0.02, 1.5, float("nan")):
        with pytest.raises(ValueError, match="ins_fix_dt"):
            GuardConfig(detector=DetectorConfig(**{**INS, "ins_fix_dt": bad}))
    with pytest.raises(ValueError, match="ins_fix_dt"):
        default_guard(detector=replace(DetectorConfig.from_preset(PAPER), ins_threshold=(30.0, 30.0), ins_fix_dt=2.0))
    with pytest.raises(ValueError, match="ins_gain"):
        DetectorConfig(**{**INS, "ins_gain": (0.1, float("inf"), 0.0, 0.0)})
    with pytest.raises(ValueError, match="ins_gain"):
        DetectorConfig(ins_gain=(0.1, 0.2))
    with pytest.raises(ValueError, match="ins_innovation_var"):
        DetectorConfig(ins_innovation_var=0.0)
    with pytest.raises(ValueError, match="ins_threshold"):
        DetectorConfig(ins_threshold=(40.0, -1.0))
    with pytest.raises(ValueError, match="ins_threshold"):
        DetectorConfig(ins_threshold=(40.0,))
    # The core refuses it too, by the same name (the dataclass's check bypassed).
    d = DetectorConfig(**INS)
    object.__setattr__(d, "ins_fix_dt", 1.5)
    with pytest.raises(ValueError, match="ins_fix_dt"):
        make_guard([PAPER.model_params()], GuardConfig(detector=d), 400.0)
    # Off by default; the diagnostics name its two columns.
    assert DetectorConfig().ins_threshold == (1e30, 1e30)
    assert [c for c in DIAG_COLUMNS if c.startswith("ins")] == ["ins_velocity_step", "ins_accel_step"]
    assert DIAG.ins == slice(COL["ins_velocity_step"], COL["ins_accel_step"] + 1)


def test_a_guard_with_the_ins_thresholds_set_reports_its_glrs():
    g = default_guard(detector=replace(DetectorConfig.from_preset(PAPER), **INS))
    # (The preset's 400 Hz fused attitude: a first build aligned and corrected its attitude
    # only on a fused sample fresh at the tick of its filter stage, which 400 Hz never gives
    # at 50 Hz fixes, and it stayed at 0 throughout.)
    r = simulate(SimConfig(vehicle=PAPER, duration=INS_SETTLE_S + 3.0, n=1, guard=g))
    ins = r.log["guard"][:, 0, DIAG.ins]
    assert ins.shape == (len(r.t), 2)
    assert np.isfinite(ins).all() and (ins >= 0.0).all()
    # Silent while it settles (from the first fix), then the two GLRs over their thresholds.
    assert (ins[r.t < INS_SETTLE_S] == 0.0).all()
    late = ins[r.t > INS_SETTLE_S + 0.5]
    assert (late > 0.0).any(axis=0).all(), late.max(axis=0)
    # Off, it does not run: zero throughout.
    no_ins = replace(DetectorConfig.from_preset(PAPER), ins_threshold=(1e30, 1e30))
    off = simulate(SimConfig(duration=INS_SETTLE_S + 1.0, n=1, guard=default_guard(detector=no_ins)))
    assert (off.log["guard"][:, 0, DIAG.ins] == 0.0).all()


def test_every_preset_has_a_calibrated_detector():
    from imuguard.vehicles import VEHICLES

    for name in VEHICLES:
        d = DetectorConfig.from_preset(load_preset(name))
        # Thresholds as ratios to nominal, per group (position, roll/pitch, heading, rates,
        # cross-check): measured 13.0, 19.2, 26.6, 3.12, 13.2 (paper) and 13.0, 22.0, 26.6, 3.12,
        # 13.3 (f450); chatter bands 0.73e-3 .. 2.4e-3 rad/s per tick.
        lo, hi = (6.0, 9.0, 13.0, 1.5, 6.0), (26.0, 45.0, 55.0, 6.5, 27.0)
        assert all(a < t < b for a, t, b in zip(lo, d.threshold, hi)), d.threshold
        assert all(3e-4 < b < 5e-3 for b in d.chatter_band), d.chatter_band


def test_stored_thresholds_are_the_nominal_suite_calibration():
    """The paper preset's [detector] table is what `imuguard calibrate paper` gives now (on
    the nominal campaign suite's cases): a core change that shifts the statistics makes it
    stale, and this fails until the table is regenerated."""
    from imuguard.sim import calibrate_detector

    res = calibrate_detector("paper")
    stored = DetectorConfig.from_preset(load_preset("paper"))
    assert "suite nominal" in res.envelope
    for a, b in zip(res.nominal + res.threshold + res.chatter_band,
                    stored.nominal + stored.threshold + stored.chatter_band):
        assert a == pytest.approx(b, rel=1e-5)
    # The long-window heading test's, calibrated on the seconds after its learning.
    assert res.heading_drift_nominal == pytest.approx(stored.heading_drift_nominal, rel=1e-5)
    assert res.heading_drift_threshold == pytest.approx(stored.heading_drift_threshold, rel=1e-5)


#: The guard's statistics on one fixed nominal flight (paper vehicle, figure-8, seeds 0 and 1,
#: 10 s, the paper preset monitoring so that chattering is computed too), over t > 2 s, as
#: measured 2026-12-15: (mean |value|, max |value|) over both vehicles. The calibration
#: comparison above catches a stale table; this catches a change that shifts the statistics
#: themselves (a window, a scaling, a nominal value).
NOMINAL_STATS = {
    "ratio_position": (0.924, 5.40), "ratio_roll_pitch": (0.866, 2.40), "ratio_heading": (0.986, 7.24),
    "ratio_rates": (0.998, 1.97), "ratio_cross_check": (1.239, 3.62),
    "ch_p": (1.81e-5, 1.36e-4), "ch_q": (1.61e-5, 7.54e-5), "ch_r": (2.48e-4, 1.15e-3),
}


def test_statistics_on_a_fixed_nominal_flight():
    g = replace(GuardConfig.preset("paper", PAPER), fdi=False)
    r = simulate(SimConfig(duration=10.0, n=2, seed=0, scenario="figure8", guard=g))
    d = r.log["guard"][r.t > 2.0]
    assert r.first_detection_time == [None, None]
    for name, (mean, peak) in NOMINAL_STATS.items():
        x = np.abs(d[:, :, COL[name]])
        # Deterministic for a seed; 10 % (mean) and 25 % (peak) leave room for another
        # platform's float rounding, not for a statistic off by a factor.
        assert x.mean() == pytest.approx(mean, rel=0.10), (name, x.mean())
        assert x.max() == pytest.approx(peak, rel=0.25), (name, x.max())
