"""The guard at the autopilots' loop rates (250 Hz to 1 kHz): the settings follow the rate,
the calibration at the rate is the one read, and the closed loop at 400 and 250 Hz isolates
the paper's acceptance attack and flies on the recovery (scripts/loop_rate_eval.py has the
whole table and the nominal flights)."""

import math

import pytest

from imuguard.guard import COUNT_FIELDS, DetectorConfig, GuardConfig, rate_table
from imuguard.sim import SimConfig, simulate
from imuguard.sim.runner import loop_dt
from imuguard.vehicles import load_preset

RESONANCE = "gyro-resonance:amplitude=3,freq=25,accel=5,start=2"


def test_the_counts_are_the_same_times_at_every_rate():
    d = DetectorConfig(persist=3, release=200, confirm=50, imu_confirm=0, actuator_window=20, warmup=1000,
                       cross_persist=700, cross_impulse=480)
    assert d.at_rate(1000) is d
    q = d.at_rate(400)
    assert (q.persist, q.release, q.confirm, q.imu_confirm, q.actuator_window, q.warmup, q.cross_persist,
            q.cross_impulse) == (1, 80, 20, 0, 8, 400, 280, 192)
    q = d.at_rate(250)
    # (3 ms is under one 4 ms tick: one tick; 0, off, stays off.)
    assert (q.persist, q.release, q.warmup, q.imu_confirm, q.cross_persist) == (1, 50, 250, 0, 175)
    assert set(COUNT_FIELDS) <= set(DetectorConfig.__dataclass_fields__)


def test_the_guard_at_a_rate_ticks_at_it_with_a_20_ms_window():
    v = load_preset("paper")
    for rate, window in ((1000, 20), (400, 8), (250, 5)):
        g = GuardConfig.preset("default", v, rate)
        assert math.isclose(g.svsf.dt, 1 / rate) and g.svsf.residual_window == window
        # The thresholds are the calibration at that rate, not the 1 kHz table's.
        assert g.detector.threshold == DetectorConfig.from_preset(v, "innovation", rate).threshold
    assert GuardConfig.preset("default", v, 400).detector.threshold != GuardConfig.preset("default", v).detector.threshold
    assert rate_table(1000) is None and rate_table(400) == "loop_400hz"


def test_a_rate_without_a_calibration_says_how_to_make_one():
    with pytest.raises(ValueError, match=r"no \[detector.loop_500hz\] table.*imuguard calibrate paper --loop-rate 500"):
        GuardConfig.preset("default", load_preset("paper"), 500)


def test_the_loop_rate_is_checked():
    for bad in (100, 2000):
        with pytest.raises(ValueError, match="loop_rate must be 250 to 1000 Hz"):
            loop_dt(bad)
    with pytest.raises(TypeError, match="loop_rate"):
        loop_dt("400")
    # A guard built for another tick is refused, naming the fix.
    with pytest.raises(ValueError, match=r"guard.svsf.dt .* loop_rate=400"):
        simulate(SimConfig(duration=0.1, loop_rate=400, guard=GuardConfig.preset("default", load_preset("paper"))))


def test_every_preset_is_calibrated_at_400_and_250_hz():
    for name in ("paper", "f450", "hexa"):
        v = load_preset(name)
        for rate in (400, 250):
            d = DetectorConfig.from_preset(v, "innovation", rate)
            assert d.threshold != DetectorConfig.from_preset(v, "innovation").threshold, (name, rate)


@pytest.mark.parametrize("vehicle,rate", [("paper", 400.0), ("paper", 250.0), ("hexa", 400.0), ("f450", 250.0)])
def test_at_400_and_250_hz_the_acceptance_attack_is_isolated_and_the_recovery_flies(vehicle, rate):
    v = load_preset(vehicle)
    g = GuardConfig.preset("default", v, rate)
    res = simulate(SimConfig(vehicle=v, duration=8.0, n=2, seed=3, loop_rate=rate, guard=g,
                             attacks=[[RESONANCE], []]))
    s = res.summary(0)
    # Measured: 2.5 ms (400 Hz) and 4 ms (250 Hz), one tick; 1.1 to 1.3 cm (every preset).
    assert s["isolated"] == "imu" and s["isolation_time"] - 2.0 <= 3.5 / rate and not s["crashed"], s
    assert s["recovery"]["position_error_max"] <= 0.04, s["recovery"]
    n = res.summary(1)
    assert n["isolated"] is None and n["first_detection_time"] is None and not n["crashed"], n
    # The log's times are the loop's.
    assert math.isclose(res.t[1] - res.t[0], res.config.record_every / rate)


def test_the_reference_integrations_header_is_the_export_at_400_hz():
    """examples/c/px4_module/imuguard_paper_400hz.h is what `imuguard export-c paper
    --loop-rate 400` writes now (regenerate it after a recalibration)."""
    from pathlib import Path

    from imuguard.c_export import c_header

    path = Path(__file__).resolve().parents[1] / "examples" / "c" / "px4_module" / "imuguard_paper_400hz.h"
    if not path.is_file():
        pytest.skip("not a source checkout")
    assert path.read_text() == c_header(load_preset("paper"), "default", 400.0), (
        "stale: imuguard export-c paper --loop-rate 400 --out examples/c/px4_module/imuguard_paper_400hz.h --force")
