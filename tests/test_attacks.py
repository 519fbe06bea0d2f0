"""Each attack changes the sensor stream exactly as its spec says, and only inside its window
on its axes; specs parse, round-trip and reject what they should."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from imuguard.attacks import KINDS, AttackSet, make, parse
from imuguard.attacks.spec import AXISLESS

RATE = 1000.0
T = np.arange(0, 3.0, 1 / RATE)

axes = st.sampled_from(["x", "y", "z", "all"])
starts = st.floats(0.0, 2.0)
durations = st.one_of(st.none(), st.floats(0.05, 2.0))
AXIS = {"x": [0], "y": [1], "z": [2], "all": [0, 1, 2]}


def stream(seed, n=2):
    rng = np.random.default_rng(seed)
    return rng.normal(0, 1, (len(T), n, 3))


def run(spec, clean, channel="gyro"):
    a = AttackSet([[spec]] * clean.shape[1])
    return np.stack([a.apply(channel, t, clean[k]) for k, t in enumerate(T)])


def window(start, duration):
    """The attack's window, from the inputs the spec was made of (not from the spec's own
    ``end``, the code under test): [start, start + duration), to the end without a duration."""
    end = math.inf if duration is None else start + duration
    return (T >= start) & (T < end)


def split(out, clean, spec, start=None, duration=None):
    """Rows inside/outside the window, attacked axes / other axes. ``start``/``duration``: the
    inputs (default: the spec's own start, to the end)."""
    w = window(spec.start if start is None else start, duration)
    other = [i for i in range(3) if i not in AXIS[spec.axis]]
    np.testing.assert_array_equal(out[~w], clean[~w])
    np.testing.assert_array_equal(out[w][..., other], clean[w][..., other])
    return w


def kw(start, duration, axis):
    d = {"start": start, "axis": axis}
    if duration is not None:
        d["duration"] = duration
    return d


@settings(max_examples=60, deadline=None)
@given(kind=st.sampled_from(["gyro-bias", "accel-bias", "position-bias", "position-jump"]), value=st.floats(-10, 10),
       start=starts, duration=durations, axis=axes, seed=st.integers(0, 1000))
def test_bias(kind, value, start, duration, axis, seed):
    spec = make(kind, value=value, **kw(start, duration, axis))
    ch = spec.channels[0]
    clean = stream(seed)
    out = run(spec, clean, ch)
    w = split(out, clean, spec, start, duration)
    ax = AXIS[axis]
    np.testing.assert_allclose(out[w][..., ax], clean[w][..., ax] + value, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(kind=st.sampled_from(["gyro-ramp", "position-drift", "accel-ramp"]), rate=st.floats(-5, 5), start=starts,
       duration=durations, axis=axes, seed=st.integers(0, 1000))
def test_ramps(kind, rate, start, duration, axis, seed):
    spec = make(kind, rate=rate, **kw(start, duration, axis))
    clean = stream(seed)
    out = run(spec, clean, spec.channels[0])
    w = split(out, clean, spec, start, duration)
    ax = AXIS[axis]
    want = clean[w][..., ax] + rate * (T[w] - start)[:, None, None]
    np.testing.assert_allclose(out[w][..., ax], want, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(kind=st.sampled_from(["gyro-ramp", "position-drift", "accel-ramp"]), rate=st.floats(-5, 5),
       rise=st.floats(0.01, 3), start=starts, seed=st.integers(0, 1000))
def test_ramped_form_starts_at_zero_rate_and_reaches_rate(kind, rate, rise, start, seed):
    # The ramped form: the rate grows linearly from zero over `rise` s, then stays at `rate`;
    # the offset is continuous with a continuous slope.
    spec = make(kind, rate=rate, rise=rise, start=start)
    clean = stream(seed)
    out = run(spec, clean, spec.channels[0])
    tau = np.clip(T - start, 0, None)
    off = np.where(tau < rise, 0.5 * tau**2 / rise, tau - 0.5 * rise)
    want = clean + np.where(T >= start, rate * off, 0.0)[:, None, None]
    np.testing.assert_allclose(out, want, atol=1e-9)
    late = T > start + rise + 0.1
    if late.sum() > 2:  # past the rise the offset grows at `rate` exactly
        d = np.diff((out - clean)[late][:, 0, 0]) / np.diff(T[late])
        np.testing.assert_allclose(d, rate, atol=1e-6 * max(1.0, abs(rate)))


def test_heading_drift_has_no_axis_and_grows_at_its_rate():
    with pytest.raises(ValueError, match="no axes"):
        parse("heading-drift:rate=0.01,axis=x")
    with pytest.raises(ValueError, match="rise must be >= 0"):
        parse("heading-drift:rate=0.01,rise=-1")
    spec = parse("heading-drift:rate=0.02,start=1")
    t = np.linspace(0, 5, 51)
    s = AttackSet.single([spec])
    got = np.array([s.apply("heading", ti, np.zeros(1))[0] for ti in t])
    np.testing.assert_allclose(got, np.where(t >= 1, 0.02 * (t - 1), 0.0), atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(amp=st.floats(0.1, 30), freq=st.floats(0.5, 250), accel=st.floats(0, 10), start=starts,
       duration=durations, axis=axes, seed=st.integers(0, 1000))
def test_resonance_on_gyro_and_accel(amp, freq, accel, start, duration, axis, seed):
    spec = make("gyro-resonance", amplitude=amp, freq=freq, accel=accel, **kw(start, duration, axis))
    clean = stream(seed)
    for ch, a in (("gyro", amp), ("accel", accel)):
        out = run(spec, clean, ch)
        w = split(out, clean, spec, start, duration)
        ax = AXIS[axis]
        wave = a * np.sin(2 * np.pi * freq * (T[w] - start))[:, None, None]
        np.testing.assert_allclose(out[w][..., ax], clean[w][..., ax] + wave, atol=1e-9)
    # Position and heading untouched.
    np.testing.assert_array_equal(run(spec, clean, "position"), clean)


def test_imu_rocking_two_tones_on_both_sensors():
    spec = parse("imu-rocking:start=1")
    clean = stream(1)
    p = spec.params
    for ch, a in (("gyro", p["amplitude"]), ("accel", p["accel"])):
        out = run(spec, clean, ch)
        w = split(out, clean, spec, 1.0, None)
        tau = T[w] - 1
        wave = a * 0.5 * (np.sin(2 * np.pi * p["low"] * tau) + np.sin(2 * np.pi * p["high"] * tau))
        np.testing.assert_allclose(out[w], clean[w] + wave[:, None, None], atol=1e-9)


@settings(max_examples=30, deadline=None)
@given(start=starts, duration=durations, axis=axes, seed=st.integers(0, 1000))
def test_stuck_and_zero(start, duration, axis, seed):
    clean = stream(seed)
    ax = AXIS[axis]
    spec = make("gyro-stuck", **kw(start, duration, axis))
    out = run(spec, clean)
    w = split(out, clean, spec, start, duration)
    if w.any():
        k0 = np.flatnonzero(w)[0]
        np.testing.assert_array_equal(out[w][..., ax], np.broadcast_to(clean[k0][..., ax], out[w][..., ax].shape))
    spec = make("gyro-zero", **kw(start, duration, axis))
    out = run(spec, clean)
    w = split(out, clean, spec, start, duration)
    assert np.all(out[w][..., ax] == 0)


@settings(max_examples=30, deadline=None)
@given(delay=st.floats(0.001, 0.5), start=starts, duration=durations, axis=axes, seed=st.integers(0, 1000))
def test_replay_is_the_delayed_stream(delay, start, duration, axis, seed):
    spec = make("gyro-replay", delay=delay, **kw(start, duration, axis))
    clean = stream(seed)
    out = run(spec, clean)
    w = split(out, clean, spec, start, duration)
    ax = AXIS[axis]
    for k in np.flatnonzero(w):
        # The newest genuine sample at least `delay` old (the oldest one kept before that).
        j = max(0, np.searchsorted(T, T[k] - delay, side="right") - 1)
        np.testing.assert_array_equal(out[k][..., ax], clean[j][..., ax])


def test_noise_has_the_stated_sigma():
    spec = parse("gyro-noise:sigma=0.3,start=1,axis=z")
    clean = np.zeros((len(T), 50, 3))
    out = run(spec, clean)
    w = split(out, clean, spec, 1.0, None)
    assert out[w][..., 2].std() == pytest.approx(0.3, rel=0.03)


def test_gps_glitch_is_a_jump_a_gauss_markov_wander_and_a_noise_burst():
    # on zeros: the step alone
    spec = parse("gps-glitch:value=5,wander=0,noise=0,start=1,axis=x")
    clean = np.zeros((len(T), 4, 3))
    out = run(spec, clean, "position")
    w = split(out, clean, spec, 1.0, None)
    np.testing.assert_allclose(out[w][..., 0], 5.0)
    # the noise burst: white, of the stated sigma, independent between samples
    out = run(parse("gps-glitch:value=0,wander=0,noise=2,start=1,axis=y"), np.zeros((len(T), 200, 3)), "position")
    y = out[T >= 1][..., 1]
    assert y.std() == pytest.approx(2.0, rel=0.03) and abs(np.corrcoef(y[1:, 0], y[:-1, 0])[0, 1]) < 0.15
    # the wander: stationary at the stated sigma, correlated over tau (lag-1 correlation
    # exp(-dt / tau) at 1 kHz and tau = 0.5 s)
    out = run(parse("gps-glitch:value=0,wander=3,tau=0.5,noise=0,axis=z"), np.zeros((len(T), 300, 3)), "position")
    z = out[..., 2]
    assert z.std() == pytest.approx(3.0, rel=0.1)
    lag = 250  # 0.25 s: correlation exp(-0.5) = 0.61
    c = np.mean(z[lag:] * z[:-lag]) / np.mean(z * z)
    assert c == pytest.approx(math.exp(-0.5), abs=0.08)
    # seeded: the same seed, the same glitch; another seed, another
    a1 = AttackSet([["gps-glitch:value=1"]], seed=3).apply("position", 0.0, np.zeros((1, 3)))
    a2 = AttackSet([["gps-glitch:value=1"]], seed=3).apply("position", 0.0, np.zeros((1, 3)))
    a3 = AttackSet([["gps-glitch:value=1"]], seed=4).apply("position", 0.0, np.zeros((1, 3)))
    assert np.array_equal(a1, a2) and not np.array_equal(a1, a3)
    with pytest.raises(ValueError, match="tau"):
        parse("gps-glitch:tau=0")
    with pytest.raises(ValueError, match="wander"):
        parse("gps-glitch:wander=-1")


def test_only_attacked_vehicles_change():
    a = AttackSet([["gyro-bias:value=1"], [], ["position-bias:value=2,axis=x"]])
    g = a.apply("gyro", 0.5, np.zeros((3, 3)))
    p = a.apply("position", 0.5, np.zeros((3, 3)))
    assert g[0].tolist() == [1, 1, 1] and not g[1:].any()
    assert p[2].tolist() == [2, 0, 0] and not p[:2].any()
    np.testing.assert_array_equal(a.apply("heading", 0.5, np.zeros(3)), 0)
    assert a.active(0.0).tolist() == [True, False, True]


@given(kind=st.sampled_from(sorted(KINDS)), start=st.floats(0, 100), axis=axes)
def test_spec_round_trip(kind, start, axis):
    # (motor faults: a motor number and an efficiency in [0, 1])
    required = {k: {"motor": 2, "value": 0.5}.get(k, 1.5) for k, (_u, d) in KINDS[kind].keys.items() if d is None}
    if kind in AXISLESS:
        axis = "all"
    s = make(kind, start=start, axis=axis, **required)
    assert parse(str(s)) == s


@pytest.mark.parametrize(
    "text,word",
    [
        ("gyro-bais:value=1", "gyro-bais"),
        ("gyro-bias:valu=1", "valu"),
        ("gyro-bias", "value"),
        ("gyro-bias:value=abc", "value"),
        ("gyro-bias:value=nan", "value"),
        ("gyro-bias:value=1,axis=w", "axis"),
        ("gyro-bias:value=1,start=-1", "start"),
        ("gyro-bias:value=1,duration=0", "duration"),
        ("gyro-noise:sigma=-1", "sigma"),
        ("gyro-replay:delay=0", "delay"),
        ("gyro-bias:value=1,value=2", "twice"),
        ("gyro-bias:value", "key=value"),
        ("heading-bias:value=1,axis=x", "axes"),
    ],
)
def test_bad_specs_name_the_problem(text, word):
    with pytest.raises(ValueError, match=word):
        parse(text)


def test_duration_defaults_to_the_end():
    s = parse("gyro-bias:value=1,start=2")
    assert math.isinf(s.duration) and s.active(1e9) and not s.active(1.99)
