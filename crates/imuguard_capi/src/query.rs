//! What a caller reads between ticks: the event times and the diagnostics record.

use crate::{aligned, handle, overlap, ImuguardStorage};
use crate::{IMUGUARD_ERR_ALIASING, IMUGUARD_ERR_ALIGNMENT, IMUGUARD_ERR_NULL, IMUGUARD_OK};
use imuguard_core::guard::Diagnostics;

/// The times of the first anomaly and of the isolation (us, the frame's clock), each 0 with
/// its flag 0 when it has not happened. Returns as `imuguard_reset`.
///
/// # Safety
/// As `imuguard_step`; the out pointers must be NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn imuguard_events(
    storage: *mut ImuguardStorage,
    first_detection_us: *mut u32,
    detected: *mut u8,
    isolation_us: *mut u32,
    isolated: *mut u8,
) -> i32 {
    let h = match handle(storage) {
        Ok(h) => h,
        Err(e) => return e,
    };
    let (Some(fd), Some(d), Some(iu), Some(i)) = (
        first_detection_us.as_mut(),
        detected.as_mut(),
        isolation_us.as_mut(),
        isolated.as_mut(),
    ) else {
        return IMUGUARD_ERR_NULL;
    };
    let a = h.guard.first_detection_us();
    let b = h.guard.isolation_us();
    *fd = a.unwrap_or(0);
    *d = a.is_some() as u8;
    *iu = b.unwrap_or(0);
    *i = b.is_some() as u8;
    IMUGUARD_OK
}

/// The diagnostics record as of the last `imuguard_step` (for logging: one uORB topic,
/// `examples/c/px4_module/ImuguardStatus.msg`, or the DataFlash messages of
/// docs/integration.md): the estimator's innovations, the statistics, the rule that made the
/// isolation, the recovery's health. Computed from the state on each call (none of its cost
/// is in the tick): call it at the logger's rate, between ticks. Returns `IMUGUARD_OK`,
/// `IMUGUARD_ERR_NULL`, `IMUGUARD_ERR_ALIGNMENT`, `IMUGUARD_ERR_ALIASING` (`out` overlaps the
/// storage) or `IMUGUARD_ERR_NOT_INITIALISED`, with `out` untouched on an error.
///
/// # Safety
/// As `imuguard_step`; `out` must be NULL or valid for an `ImuguardDiagnostics`.
#[no_mangle]
#[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // logging, not the 1 kHz path
pub unsafe extern "C" fn imuguard_diagnostics(
    storage: *const ImuguardStorage,
    out: *mut Diagnostics,
) -> i32 {
    if out.is_null() {
        return IMUGUARD_ERR_NULL;
    }
    if !aligned(out) {
        return IMUGUARD_ERR_ALIGNMENT;
    }
    if overlap(storage, out) {
        return IMUGUARD_ERR_ALIASING;
    }
    // (Read only: the handle's checks read the magic word and the canary.)
    let h = match handle(storage.cast_mut()) {
        Ok(h) => h,
        Err(e) => return e,
    };
    h.guard.diagnostics_into(&mut *out);
    IMUGUARD_OK
}
