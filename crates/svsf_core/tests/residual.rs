//! The windowed residual of eq. 5, the statistic every detector decision reads: exact sums and
//! counts over the last N ticks, unmeasured ticks counted out, reset, the ring.

use svsf_core::residual::Residual;
use svsf_core::NX;

fn e(v: f32) -> [f32; NX] {
    [v; NX]
}

#[test]
fn the_window_sums_the_last_n_measured_squares() {
    let mut r = Residual::<20>::new(5).unwrap();
    assert_eq!(r.window(), 5);
    assert!(!r.is_full());
    // State 0 measured every tick, state 1 every other tick, state 2 never.
    for k in 1..=12u32 {
        let mask = 0b001 | if k % 2 == 0 { 0b010 } else { 0 };
        r.push(&e(k as f32), mask);
        assert_eq!(r.is_full(), k >= 5, "tick {k}");
        // The last min(k, 5) ticks.
        let lo = k.saturating_sub(4).max(1);
        let want0: f32 = (lo..=k).map(|i| (i * i) as f32).sum();
        let want1: f32 = (lo..=k)
            .filter(|i| i % 2 == 0)
            .map(|i| (i * i) as f32)
            .sum();
        let n1 = (lo..=k).filter(|i| i % 2 == 0).count() as u16;
        assert_eq!(r.sums()[0], want0, "tick {k}");
        assert_eq!(r.sums()[1], want1, "tick {k}");
        assert_eq!(r.sums()[2], 0.0);
        assert_eq!(r.counts()[0], (k - lo + 1) as u16, "tick {k}");
        assert_eq!(r.counts()[1], n1, "tick {k}");
        assert_eq!(r.counts()[2], 0);
    }
    r.reset();
    assert!(!r.is_full());
    assert_eq!(r.window(), 5);
    assert!(r.sums().iter().all(|s| *s == 0.0) && r.counts().iter().all(|c| *c == 0));
    r.push(&e(3.0), 0b1);
    assert_eq!((r.sums()[0], r.counts()[0]), (9.0, 1));
}

#[test]
fn a_window_must_fit_its_capacity() {
    assert!(Residual::<20>::new(0).is_err());
    assert!(Residual::<20>::new(21).is_err());
    assert!(Residual::<20>::new(20).is_ok());
    assert!(Residual::<20>::new(1).is_ok());
    // A window of 1 is the last tick alone.
    let mut r = Residual::<20>::new(1).unwrap();
    r.push(&e(2.0), 0b1);
    r.push(&e(3.0), 0b1);
    assert_eq!((r.sums()[0], r.counts()[0]), (9.0, 1));
    r.push(&e(5.0), 0);
    assert_eq!((r.sums()[0], r.counts()[0]), (0.0, 0));
}

#[test]
fn wild_samples_saturate_and_the_sum_is_exact_again_within_a_window() {
    let mut r = Residual::<20>::new(3).unwrap();
    r.push(&e(1.0e20), 0b1);
    assert_eq!(r.sums()[0], svsf_core::residual::MAX_SQUARE);
    assert_eq!(r.counts()[0], 1);
    // The saturated square swamps the running sum: when it leaves the window the running
    // sum has lost the small values beside it (it reads 1 where the window holds 2, then 3):
    // an undercount for less than one window (20 ms at 1 kHz), until the sum restarted at
    // the ring's wrap replaces it.
    let mut sums = [0.0f32; 6];
    for s in sums.iter_mut() {
        r.push(&e(1.0), 0b1);
        *s = r.sums()[0];
    }
    assert_eq!(sums, [1.0e30, 1.0e30, 1.0, 1.0, 3.0, 3.0]);
    assert_eq!(r.counts()[0], 3);
    assert!(r.sums().iter().all(|v| v.is_finite() && *v >= 0.0));
}

#[test]
fn a_residual_by_sensor_group_sums_its_states_as_the_full_one() {
    use svsf_core::residual::{GROUP_STATES, SENSOR_GROUPS};
    use svsf_core::{idx, mask};
    type Grouped = Residual<20, SENSOR_GROUPS>;
    // The columns: the position, roll and pitch, yaw, the rates; no velocity.
    assert_eq!(Grouped::STATES, mask::ALL & !mask::VELOCITY);
    assert_eq!(Residual::<20>::STATES, mask::ALL);
    for j in 0..NX {
        let want = match j {
            0..=2 => Some(0),
            3..=5 => None,
            6 | 7 => Some(1),
            8 => Some(2),
            _ => Some(3),
        };
        assert_eq!(Grouped::column(j), want, "state {j}");
        assert_eq!(Residual::<20>::column(j), Some(j));
        if let Some(c) = want {
            assert_ne!(GROUP_STATES[c] & (1 << j), 0);
        }
    }
    for j in [NX, 15, 16, 40, usize::MAX] {
        assert_eq!(Grouped::column(j), None);
        assert_eq!(Residual::<20>::column(j), None);
        assert_eq!(
            (
                Grouped::new(3).unwrap().sum(j),
                Residual::<20>::new(3).unwrap().count(j)
            ),
            (0.0, 0)
        );
    }
    assert_eq!(Grouped::column(idx::R), Some(SENSOR_GROUPS - 1));

    let mut full = Residual::<20>::new(7).unwrap();
    let mut grouped = Grouped::new(7).unwrap();
    let mut s = 99u32;
    let mut saturated = 0;
    for k in 0..300u32 {
        let mut err = [0.0f32; NX];
        for v in err.iter_mut() {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            *v = (s % 2001) as f32 / 137.0 - 7.0;
        }
        // Every pattern of fresh bits, partial groups and the velocity included (it is
        // ignored by the grouped one).
        let m = (s >> 7) as u16 & mask::ALL;
        if k == 150 {
            err[idx::P] = f32::NAN;
            err[idx::X] = 1.0e20;
        }
        full.push(&err, m);
        grouped.push(&err, m);
        for (c, states) in GROUP_STATES.iter().enumerate() {
            let (mut want_s, mut want_c) = (0.0f32, 0u16);
            for j in 0..NX {
                if states & (1 << j) != 0 {
                    want_s += full.sums()[j];
                    want_c += full.counts()[j];
                    assert_eq!(grouped.sum(j).to_bits(), grouped.sums()[c].to_bits());
                    assert_eq!(grouped.count(j), grouped.counts()[c]);
                }
            }
            let got = grouped.sums()[c];
            assert!(got.is_finite() && got >= 0.0, "tick {k} group {c}: {got}");
            // (Once a saturated sample leaves the window, a running sum it was in holds only
            // what f32 kept beside 1e30 until the next wrap of the ring restarts it: for
            // both layouts, so not compared then.)
            if !(157..150 + 2 * 7).contains(&k) {
                assert!(
                    (got - want_s).abs() <= 1e-5 * want_s,
                    "tick {k} group {c}: {got} vs {want_s}"
                );
            }
            saturated += (got >= 1.0e30) as u32;
            assert_eq!(grouped.counts()[c], want_c, "tick {k} group {c}");
        }
        for j in idx::VX..idx::VX + 3 {
            assert_eq!((grouped.sum(j), grouped.count(j)), (0.0, 0));
        }
        assert_eq!(grouped.is_full(), full.is_full());
        if k == 200 {
            full.reset();
            grouped.reset();
            assert_eq!(grouped.sums(), &[0.0; SENSOR_GROUPS]);
            assert_eq!(grouped.counts(), &[0; SENSOR_GROUPS]);
        }
    }
    // The NaN and the absurd sample saturated their groups' sums for a window.
    assert!(saturated > 0);
    assert_eq!(full.sum(NX), 0.0);
    assert_eq!(grouped.count(NX), 0);
}
