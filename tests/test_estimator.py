"""The SVSF from Python: convergence, bounded error, chattering on the perturbed axis,
calibration, batch/step parity."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import imuguard
from conftest import fly
from imuguard import MASK, Svsf, SvsfConfig, table1_masks
from imuguard.layout import STATE

Q = STATE.rates.start + 1  # the pitch rate q

NOISE = np.array([5e-4] * 3 + [0.0] * 3 + [2e-3] * 3 + [2e-3] * 3)


def measure(xs, rng, noise=NOISE, uniform=True):
    if uniform:
        return xs + noise * rng.uniform(-1, 1, xs.shape)
    return xs + noise * rng.normal(0, 1, xs.shape)


@settings(max_examples=25, deadline=None)
@given(
    offset=st.lists(st.floats(-0.5, 0.5), min_size=12, max_size=12),
    gamma=st.floats(0.0, 0.9),
)
def test_perfect_model_noiseless_converges_within_the_svsf_bound(quad, offset, gamma):
    xs, u = fly(quad, 400)
    f = Svsf(quad, SvsfConfig(gamma=(gamma,) * 12, boundary=(0.0,) * 12))
    x0 = xs[0] + np.array(offset)
    x0[STATE.velocity] = xs[0, STATE.velocity]  # velocity is not measured: start it right
    f.reset(x0)
    fresh = MASK["all"] & ~MASK["velocity"]
    out = f.run(u[1:], xs[1:], np.full(399, fresh, dtype=np.uint16))
    # a-posteriori error e_{k|k} = z_k - x_{k|k}; the stability argument gives
    # |e_{k|k}| <= gamma |e_{k-1|k-1}| (equality in exact arithmetic for the sign form).
    e = xs[1:] - out["x_post"]
    idx = np.r_[STATE.position, STATE.attitude, STATE.rates]  # the measured states
    e0 = np.abs(np.array(offset))[idx]
    for k in range(1, 20):
        bound = gamma**k * e0 + 1e-5 * (1 + np.abs(xs[k, idx]))
        assert np.all(np.abs(e[k - 1, idx]) <= bound + 1e-6), (k, e[k - 1, idx], bound)
    assert np.max(np.abs(e[-1])) < 1e-3


def test_bounded_noise_bounded_error(quad):
    xs, u = fly(quad, 10_000)
    rng = np.random.default_rng(2)
    out = Svsf(quad).run(u, measure(xs, rng), table1_masks(len(u)))
    err = np.abs(out["x_post"] - xs)[1000:]
    assert np.all(np.isfinite(err))
    worst = err.max(axis=0)
    bound = np.array([3e-3] * 3 + [0.08] * 3 + [0.02, 0.02, 0.03] + [0.03] * 3)
    assert np.all(worst < bound), dict(zip(imuguard.STATE_NAMES, worst))


def ch_rms(truth, nominal, seed=3):
    xs, u = fly(truth, 8000)
    out = Svsf(nominal, SvsfConfig.paper()).run(
        u, measure(xs, np.random.default_rng(seed)), table1_masks(len(u))
    )
    return np.sqrt(np.mean(out["ch"][2000:] ** 2, axis=0)), out


@pytest.mark.parametrize("axis,field", [(0, "jx"), (1, "jy")])
def test_perturbed_inertia_raises_the_matching_chattering(quad, axis, field):
    base, _ = ch_rms(quad, quad)
    truth = quad.replace(**{field: getattr(quad, field) * 1.3})
    ch, out = ch_rms(truth, quad)
    own = 1 + axis  # CH order: zdot, p, q, r
    others = [c for c in (1, 2, 3) if c != own]
    assert ch[own] > 5 * base[own]
    assert all(ch[own] > 3 * ch[c] for c in others), ch
    # Smaller torque-to-inertia ratio: negative deviation of C_L/J on that axis.
    dev = out["param_deviation"][-1]
    assert dev[4 + axis] < 0


def test_step_and_run_agree(quad):
    xs, u = fly(quad, 300)
    z = measure(xs, np.random.default_rng(4))
    m = table1_masks(300)
    a = Svsf(quad)
    b = Svsf(quad)
    out = a.run(u, z, m)
    for k in range(300):
        b.step(u[k], z[k], int(m[k]))
    np.testing.assert_array_equal(out["x_post"][-1], b.x_post)
    np.testing.assert_array_equal(out["ch"][-1], b.ch)
    np.testing.assert_array_equal(out["residual"][-1], b.residual)


def test_bool_fresh_matrix_equals_masks(quad):
    xs, u = fly(quad, 200)
    m = table1_masks(200)
    bools = (m[:, None] >> np.arange(12)) & 1 == 1
    a = Svsf(quad).run(u, xs, m)
    b = Svsf(quad).run(u, xs, bools)
    np.testing.assert_array_equal(a["x_post"], b["x_post"])


def test_residual_rises_under_a_gyro_resonance(quad):
    xs, u = fly(quad, 6000)
    z = measure(xs, np.random.default_rng(5))
    t = np.arange(6000) * 1e-3
    on = t >= 3.0
    z[on, Q] += 3.0 * np.sin(2 * np.pi * 25.0 * t[on])
    out = Svsf(quad).run(u, z, table1_masks(6000))
    r = out["residual"][:, Q]
    assert r[on][100:].mean() > 100 * r[(t > 1.0) & ~on].mean()
    assert np.abs(out["ch"][on, 2]).max() > 10 * np.abs(out["ch"][(t > 1.0) & ~on, 2]).max()


def test_calibration_refines_a_wrong_model(quad):
    truth = quad.replace(thrust_coeff=quad.thrust_coeff * 1.08, jy=quad.jy * 1.1)
    xs, u = fly(truth, 8000)
    z = measure(xs, np.random.default_rng(6))
    cal = imuguard.refine_model(quad, u, z, table1_masks(8000), SvsfConfig.paper())
    assert "thrust" in cal.refined and "pitch" in cal.refined
    assert cal.params.thrust_coeff == pytest.approx(truth.thrust_coeff, rel=0.02)
    assert cal.params.jy == pytest.approx(truth.jy, rel=0.05)
    assert cal.params.mass == quad.mass
    # The refined model explains the flight: chattering on q drops.
    before, _ = ch_rms(truth, quad)
    after, _ = ch_rms(truth, cal.params)
    assert after[2] < 0.5 * before[2]


def test_table1_masks_rates():
    m = table1_masks(1000)
    count = lambda name: int(np.count_nonzero(m & MASK[name]))  # noqa: E731
    assert count("rates") == 1000 and count("roll_pitch") == 400
    assert count("yaw") == 100 and count("position") == 50
    # The same ticks as the core's mask::table1 (floor(k rate / 1000) steps).
    k = np.arange(1000)
    rp = np.r_[True, (k[1:] * 400) // 1000 != ((k[1:] - 1) * 400) // 1000]
    np.testing.assert_array_equal((m & MASK["roll_pitch"]) != 0, rp)


@settings(max_examples=30, deadline=None)
@given(window=st.integers(1, imuguard.estimator.WINDOW_CAPACITY),
       seed=st.integers(0, 2**31 - 1))
def test_residual_is_the_windowed_sum_of_squared_innovations(quad, window, seed):
    """Eq. 5 through the bindings: r_j(k) = sum over the last N ticks of e_prior_j^2 on the
    ticks where state j was corrected."""
    xs, u = fly(quad, 400)
    z = measure(xs[:400], np.random.default_rng(seed))
    m = table1_masks(400)
    out = Svsf(quad, SvsfConfig(residual_window=window)).run(u[:400], z, m)
    bits = ((out["corrected"][:, None] >> np.arange(12)) & 1) == 1
    sq = np.where(bits, out["e_prior"].astype(np.float32).astype(np.float64) ** 2, 0.0)
    c = np.cumsum(sq, axis=0)
    direct = c - np.vstack([np.zeros((window, 12)), c[:-window]])[: len(c)]
    np.testing.assert_allclose(out["residual"], direct, rtol=1e-3, atol=1e-9)
