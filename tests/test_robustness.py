"""Hardening: the guard on arbitrary inputs (hypothesis), through the batch replay API."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from imuguard import _core
from imuguard.guard import DetectorConfig, GuardConfig, make_guard
from imuguard.vehicles import load_preset

PRESET = load_preset("paper")
DET = DetectorConfig.from_preset(PRESET)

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
    fr = np.zeros((n, _core.FRAME_COLUMNS))
    t = (np.arange(n) + 1) * 1e-3
    fr[:, 0] = t
    fr[:, 6] = -9.80665
    fr[:, 13] = -1.0
    fr[:, 14] = t - 0.025
    fr[:, 15:19] = PRESET.model_params().hover_command()
    fr[:, 19] = 1 | 2 | 4 * (np.arange(n) % 2 == 0) | 8 * (np.arange(n) % 10 == 0) | 16 * (np.arange(n) % 20 == 0)
    return fr


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(20, 400),
    cells=st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 19), floats), max_size=200),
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
        fr[row % n, col] = v if col != 19 else (abs(v) % 64 if np.isfinite(v) else v)
    diag, fb = guard(kind, mode, fdi, recover).run(fr)
    assert np.isfinite(fb).all(), fb[~np.isfinite(fb).all(axis=1)][:3]
    assert np.isfinite(diag).all()
    # Fault bits: a fresh channel holding a non-finite value is flagged (gyro 1, accel 2,
    # attitude 4, heading 8, position 16).
    bits = np.where(np.isfinite(fr[:, 19]) & (fr[:, 19] >= 0) & (fr[:, 19] <= 255), fr[:, 19], 0).astype(int)
    for bit, cols in ((1, [1, 2, 3]), (2, [4, 5, 6]), (4, [7, 8, 9]), (8, [10]), (16, [11, 12, 13])):
        bad = (bits & bit != 0) & ~np.isfinite(fr[:, cols].astype(np.float32)).all(axis=1)
        assert ((diag[bad, 4].astype(int) & bit) != 0).all()


@settings(max_examples=30, deadline=None)
@given(gap=st.integers(1, 5_000_000), stale=st.integers(10, 3000))
def test_long_gaps_and_stale_channels(gap, stale):
    """A sensor gap of up to 5000 s (times jump) and ticks where every channel is stale:
    finite outputs, and the guard keeps working afterwards: no anomaly in the clean hover
    around it, back to nominal with fresh channels and the IMU's feedback, and a gyro attack
    after it is still detected (measured: 2 ticks) and isolated on the IMU."""
    fr = hover(5500)
    fr[1500:, 0] += gap * 1e-3
    fr[1500:, 14] += gap * 1e-3
    fr[1000:1000 + stale, 19] = 0  # stale until row 4000 at most
    diag, fb = guard(warmup=200).run(fr)
    assert np.isfinite(fb).all() and np.isfinite(diag).all()
    assert not diag[:, 2].any() and not diag[:, 1].any()  # no anomaly, nothing isolated
    tail = diag[4500:]
    assert (tail[:, 0] == 1).all() and not tail[:, 14].any() and not tail[:, 13].any()  # nominal, fresh, imu
    fr[5000:, 2] += 0.5  # q gyro bias from row 5000
    diag, fb = guard(warmup=200).run(fr)
    assert np.isfinite(fb).all()
    first = int(np.flatnonzero(diag[:, 2])[0])
    assert 5000 <= first <= 5010, first
    assert (diag[-1, 1] == 1) and not diag[:5000, 1].any()  # the IMU, and only after the attack


def test_saturated_and_non_finite_motor_commands():
    fr = hover(2000)
    fr[500:700, 15:19] = 1.0  # saturated
    fr[700:710, 15] = np.nan
    fr[710:720, 16] = np.inf
    fr[720:730, 17] = -1e30
    diag, fb = guard(warmup=100).run(fr)
    assert np.isfinite(fb).all() and np.isfinite(diag).all()


@pytest.mark.parametrize("bit,cols,limit_ms", [(1, [1, 2, 3], 50), (2, [4, 5, 6], 50), (4, [7, 8, 9], 250),
                                               (8, [10], 500), (16, [11, 12, 13], 500)])
def test_a_sensor_that_stops_is_reported_stale(bit, cols, limit_ms):
    """A channel without a good sample (stopped, or only non-finite values) for longer than
    its timeout is reported in the stale column; it clears with the next good sample."""
    fr = hover(4000)
    fr[1000:2000, 19] = fr[1000:2000, 19].astype(int) & ~bit          # stopped for 1 s
    fr[2500:3500, cols] = np.nan                                       # non-finite for 1 s
    diag, fb = guard(warmup=100).run(fr)
    stale = (diag[:, 14].astype(int) & bit) != 0
    for a, b in ((1000, 2000), (2500, 3500)):
        on = np.flatnonzero(stale[a - 30:b + 30]) + a - 30
        assert on.size, "never reported"
        # From the last good sample before the stop, the timeout (ms at 1 kHz), then until
        # the first good sample after it (the slowest channel comes every 20 ticks).
        # (One channel is checked per tick, in turn: up to 4 ticks late.)
        assert 0 <= on[0] - a <= limit_ms + 5 and b - 1 <= on[-1] <= b + 25
    assert not stale[:1000].any() and not stale[2100:2500].any()
    # Only that channel.
    assert ((diag[:, 14].astype(int) & ~bit) == 0).all()
    assert np.isfinite(fb).all()
