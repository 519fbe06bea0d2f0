"""Roll and pitch from the thrust vector: round trip, degenerate inputs, the position pipeline."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import imuguard
from imuguard import attitude_from_thrust, euler_to_thrust
from imuguard.layout import STATE

ROLL, PITCH, YAW = np.arange(STATE.width)[STATE.attitude]

LIM = np.deg2rad(80.0)
angles = st.floats(-LIM, LIM, allow_nan=False)
yaws = st.floats(-np.pi, np.pi, allow_nan=False)
scale = st.floats(1e-3, 1e3)


@settings(max_examples=1500, deadline=None)
@given(roll=angles, pitch=angles, yaw=yaws, k=scale)
def test_round_trip(roll, pitch, yaw, k):
    # Body thrust direction -z rotated into NED by R = Rz Ry Rx, any magnitude.
    t = k * euler_to_thrust(roll, pitch, yaw)[None, :]
    r, p, v = attitude_from_thrust(t, np.array([yaw]))
    assert v[0]
    assert abs(r[0] - roll) < 1e-4
    assert abs(p[0] - pitch) < 1e-4


def test_hover_and_signs():
    r, p, v = attitude_from_thrust(np.array([[0, 0, -1.0]]), np.array([0.3]))
    assert r[0] == 0 and p[0] == 0 and v[0]
    # Accelerating north (thrust tilted north) needs nose down: negative pitch (FRD, ZYX).
    t = np.array([[2.0, 0.0, -9.80665]])
    r, p, v = attitude_from_thrust(t, np.array([0.0]))
    assert v[0] and p[0] == pytest.approx(-np.arctan2(2.0, 9.80665), abs=1e-5) and abs(r[0]) < 1e-6
    # Accelerating east with yaw 0 needs right wing down: positive roll.
    r, p, v = attitude_from_thrust(np.array([[0.0, 2.0, -9.80665]]), np.array([0.0]))
    assert v[0] and r[0] > 0.1 and abs(p[0]) < 1e-6
    # Same world thrust, vehicle facing east: now it is a pitch (nose down towards east).
    r, p, v = attitude_from_thrust(np.array([[0.0, 2.0, -9.80665]]), np.array([np.pi / 2]))
    assert v[0] and p[0] < -0.1 and abs(r[0]) < 1e-5


@pytest.mark.parametrize(
    "thrust,yaw",
    [
        ([0.0, 0.0, 0.0], 0.0),  # free fall
        ([0.0, 0.0, 1e-9], 0.0),
        ([0.0, 0.0, 1.0], 0.0),  # thrust pointing down: inverted
        ([1.0, 0.0, 0.0], 0.0),  # horizontal
        ([np.nan, 0.0, -1.0], 0.0),
        ([0.0, np.inf, -1.0], 0.0),
        ([0.0, 0.0, -1.0], np.nan),
        ([0.0, 0.0, -1.0], np.inf),
    ],
)
def test_degenerate_inputs_are_invalid_not_nan(thrust, yaw):
    r, p, v = attitude_from_thrust(np.array([thrust]), np.array([yaw]))
    assert not v[0]
    assert r[0] == 0.0 and p[0] == 0.0


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(allow_nan=True, allow_infinity=True, width=32),
            st.floats(allow_nan=True, allow_infinity=True, width=32),
            st.floats(allow_nan=True, allow_infinity=True, width=32),
            st.floats(allow_nan=True, allow_infinity=True, width=32),
        ),
        min_size=1,
        max_size=20,
    )
)
def test_any_input_gives_finite_output(rows):
    a = np.array(rows, dtype=np.float64)
    r, p, v = attitude_from_thrust(a[:, :3], a[:, 3])
    assert np.all(np.isfinite(r)) and np.all(np.isfinite(p))
    # Roll and pitch from a thrust direction both lie in [-pi/2, pi/2] (measured max 1.553 rad on
    # 200 000 random vectors).
    assert np.all(np.abs(r[v]) <= np.pi / 2) and np.all(np.abs(p[v]) <= np.pi / 2)


def test_accel_fit_exact_on_quadratic():
    t = np.arange(40) * 0.02 + 1000.0  # 50 Hz, far from the clock origin
    a = np.array([0.7, -1.2, 0.3])
    p = 0.5 * a * (t[:, None] - 1000.0) ** 2 + np.array([1.0, 2.0, -1.0])
    out = imuguard.accel_from_positions(t, p)
    v = out["valid"]
    assert v[6:].all() and not v[:6].any()  # window of 7 samples
    # measured error 5.5e-5 m/s^2 (f32 arithmetic on times near 1000 s)
    np.testing.assert_allclose(out["accel"][v], np.broadcast_to(a, out["accel"][v].shape), atol=2e-4)
    # The estimate refers to the window's mean time: 3 samples (60 ms) behind the newest.
    np.testing.assert_allclose(out["t_ref"][v], t[v] - 0.06, atol=1e-5)


def test_recovered_attitude_matches_truth_in_a_noisy_flight(quad):
    from conftest import fly

    xs, _ = fly(quad, 6000)
    k = np.arange(0, 6000, 20)  # 50 Hz motion capture
    rng = np.random.default_rng(1)
    pos = xs[k, STATE.position] + rng.normal(0.0, 5e-4, (k.size, 3))
    out = imuguard.recover_attitude(k * 1e-3, pos, xs[k, YAW])
    v = out["valid"]
    assert v.mean() > 0.95
    # Compare with the truth at the time the estimate refers to.
    kr = np.round(out["t_ref"][v] / 1e-3).astype(int)
    err_r = out["roll"][v] - xs[kr, ROLL]
    err_p = out["pitch"][v] - xs[kr, PITCH]
    rms = np.sqrt(np.mean(err_r**2 + err_p**2) / 2)
    assert rms < np.deg2rad(2.0), np.rad2deg(rms)


@settings(max_examples=200, deadline=None)
@given(
    a=st.lists(st.floats(-20, 20), min_size=3, max_size=3),
    v=st.lists(st.floats(-5, 5), min_size=3, max_size=3),
    t0=st.floats(0, 4000),
    jitter=st.floats(0.0, 0.4),
    seed=st.integers(0, 2**31 - 1),
)
def test_accel_fit_exact_for_any_quadratic_and_sampling(a, v, t0, jitter, seed):
    """Any constant acceleration is recovered from 50 Hz samples with jittered timestamps,
    whatever the clock origin (the core works in wrapping microseconds)."""
    rng = np.random.default_rng(seed)
    h = 0.02 * (1 + jitter * rng.uniform(-1, 1, 30))
    t = t0 + np.cumsum(h)
    t = np.round(t * 1e6) / 1e6  # the core's clock resolution
    tau = (t - t[0])[:, None]
    p = np.array([0.5, -1.0, -1.0]) + np.array(v) * tau + 0.5 * np.array(a) * tau**2
    out = imuguard.accel_from_positions(t, p)
    ok = out["valid"]
    assert ok[6:].all()
    scale = 1 + np.abs(np.array(a)).max() + np.abs(np.array(v)).max()
    # measured worst 1.8e-5 x scale over 300 random cases (the old 5e-3 was ~275x that)
    np.testing.assert_allclose(out["accel"][ok], np.broadcast_to(a, out["accel"][ok].shape), atol=1e-4 * scale)
