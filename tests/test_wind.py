"""The wind models (imuguard.sim.wind): the spec grammar, and the statistics each model must
have: variance sigma^2 from the first tick, the Dryden correlation times, the mean wind."""

import math

import numpy as np
import pytest

from imuguard.sim import SimConfig, simulate
from imuguard.sim.wind import Wind, dryden_scales, parse_wind


def samples(spec, n=2000, seconds=20, every=1000, seed=0):
    w = Wind(parse_wind(spec), n, 1e-3, np.random.default_rng(seed))
    out = []
    for k in range(seconds * 1000):
        v = w.step()
        if k % every == 0:
            out.append(v.copy())
    return np.array(out)  # (samples, n, 3), one per `every` ticks


def lag_correlation(x, lag):
    return float(np.mean([np.corrcoef(x[i], x[i + lag])[0, 1] for i in range(len(x) - lag)]))


def test_the_spec_grammar():
    assert parse_wind("steady:x=1,z=-0.5").mean.tolist() == [1.0, 0.0, -0.5]
    assert parse_wind("dryden:sigma=0.3").params == {"sigma": 0.3, "altitude": 2.0, "airspeed": 1.0,
                                                      "x": 0.0, "y": 0.0, "z": 0.0}
    assert parse_wind("none").kind == "none"
    for bad, words in (("tornado", "unknown wind kind"), ("dryden", "missing key 'sigma'"),
                       ("gust:sigma=1,speed=2", "unknown key 'speed'"), ("steady:x", "key=value"),
                       ("dryden:sigma=-1", "must be > 0"), ("dryden:sigma=0.3,altitude=0", "must be > 0"),
                       ("steady:x=nan", "finite")):
        with pytest.raises(ValueError, match=words):
            parse_wind(bad)


def test_low_altitude_dryden_length_scales():
    # MIL-F-8785C, h in ft: L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2.
    lu, lv, lw = dryden_scales(2.0)
    h = 2.0 * 3.281
    assert lw == pytest.approx(2.0, rel=1e-3)
    assert lu == lv == pytest.approx(h / (0.177 + 0.000823 * h) ** 1.2 / 3.281)
    assert 15.0 < lu < 16.0


def test_dryden_has_its_intensity_and_correlation_times():
    """sigma on every axis from the first tick (stationary start). The autocorrelation at a
    lag of T = L / V: e^-1 for the longitudinal spectrum, e^-1 / 2 for the lateral and
    vertical ones (R(tau) = sigma^2 e^(-tau/T) (1 - tau / (2 T)))."""
    x = samples("dryden:sigma=0.3,x=1.0")
    std = x.std(axis=1)  # across 2000 vehicles, at each sample time
    np.testing.assert_allclose(std, 0.3, rtol=0.08)  # measured within 3 %
    np.testing.assert_allclose(x.mean(axis=(0, 1)), [1.0, 0.0, 0.0], atol=0.03)
    lu, lv, lw = dryden_scales(2.0)
    assert lag_correlation(x[:, :, 0], round(lu)) == pytest.approx(math.exp(-1), abs=0.05)  # measured 0.370
    assert lag_correlation(x[:, :, 1], round(lv)) == pytest.approx(math.exp(-1) / 2, abs=0.05)  # 0.195
    assert lag_correlation(x[:, :, 2], round(lw)) == pytest.approx(math.exp(-1) / 2, abs=0.05)  # 0.186


def test_gusts_are_gauss_markov_with_their_time_constant():
    x = samples("gust:sigma=0.5,tau=2", seconds=10)
    np.testing.assert_allclose(x.std(axis=1), 0.5, rtol=0.08)
    assert lag_correlation(x[:, :, 0], 2) == pytest.approx(math.exp(-1), abs=0.05)


def test_steady_and_none_are_constant():
    x = samples("steady:x=2,y=-1", n=3, seconds=1, every=100)
    assert (x == np.array([2.0, -1.0, 0.0])).all()
    assert (samples("none", n=2, seconds=1, every=100) == 0).all()


def test_the_simulator_flies_the_wind_model():
    """A steady 3 m/s north wind pushes the hovering vehicle and the controller leans into it;
    the wind model replaces, and cannot be combined with, the old wind fields."""
    calm = simulate(SimConfig(duration=4.0))
    windy = simulate(SimConfig(duration=4.0, wind_model="steady:x=3"))
    assert windy.position_error_max[0] > 2 * calm.position_error_max[0]
    with pytest.raises(ValueError, match="wind_model replaces"):
        simulate(SimConfig(duration=1.0, wind_model="steady:x=3", gust_sigma=0.5))


def test_calibration_flies_the_winds_it_is_given():
    """``calibrate_detector(winds=...)``: calm air as a spec is the calm run of the gust levels
    (the same flights, the same table), a wind changes what the detector sees, and a bad spec
    is an error before anything flies."""
    from imuguard.sim import calibrate_detector

    kw = dict(n=2, duration=2.5, scenarios=("hover",), warmup=500)
    calm = calibrate_detector("paper", gusts=(0.0,), **kw)
    spec = calibrate_detector("paper", winds=("none",), **kw)
    assert spec.nominal == calm.nominal and spec.threshold == calm.threshold
    # 2.5 s flights end before the heading test has learned: it is left off, and says why.
    assert calm.heading_drift_threshold == 1e30 and calm.evidence["heading_drift"]["samples"] == 0
    windy = calibrate_detector("paper", winds=("dryden:sigma=1",), **kw)
    # The wind's drag tilts the vehicle off what the model predicts: the roll/pitch and the
    # cross-check innovations grow (measured 3.5x and 2.9x; the position's barely, 1.02x).
    assert windy.nominal[1] > 2 * calm.nominal[1] and windy.nominal[4] > 1.5 * calm.nominal[4]
    assert "winds dryden:sigma=1" in windy.envelope
    with pytest.raises(ValueError, match="unknown wind kind"):
        calibrate_detector("paper", winds=("tornado",), **kw)
    with pytest.raises(ValueError, match="at least one wind"):
        calibrate_detector("paper", winds=(), **kw)


def test_a_block_is_its_ticks_one_at_a_time():
    """``Wind.block(k)`` is ``k`` calls of ``step`` to the bit, whatever the block sizes
    (the noise drawn in the same order: tick, axis, vehicle)."""
    for spec in ("dryden:sigma=0.3,y=-1", "gust:sigma=0.5,tau=0.4", "steady:z=0.5", "none"):
        for n in (1, 5):
            a = Wind(parse_wind(spec), n, 1e-3, np.random.default_rng(3))
            b = Wind(parse_wind(spec), n, 1e-3, np.random.default_rng(3))
            one = np.stack([a.step() for _ in range(700)])
            blocks = np.concatenate([b.block(k) for k in (1, 0, 2, 97, 600)])
            assert blocks.shape == (700, n, 3)
            assert np.array_equal(one, blocks), (spec, n)


def test_the_filters_ticks_are_the_same_on_every_machine():
    """The filters' ticks have fixed operations (``quadsim::wind``, not numpy's products, whose
    last bits depend on the OpenBLAS kernel and on the number of vehicles): a golden digest of
    the compiled filter on seeded inputs, which any change of its arithmetic changes. (The
    set-up, the stationary covariance and the first state's draw, is numpy's linear algebra
    still.) And one vehicle's wind does not depend on how many fly beside it."""
    import hashlib

    from imuguard import _core

    r = np.random.default_rng(2026)
    a2 = np.array([[0.999, 0.0], [0.001, 0.999]])
    c2 = np.array([1.7320508075688772, -0.7320508075688772])
    x, z = r.standard_normal((3, 2)), r.standard_normal((2000, 3))
    y = _core.wind_filter_block(a2, np.array([1.0, 0.0]), c2, x, z)
    assert hashlib.sha256(y.tobytes() + x.tobytes()).hexdigest()[:16] == "cc20fd71be2d3386"
    x1 = r.standard_normal((3, 1))
    y1 = _core.wind_filter_block(np.array([[0.99]]), np.array([1.0]), np.array([0.5]), x1, z)
    assert hashlib.sha256(y1.tobytes() + x1.tobytes()).hexdigest()[:16] == "634e37fc6dfc9cf6"

    one = Wind(parse_wind("dryden:sigma=0.3"), 1, 1e-3, np.random.default_rng(8))
    many = Wind(parse_wind("dryden:sigma=0.3"), 4, 1e-3, np.random.default_rng(8))
    many._x = [np.repeat(x, 4, axis=0) for x in one._x]  # the same start for all four
    one.rng = np.random.default_rng(9)
    z = np.random.default_rng(9).standard_normal((50, 3, 1))
    many.rng = _Repeat(z, 4)
    assert np.array_equal(np.repeat(one.block(50), 4, axis=1), many.block(50))


class _Repeat:
    """A generator whose draws are ``z`` (k, axes, 1), the same for each of ``n`` vehicles."""

    def __init__(self, z, n):
        self.z, self.n = z, n

    def standard_normal(self, shape):
        assert shape == (self.z.shape[0], self.z.shape[1], self.n)
        return np.repeat(self.z, self.n, axis=2)


def test_one_vehicles_wind_is_numpys_on_an_fma_kernel():
    """For one vehicle the compiled filter gives the bits of the numpy form it replaced
    (``x @ A.T + n @ B.T``, ``x @ C``) on OpenBLAS's FMA kernels, those of this project's
    machines: the RotorPy engine's flights are unchanged."""
    # (The filter's own shapes, (1, 2) @ (2, 2): fused, the first entry is -2^-60; not, 0.)
    probe_x, probe_a = np.array([[1.0 + 2.0**-30, 1.0]]), np.array([[1.0 - 2.0**-30, -1.0], [0.0, 0.0]])
    if float((probe_x @ probe_a.T)[0, 0]) != -(2.0**-60):
        pytest.skip("numpy's OpenBLAS kernel on this CPU does not fuse its products")
    a = Wind(parse_wind("dryden:sigma=0.3"), 1, 1e-3, np.random.default_rng(5))
    b = Wind(parse_wind("dryden:sigma=0.3"), 1, 1e-3, np.random.default_rng(5))
    old = []
    for _ in range(3000):
        out = a.mean.copy()
        for j, ((A, B, C, _), x) in enumerate(zip(a._axes, a._x)):
            x[:] = x @ A.T + a.rng.standard_normal((1, 1)) @ B.T
            out[:, j] += a._sigma[j] * (x @ C)
        old.append(out)
    assert np.array_equal(np.stack(old), b.block(3000))


def test_the_compiled_filter_names_a_bad_argument():
    from imuguard import _core

    x = np.zeros((2, 2))
    a, v = np.eye(2), np.ones(2)
    with pytest.raises(ValueError, match="a must have shape"):
        _core.wind_filter_block(np.eye(3), np.ones(3), np.ones(3), np.zeros((2, 3)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="c must have shape"):
        _core.wind_filter_block(a, v, np.ones(3), x, np.zeros((4, 2)))
    with pytest.raises(ValueError, match="noise must have shape"):
        _core.wind_filter_block(a, v, v, x, np.zeros((4, 3)))
    with pytest.raises(ValueError, match="x must have shape"):
        _core.wind_filter_block(a, v, v, np.zeros((2, 1)), np.zeros((4, 2)))
    y = _core.wind_filter_block(a, v, v, x, np.ones((4, 2)))
    assert y.shape == (4, 2) and np.all(np.isfinite(y))
