"""Hardening: the guard on arbitrary inputs (hypothesis), through the batch replay API."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from imuguard.guard import DetectorConfig, GuardConfig, make_guard
from imuguard.layout import DIAG, FRAME, FRESH
from imuguard.vehicles import load_preset

PRESET = load_preset("paper")
DET = DetectorConfig.from_preset(PRESET)
U = FRAME.u_prev.start
Q_GYRO = FRAME.gyro.start + 1


def columns(field):
    """The frame columns of a field, as a list."""
    return list(np.atleast_1d(np.arange(FRAME.width)[field]))


floats = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=32),
    st.sampled_from([0.0, -0.0, 1e-45, -1e-45, 1e38, -1e38, 3.4e38, np.nan, np.inf, -np.inf]),
    st.floats(-10, 10, width=32),
)


def guard(kind="innovation", mode="observer", fdi=True, recover=True, warmup=5):
    d = DetectorConfig(kind=kind, nominal=DET.nominal, threshold=DET.threshold, chatter_band=DET.chatter_band,
                       persist=DET.persist, warmup=warmup)
    g = GuardConfig(detector=d, recovery_mode=mode, fdi=fdi, recover=recover)
    return make_guard([PRESET.model_params()], g, 400.0)


def hover(n):
    """A hovering vehicle's frames at 1 kHz (the fixture the arbitrary values are mixed into)."""
    fr = np.zeros((n, FRAME.width))
    t = (np.arange(n) + 1) * 1e-3
    fr[:, FRAME.t] = t
    fr[:, FRAME.accel] = (0.0, 0.0, -9.80665)
    fr[:, FRAME.position] = (0.0, 0.0, -1.0)
    fr[:, FRAME.position_time] = t - 0.025
    fr[:, FRAME.u_prev] = PRESET.model_params().hover_command()
    k = np.arange(n)
    fr[:, FRAME.fresh] = (FRESH.gyro | FRESH.accel | FRESH.attitude * (k % 2 == 0) | FRESH.heading * (k % 10 == 0)
                          | FRESH.position * (k % 20 == 0))
    return fr


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(20, 400),
    cells=st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, FRAME.width - 1), floats), max_size=200),
    kind=st.sampled_from(["innovation", "paper", "residual-only"]),
    mode=st.sampled_from(["observer", "paper"]),
    fdi=st.booleans(),
    recover=st.booleans(),
)
def test_guard_outputs_stay_finite_on_arbitrary_inputs(n, cells, kind, mode, fdi, recover):
    """Any values in any column (NaN, infinities, subnormals, huge; times repeated,
    backwards or wrapping; any fresh bits): the controller's feedback and every statistic
    stay finite, and a non-finite fresh channel is reported as a fault of that sensor."""
    fr = hover(n)
    for row, col, v in cells:
        fr[row % n, col] = v if col != FRAME.fresh else (abs(v) % 64 if np.isfinite(v) else v)
    diag, fb = guard(kind, mode, fdi, recover).run(fr)
    assert np.isfinite(fb).all(), fb[~np.isfinite(fb).all(axis=1)][:3]
    assert np.isfinite(diag).all()
    # Fault bits: a fresh channel holding a non-finite value is flagged.
    fresh = fr[:, FRAME.fresh]
    bits = np.where(np.isfinite(fresh) & (fresh >= 0) & (fresh <= 255), fresh, 0).astype(int)
    for name in ("gyro", "accel", "attitude", "heading", "position"):
        bit, cols = getattr(FRESH, name), columns(getattr(FRAME, name))
        bad = (bits & bit != 0) & ~np.isfinite(fr[:, cols].astype(np.float32)).all(axis=1)
        assert ((diag[bad, DIAG.faults].astype(int) & bit) != 0).all()


@settings(max_examples=30, deadline=None)
@given(gap=st.integers(1, 5_000_000), stale=st.integers(10, 3000))
def test_long_gaps_and_stale_channels(gap, stale):
    """A sensor gap of up to 5000 s (times jump) and ticks where every channel is stale:
    finite outputs, and the guard keeps working afterwards: no anomaly in the clean hover
    around it, back to nominal with fresh channels and the IMU's feedback, and a gyro attack
    after it is still detected (measured: 2 ticks) and isolated on the IMU."""
    fr = hover(5500)
    fr[1500:, FRAME.t] += gap * 1e-3
    fr[1500:, FRAME.position_time] += gap * 1e-3
    fr[1000:1000 + stale, FRAME.fresh] = 0  # stale until row 4000 at most
    diag, fb = guard(warmup=200).run(fr)
    assert np.isfinite(fb).all() and np.isfinite(diag).all()
    assert not diag[:, DIAG.anomaly].any() and not diag[:, DIAG.isolated].any()  # no anomaly, nothing isolated
    tail = diag[4500:]
    assert (tail[:, DIAG.state] == 1).all() and not tail[:, DIAG.stale].any() and not tail[:, DIAG.source].any()  # nominal, fresh, imu
    fr[5000:, Q_GYRO] += 0.5  # q gyro bias from row 5000
    diag, fb = guard(warmup=200).run(fr)
    assert np.isfinite(fb).all()
    first = int(np.flatnonzero(diag[:, DIAG.anomaly])[0])
    assert 5000 <= first <= 5010, first
    assert (diag[-1, DIAG.isolated] == 1) and not diag[:5000, DIAG.isolated].any()  # the IMU, and only after the attack


def test_saturated_and_non_finite_motor_commands():
    fr = hover(2000)
    fr[500:700, FRAME.u_prev] = 1.0  # saturated
    fr[700:710, U] = np.nan
    fr[710:720, U + 1] = np.inf
    fr[720:730, U + 2] = -1e30
    diag, fb = guard(warmup=100).run(fr)
    assert np.isfinite(fb).all() and np.isfinite(diag).all()


@pytest.mark.parametrize("bit,cols,limit_ms", [(FRESH.gyro, columns(FRAME.gyro), 50),
                                               (FRESH.accel, columns(FRAME.accel), 50),
                                               (FRESH.attitude, columns(FRAME.attitude), 250),
                                               (FRESH.heading, columns(FRAME.heading), 500),
                                               (FRESH.position, columns(FRAME.position), 500)])
def test_a_sensor_that_stops_is_reported_stale(bit, cols, limit_ms):
    """A channel without a good sample (stopped, or only non-finite values) for longer than
    its timeout is reported in the stale column; it clears with the next good sample."""
    fr = hover(4000)
    fr[1000:2000, FRAME.fresh] = fr[1000:2000, FRAME.fresh].astype(int) & ~bit          # stopped for 1 s
    fr[2500:3500, cols] = np.nan                                       # non-finite for 1 s
    diag, fb = guard(warmup=100).run(fr)
    stale = (diag[:, DIAG.stale].astype(int) & bit) != 0
    for a, b in ((1000, 2000), (2500, 3500)):
        on = np.flatnonzero(stale[a - 30:b + 30]) + a - 30
        assert on.size, "never reported"
        # From the last good sample before the stop, the timeout (ms at 1 kHz), then until
        # the first good sample after it (the slowest channel comes every 20 ticks).
        # (One channel is checked per tick, in turn: up to 4 ticks late.)
        assert 0 <= on[0] - a <= limit_ms + 5 and b - 1 <= on[-1] <= b + 25
    assert not stale[:1000].any() and not stale[2100:2500].any()
    # Only that channel.
    assert ((diag[:, DIAG.stale].astype(int) & ~bit) == 0).all()
    assert np.isfinite(fb).all()


def test_a_guard_without_vehicles_refuses_to_run():
    """No panic through the binding: an empty batch is a ValueError naming the problem."""
    g = make_guard([], GuardConfig(detector=DET), 400.0)
    with pytest.raises(ValueError, match="no vehicles"):
        g.run(hover(10))
