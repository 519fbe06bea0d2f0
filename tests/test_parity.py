"""Golden parity: the Rust f32 core against the independent float64 numpy reference."""

import numpy as np
import pytest

import imuguard
import reference_flight as reference
from conftest import fly


@pytest.mark.parametrize("layout", ["x", "+"])
def test_model_matches_reference(quad, layout):
    params = quad.replace(layout=layout, linear_drag=0.01, rotational_drag=2e-5)
    _, u = fly(quad, 500)
    x0 = np.zeros(12)
    x0[2] = -1.0
    x0[6:9] = [0.05, -0.03, 0.4]
    x0[9:12] = [0.2, -0.1, 0.05]
    rust = imuguard.propagate(params, x0, u)
    ref = reference.propagate(params, x0, u)
    # measured max |error| 7.3e-6 (x) and 9.5e-6 (+) over the 500 steps (f32 against float64)
    np.testing.assert_allclose(rust, ref, atol=3e-5, rtol=0)


def test_attitude_matches_float64_reference():
    rng = np.random.default_rng(0)
    n = 20_000
    roll, pitch = rng.uniform(-1.3, 1.3, (2, n))
    yaw = rng.uniform(-np.pi, np.pi, n)
    t = imuguard.euler_to_thrust(roll, pitch, yaw) * rng.uniform(0.1, 30, (n, 1))
    r, p, v = imuguard.attitude_from_thrust(t, yaw)
    assert v.all()
    # f32 core vs float64 truth: a few f32 ulps of an angle.
    assert np.max(np.abs(r - roll)) < 2e-6
    assert np.max(np.abs(p - pitch)) < 2e-6


GOLDEN = __import__("pathlib").Path(__file__).parent / "golden"


def test_attitude_golden_vectors_through_python():
    g = np.loadtxt(GOLDEN / "attitude.csv", delimiter=",", skiprows=1)
    r, p, v = imuguard.attitude_from_thrust(g[:, :3], g[:, 3])
    np.testing.assert_array_equal(v, g[:, 6] == 1)
    np.testing.assert_allclose(r, g[:, 4], atol=2e-6)
    np.testing.assert_allclose(p, g[:, 5], atol=2e-6)


def test_model_golden_vectors_through_python(quad):
    g = np.loadtxt(GOLDEN / "model.csv", delimiter=",", skiprows=1)
    params = quad.replace(linear_drag=0.01, motor_time_constant=0.0)
    for row in g[:20]:
        # propagate starts the rotors at the first command; with no motor lag w == u.
        x1 = imuguard.propagate(params, row[:12], row[12:16][None, :])[0]
        np.testing.assert_allclose(x1, row[16:], atol=2e-6 * (1 + np.abs(row[16:])).max())
