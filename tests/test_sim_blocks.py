"""The simulator's block loop (imuguard.sim.blocks, `_core.Sim.run_block`) against the
per-tick Python loop it replaces: the same flight bit for bit, every log field and event,
for every attack kind whose arithmetic has no seeded noise; the noisy kinds by their
statistics; the monitor hook sees every tick."""

import numpy as np
import pytest

from imuguard.attacks import AttackSet
from imuguard.guard import GuardConfig
from imuguard.sim import SimConfig, simulate
from imuguard.sim.blocks import block_ticks
from imuguard.vehicles import load_preset

GUARD = {v: GuardConfig.preset("default", load_preset(v)) for v in ("paper", "hexa")}

CASES = [
    ("paper", (), dict(gust_sigma=0.5)),
    ("paper", ("gyro-bias:axis=y,value=0.5,start=2",), {}),
    ("paper", ("imu-rocking:start=2",), dict(wind_model="dryden:sigma=1")),
    ("paper", ("gyro-resonance:amplitude=2,freq=7,accel=1,start=2",), {}),
    ("paper", ("gyro-replay:delay=0.05,start=2", "position-drift:rate=0.3,rise=0.5,start=1.5"), {}),
    ("paper", ("gyro-stuck:start=2,axis=x", "heading-bias:value=0.5,start=1.5"), {}),
    ("paper", ("gyro-zero:start=2,duration=0.5", "accel-ramp:rate=2,start=1"), {}),
    ("paper", ("position-jump:value=0.5,axis=x,start=2", "heading-drift:rate=0.2,start=1"), {}),
    ("hexa", ("motor-efficiency:motor=2,value=0.6,start=2",), dict(reallocate=True)),
    ("hexa", ("motor-loss:motor=5,start=2",), {}),
]


def _flights(vehicle, attacks, kw, n=3, **extra):
    cfg = SimConfig(vehicle=vehicle, duration=3.5, n=n, attacks=attacks, guard=GUARD[vehicle],
                    mass_scale=np.linspace(0.95, 1.05, n), **kw, **extra)
    return simulate(cfg), simulate(cfg, per_tick=True)


@pytest.mark.parametrize("vehicle,attacks,kw", CASES, ids=[c[1][0] if c[1] else "none" for c in CASES])
def test_the_block_loop_flies_the_per_tick_loop_bit_for_bit(vehicle, attacks, kw):
    a, b = _flights(vehicle, attacks, kw)
    assert a.log.keys() == b.log.keys()
    for k in a.log:
        assert a.log[k].shape == b.log[k].shape and a.log[k].dtype == b.log[k].dtype, k
        assert np.array_equal(a.log[k], b.log[k]), f"log field {k} differs"
    assert np.array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.crash_time, b.crash_time)
    for f in ("isolated", "isolation_time", "first_detection_time", "isolated_motor", "recovery_active_from"):
        assert getattr(a, f) == getattr(b, f), f
    if attacks:  # (and the attack did something the guard saw)
        assert a.first_detection_time[0] is not None


def test_a_log_that_ends_off_the_record_grid_and_blocks_of_one_row_agree(monkeypatch):
    import imuguard.sim.blocks as blocks

    monkeypatch.setattr(blocks, "BLOCK_ROWS", 12)  # blocks of 4 ticks: log rows span blocks
    assert block_ticks(3) == 4
    cfg = SimConfig(duration=0.9555, n=3, record_every=7, guard=GUARD["paper"],
                    attacks=["gyro-bias:value=0.3,start=0.5"])
    a, b = simulate(cfg), simulate(cfg, per_tick=True)
    assert a.t[-1] == b.t[-1] == pytest.approx(0.956) and a.t.size == 137
    for k in a.log:
        assert np.array_equal(a.log[k], b.log[k]), k


def test_the_monitor_sees_every_tick_with_the_same_rows():
    seen = {}
    for mode in (False, True):
        rows = []
        simulate(SimConfig(duration=1.2, n=2, guard=GUARD["paper"], attacks=["gyro-bias:value=0.5,start=0.6"]),
                 monitor=lambda t, d: rows.append((t, d.copy())), per_tick=mode)
        seen[mode] = rows
    assert len(seen[False]) == len(seen[True]) == 1200
    for (ta, da), (tb, db) in zip(seen[False], seen[True]):
        assert ta == tb and np.array_equal(da, db)


def test_noisy_attacks_have_their_statistics_in_the_block_loop():
    r = simulate(SimConfig(duration=3, n=2, record_every=1,
                           attacks=[["gyro-noise:sigma=0.3,start=1,axis=z"], ["gps-glitch:value=2,axis=y,start=1"]]))
    err = r.log["gyro"][:, 0] - r.log["omega"][:, 0]
    before, after = err[(r.t > 0.2) & (r.t < 1)], err[r.t > 1.01]
    assert after[:, 2].std() == pytest.approx(0.3, rel=0.1)
    assert before[:, 2].std() < 0.05 and after[:, 0].std() < 0.05
    fresh = r.log["position_fresh"][:, 1] & (r.t > 1.1)
    off = r.log["position"][fresh, 1] - r.log["p"][fresh, 1]
    assert off[:, 1].mean() > 0.5 and np.abs(off[:, 0]).mean() < 0.05  # the step is there, on y only


def test_compiled_attacks_keep_the_order_once_per_vehicle_and_the_channel_amplitudes():
    res = "gyro-resonance:amplitude=2,freq=5,accel=0.5"
    s = AttackSet([["gyro-bias:value=1", "gyro-bias:value=1", res], ["gyro-zero", "gyro-bias:value=1"]])
    c = s.compiled()
    # Vehicle 0: the bias once (a duplicate is one group row, applied once), then the
    # resonance on gyro and accel with their own amplitudes.
    assert [(ch, kind) for ch, kind, *_ in c[0]] == [(0, 0), (0, 2), (1, 2)]
    assert c[0][1][5][0] == 2.0 and c[0][2][5][0] == 0.5
    # Vehicle 1: the batch's order of first appearance (the bias group came first).
    assert [kind for _, kind, *_ in c[1]] == [0, 5]
    assert AttackSet([["gyro-resonance:amplitude=2,freq=5"]]).compiled()[0][0][:2] == (0, 2)  # no accel part
    m = AttackSet([["motor-loss:motor=3,start=1,duration=2"]]).compiled()[0][0]
    assert m == (4, 9, 1.0, 3.0, 7, [2.0, 0.0, 0.0, 0.0])


def test_the_truth_flies_the_reference_in_the_block_loop():
    r = simulate(SimConfig(scenario="figure8", duration=6, n=2))
    assert np.ptp(r.log["p"][:, :, 0]) > 0.5
    assert np.allclose(np.linalg.norm(r.log["q"], axis=-1), 1.0)
    assert (r.position_error_max < 0.3).all() and not r.crashed.any()


def test_a_block_is_at_most_ten_seconds_and_holds_about_half_a_million_vehicle_ticks():
    assert block_ticks(1) == 10_000 and block_ticks(1000) == 500 and block_ticks(10**7) == 1


def test_the_peak_monitor_gives_the_same_peaks_per_block_as_per_tick():
    from imuguard.campaigns.stealth import PeakMonitor
    from imuguard.layout import DIAG

    det = GUARD["paper"].detector
    rng = np.random.default_rng(3)
    n, ticks = 4, 257
    diag = np.zeros((ticks, n, DIAG.width))
    diag[..., DIAG.ratio] = rng.exponential(1.0, (ticks, n, 5))
    diag[..., DIAG.heading_drift] = rng.exponential(1.0, (ticks, n))
    diag[..., DIAG.ins] = rng.exponential(0.5, (ticks, n, 2))
    w = (det.warmup + 0.5) / 1000.0
    t = (np.arange(ticks) + 1) * 1e-3 + w - 0.05  # across the warm-up's end
    starts = [w + 0.05, w + 0.1, np.inf, w + 0.15]
    a = PeakMonitor(det, starts)
    for j in range(ticks):
        a(float(t[j]), diag[j])
    for cuts in ([ticks], [1, 2, 3, 100, 151], [det.persist - 1, 1, 60, ticks - det.persist - 60]):
        b = PeakMonitor(det, starts)
        k = 0
        for c in cuts:
            b.block(t[k:k + c], diag[k:k + c])
            k += c
        assert k == ticks
        assert np.array_equal(a.pre, b.pre) and np.array_equal(a.post, b.post), cuts
    assert (a.post[[0, 1, 3]] > 0).all() and a.post[2] == 0 and (a.pre > 0).all()  # (not vacuous)


def test_the_calibration_monitor_accumulates_the_same_per_block_as_per_tick():
    from imuguard.layout import DIAG
    from imuguard.sim import calibration

    rng = np.random.default_rng(5)
    n, ticks = 3, 6000
    d = np.zeros((ticks, n, DIAG.width))
    d[..., DIAG.ratio] = rng.exponential(1, (ticks, n, 5))
    d[..., DIAG.heading_drift] = rng.exponential(1, (ticks, n))
    d[..., DIAG.ch] = rng.normal(0, 1, (ticks, n, 3))
    d[..., DIAG.ins] = rng.exponential(1, (ticks, n, 2))
    # Across the warm-up's end, the heading test's learning and the INS test's settling.
    t = (np.arange(ticks) + 1) * 1e-3 + calibration.HEADING_DRIFT_LEARN_S - 2.0
    mon, a = calibration._monitor(1000, 3)
    for j in range(ticks):
        mon(float(t[j]), d[j])
    for cuts in ([ticks], [1, 2, 997, 1500, 3500]):
        mon, b = calibration._monitor(1000, 3)
        k = 0
        for c in cuts:
            mon.block(t[k:k + c], d[k:k + c])
            k += c
        assert len(a["rows_r"]) == len(b["rows_r"]) == 6
        for key in a:
            assert np.array_equal(np.asarray(a[key]), np.asarray(b[key]), equal_nan=True), (key, cuts)
    assert np.isnan(a["rows_r"][0][:, -1]).all() and np.isfinite(a["rows_r"][-1]).all()  # (not vacuous)


def test_run_block_names_a_bad_argument():
    from imuguard import _core
    from imuguard.layout import RECORD, REFERENCE
    from imuguard.sim import runner

    p = load_preset("paper")
    suite = runner._sensor_suite(p, 1.0)
    sim = _core.Sim([p.truth_spec()] * 2, [p.truth_spec()] * 2, [suite] * 2, runner.Gains(), 1e-3,
                    np.zeros((2, 3)), np.zeros(2), [0, 1])
    ref = np.zeros((5, REFERENCE.width))
    rec = np.zeros((1, 2, RECORD.width))
    with pytest.raises(ValueError, match="wind"):
        sim.run_block(0, np.zeros((5, 3, 3)), ref, rec, 5, 10)
    with pytest.raises(ValueError, match="record"):
        sim.run_block(0, np.zeros((1, 2, 3)), ref, np.zeros((2, 2, RECORD.width)), 5, 10)
    with pytest.raises(ValueError, match="within"):
        sim.run_block(3, np.zeros((1, 2, 3)), ref, rec, 5, 10)
    with pytest.raises(ValueError, match="attacks"):
        sim.set_attacks([[(0, 42, 0.0, 1.0, 7, [0.0] * 4)], []], [0, 1])
    sim.run_block(0, np.zeros((1, 2, 3)), ref, rec, 5, 10)  # and a good call runs
    assert rec[0, :, RECORD.bus][:, -1].tolist() == [0.005, 0.005]  # (the bus's time at the last tick)
