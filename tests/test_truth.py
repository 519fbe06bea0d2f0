"""The simulator's truth dynamics (Rust quadsim) through the binding: hover, the reference
model, the ground, batching."""

from types import SimpleNamespace

import numpy as np
import pytest

from imuguard import _core
from reference_flight import propagate as ref_propagate
from imuguard.layout import TRUTH

Z = TRUTH.p.start + 2  # the truth's down position (NED)

VEHICLE = dict(mass=0.125, jx=7.7e-5, jy=7.7e-5, jz=1.3e-4, arm_length=0.05, thrust_coeff=0.6,
             drag_torque_coeff=0.006, motor_time_constant=0.02, linear_drag=0.0,
             rotational_drag=0.0, gravity=9.80665, layout="x")


def fleet(n=1, **kw):
    return _core.Fleet([SimpleNamespace(**{**VEHICLE, **kw}) for _ in range(n)])


def quat(r, p, y):
    sr, cr, sp, cp, sy, cy = np.sin(r / 2), np.cos(r / 2), np.sin(p / 2), np.cos(p / 2), np.sin(y / 2), np.cos(y / 2)
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])


def euler(q):
    w, x, y, z = q
    return np.array([np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
                     np.arcsin(np.clip(2 * (w * y - z * x), -1, 1)),
                     np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))])


def buffers(n):
    return np.zeros((n, 3)), np.zeros(n, bool), np.zeros(n)


def test_matches_the_float64_euler_reference():
    """Quaternion RK4 truth vs the independent Euler-angle reference integrated finely."""
    from imuguard import VehicleParams

    f = fleet()
    h = f.hover_commands()[0]
    x = np.zeros((1, TRUTH.width))
    x[0, Z] = -1.0
    x[0, TRUTH.q] = quat(0.05, -0.04, 0.3)
    x[0, TRUTH.omega] = [0.2, -0.1, 0.05]
    x[0, TRUTH.rotors] = h
    sf, g, imp = buffers(1)
    dt = 1e-4
    n = 3000
    t = np.arange(n) * dt
    u = np.stack([h + 0.02 * np.sin(9 * t), h - 0.01 + 0 * t, h + 0.01 * np.cos(5 * t), h + 0 * t], 1)
    for k in range(n):
        f.step(x, u[k:k + 1], np.zeros((1, 3)), dt, sf, g, imp)
    x0 = np.r_[0, 0, -1.0, 0, 0, 0, 0.05, -0.04, 0.3, 0.2, -0.1, 0.05]
    p = VehicleParams.example_125g()
    # The reference is first order (forward Euler): run it 10x finer so that its own
    # discretisation error (O(dt)) stays well below the tolerance. It starts its rotors at the
    # first command (hover), as the truth did.
    # (One leading hover row sets its rotor states; it lasts 1e-5 s.)
    fine = np.vstack([np.full((1, 4), h), np.repeat(u, 10, axis=0)])
    ref = ref_propagate(p, x0, fine, dt / 10)[-1]
    e = euler(x[0, TRUTH.q])
    got = np.r_[x[0, TRUTH.p.start:TRUTH.v.stop], e, x[0, TRUTH.omega]]
    np.testing.assert_allclose(got, ref, atol=1e-4)


def test_hover_and_batch_independence():
    n = 300  # enough to use the threaded path
    f = fleet(n)
    x = np.zeros((n, TRUTH.width))
    x[:, Z] = -1.0
    x[:, TRUTH.q] = (1.0, 0.0, 0.0, 0.0)
    x[:, TRUTH.rotors] = f.hover_commands()[0]
    u = np.full((n, 4), f.hover_commands()[0])
    u[7] += 0.05  # one vehicle climbs
    sf, g, imp = buffers(n)
    for _ in range(500):
        f.step(x, u, np.zeros((n, 3)), 1e-3, sf, g, imp)
    others = np.delete(np.arange(n), 7)
    np.testing.assert_allclose(x[others, Z], -1.0, atol=1e-9)
    assert x[7, Z] < -1.05
    np.testing.assert_allclose(sf[others, 2], -9.80665, atol=1e-9)


def test_ground_and_impact():
    f = fleet()
    x = np.zeros((1, TRUTH.width))
    x[0, Z] = -1.0
    x[0, TRUTH.q] = (1.0, 0.0, 0.0, 0.0)
    sf, g, imp = buffers(1)
    hit = None
    for k in range(1000):
        f.step(x, np.zeros((1, 4)), np.zeros((1, 3)), 1e-3, sf, g, imp)
        if g[0] and hit is None:
            hit = imp[0]
    assert hit == pytest.approx(np.sqrt(2 * 9.80665 * 1.0), rel=0.05)
    assert x[0, Z] == 0.0


def test_bad_input():
    with pytest.raises(ValueError, match="mass"):
        fleet(mass=-1.0)
    f = fleet(2)
    x = np.zeros((2, TRUTH.width))
    sf, g, imp = buffers(2)
    with pytest.raises(ValueError, match="u"):
        f.step(x, np.zeros((3, 4)), np.zeros((2, 3)), 1e-3, sf, g, imp)
    with pytest.raises(ValueError, match="dt"):
        f.step(x, np.zeros((2, 4)), np.zeros((2, 3)), 0.0, sf, g, imp)
