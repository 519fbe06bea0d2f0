"""The guard's diagnostics record (``_core.Guard.diagnostics``, the C ABI's
``imuguard_diagnostics``): the last tick's values, the rule that made the isolation by name,
times in seconds. Synthetic hover frames of the paper vehicle at 1 kHz (fused attitude every
tick, compass 100 Hz, position 50 Hz 20 ms late), its calibrated detector."""

import numpy as np
import pytest

from imuguard.constants import GRAVITY
from imuguard.guard import DIAG_COLUMNS, GROUPS, HEALTH_REASONS, RULES, DetectorConfig, GuardConfig, make_guard
from imuguard.layout import FRAME, FRESH
from imuguard.vehicles import load_preset

PAPER = load_preset("paper")
COL = {name: k for k, name in enumerate(DIAG_COLUMNS)}


def hover_frames(seconds, attack=None):
    n = int(round(seconds * 1000))
    k = np.arange(1, n + 1)
    t = k * 1e-3
    fr = np.zeros((n, FRAME.width))
    fr[:, FRAME.t] = t
    fr[:, FRAME.accel] = [0.0, 0.0, -GRAVITY]
    fr[:, FRAME.position] = [0.0, 0.0, -1.0]
    fr[:, FRAME.position_time] = t - 0.02
    fr[:, FRAME.u_prev.start : FRAME.u_prev.start + 4] = PAPER.model_params().hover_command()
    fresh = FRESH.gyro | FRESH.accel | FRESH.attitude
    fr[:, FRAME.fresh] = fresh + FRESH.heading * (k % 10 == 0) + FRESH.position * (k % 20 == 0)
    if attack is not None:
        attack(t, fr)
    return fr


def guard():
    return make_guard([PAPER.model_params()], GuardConfig(detector=DetectorConfig.from_preset(PAPER)), 1000.0)


def gyro_attack(t, fr):
    fr[t > 1.5, FRAME.gyro.start + 1] = 2.0


def test_the_record_is_the_last_tick_and_names_the_isolating_rule():
    g = guard()
    d = g.diagnostics()
    assert (d["ticks"], d["rule"], d["isolated"], d["state"]) == (0, "none", None, "warmup")
    assert d["isolation_time"] is None and d["correction_age"] is None
    fr = hover_frames(2.5, gyro_attack)
    diag, _ = g.run(fr)
    d = g.diagnostics()
    assert d["ticks"] == len(fr)
    assert d["t"] == pytest.approx(fr[-1, FRAME.t], abs=1e-6)
    assert (d["rule"], d["isolated"], d["state"], d["source"]) == ("rates", "imu", "isolated", "recovery")
    assert d["isolation_time"] == pytest.approx(g.isolation_time()[0], abs=1e-6)
    assert d["detection_time"] == pytest.approx(g.first_detection_time()[0], abs=1e-6)
    # The statistics are the last row's (f32 in the record, f64 in the rows).
    last = diag[-1]
    np.testing.assert_allclose(d["ratio"], [last[COL[f"ratio_{g_}"]] for g_ in GROUPS], rtol=1e-6)
    np.testing.assert_allclose(d["chatter"], [last[COL[f"ch_{a}"]] for a in "pqr"], rtol=1e-6)
    assert d["innovation"].shape == (12,) and np.isfinite(d["innovation"]).all()
    assert d["anomaly"] == int(last[COL["anomaly"]]) and d["faults"] == 0
    # Recovering and corrected: usable, the last correction within 0.5 s.
    assert d["usable"] and d["ready"] and d["health_reason"] == "ready"
    assert 0.0 <= d["correction_age"] < 0.5
    assert d["isolated_motor"] is None and d["motor_efficiency"] == 1.0
    g.reset()
    assert (g.diagnostics()["ticks"], g.diagnostics()["rule"]) == (0, "none")


def test_each_sensors_rule_by_name():
    def position_jump(t, fr):
        fr[t > 1.5, FRAME.position.start] += 0.5

    g = guard()
    g.run(hover_frames(1.6, position_jump))
    d = g.diagnostics()
    assert (d["isolated"], d["rule"]) == ("position", "position")
    assert set(RULES) >= {"rates", "position", "heading", "heading_drift", "attitude_cross", "motor", "ins_step"}
    assert RULES[0] == "none" and HEALTH_REASONS[0] == "ready"


def test_a_vehicle_that_is_not_there_is_a_value_error_naming_it():
    with pytest.raises(ValueError, match="^i: vehicle 3 of a guard of 1 vehicles"):
        guard().diagnostics(3)
