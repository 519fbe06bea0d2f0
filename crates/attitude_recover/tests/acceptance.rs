//! Which position fixes the fit takes (the recovery and the guard's cross-check act on a fix
//! only when `push(..).is_accepted()`), and the fit's bookkeeping.

use attitude_recover::{AccelFit, AccelFitConfig, PushStatus};

#[test]
fn only_accepted_and_restarted_fixes_count() {
    assert!(PushStatus::Accepted.is_accepted());
    assert!(PushStatus::Restarted.is_accepted());
    assert!(!PushStatus::RejectedNonFinite.is_accepted());
    assert!(!PushStatus::RejectedTimestamp.is_accepted());
}

#[test]
fn each_fix_gets_the_status_the_rules_give_it() {
    let mut f = AccelFit::<16>::new(AccelFitConfig::default()).unwrap();
    assert!(f.is_empty() && f.newest_t_us().is_none());
    assert_eq!(f.len(), 0);
    assert_eq!(f.push(1_000_000, [0.0, 0.0, -1.0]), PushStatus::Accepted);
    assert!(!f.is_empty());
    assert_eq!((f.len(), f.newest_t_us()), (1, Some(1_000_000)));
    // Non-finite, repeated, slightly earlier: rejected, nothing changes.
    assert_eq!(
        f.push(1_020_000, [f32::NAN, 0.0, -1.0]),
        PushStatus::RejectedNonFinite
    );
    assert_eq!(
        f.push(1_000_000, [0.0, 0.0, -1.0]),
        PushStatus::RejectedTimestamp
    );
    assert_eq!(
        f.push(990_000, [0.0, 0.0, -1.0]),
        PushStatus::RejectedTimestamp
    );
    assert_eq!((f.len(), f.newest_t_us()), (1, Some(1_000_000)));
    // The next one is taken; a gap of exactly the span is not a restart, one more us is.
    assert_eq!(f.push(1_020_000, [0.0, 0.0, -1.0]), PushStatus::Accepted);
    assert_eq!(f.push(1_520_000, [0.0, 0.0, -1.0]), PushStatus::Accepted);
    assert_eq!(f.len(), 3);
    assert_eq!(f.push(2_020_001, [0.0, 0.0, -1.0]), PushStatus::Restarted);
    assert_eq!((f.len(), f.newest_t_us()), (1, Some(2_020_001)));
    // A clock reset (back by more than the span) restarts too.
    assert_eq!(f.push(5_000, [0.0, 0.0, -1.0]), PushStatus::Restarted);
    assert_eq!(f.len(), 1);
    f.reset();
    assert!(f.is_empty() && f.newest_t_us().is_none());
    // The ring holds at most its capacity.
    for k in 0..40u32 {
        assert!(f.push(k * 20_000, [0.0; 3]).is_accepted());
    }
    assert_eq!(f.len(), 16);
    assert_eq!(f.newest_t_us(), Some(39 * 20_000));
}
