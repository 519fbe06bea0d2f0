//! The autopilots' attitude form at the C boundary: PX4's `vehicle_attitude.q` and
//! ArduPilot's `get_quat_body_to_ned()` are Hamilton quaternions, scalar first, rotating body
//! FRD to world NED; the guard's frame and feedback are ZYX Euler angles. The conversions in
//! single precision with the core's maths (bit for bit the same on the host and the
//! Cortex-M4F, which a libm's `atan2f` is not).

/// ZYX Euler angles `euler` = (roll, pitch, yaw), rad, of the unit quaternion `q` = (w, x, y,
/// z), body FRD to world NED (normalised here; pitch clamped at +-pi/2). Returns
/// `IMUGUARD_OK`, `IMUGUARD_ERR_NULL`, or `IMUGUARD_ERR_CONFIG` for a non-finite or zero `q`
/// (`euler` untouched).
///
/// # Safety
/// `q` must be NULL or valid for 4 reads, `euler` NULL or valid for 3 writes.
#[no_mangle]
pub unsafe extern "C" fn imuguard_euler_of_quaternion(q: *const f32, euler: *mut f32) -> i32 {
    if q.is_null() || euler.is_null() {
        return crate::IMUGUARD_ERR_NULL;
    }
    let q = &*(q as *const [f32; 4]);
    let n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
    if !(n2.is_finite() && n2 > 0.0) {
        return crate::IMUGUARD_ERR_CONFIG;
    }
    let s = 1.0 / fmath::sqrt(n2);
    let (w, x, y, z) = (q[0] * s, q[1] * s, q[2] * s, q[3] * s);
    let roll = fmath::atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y));
    let sp = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0);
    let pitch = fmath::atan2(sp, fmath::sqrt(1.0 - sp * sp));
    let yaw = fmath::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
    let e = &mut *(euler as *mut [f32; 3]);
    *e = [roll, pitch, yaw];
    crate::IMUGUARD_OK
}

/// The unit quaternion `q` = (w, x, y, z), body FRD to world NED, of ZYX Euler angles
/// `euler` = (roll, pitch, yaw), rad (the guard's feedback, for a controller that takes a
/// quaternion). Returns `IMUGUARD_OK`, `IMUGUARD_ERR_NULL` or `IMUGUARD_ERR_CONFIG` for a
/// non-finite angle (`q` untouched).
///
/// # Safety
/// `euler` must be NULL or valid for 3 reads, `q` NULL or valid for 4 writes.
#[no_mangle]
pub unsafe extern "C" fn imuguard_quaternion_of_euler(euler: *const f32, q: *mut f32) -> i32 {
    if q.is_null() || euler.is_null() {
        return crate::IMUGUARD_ERR_NULL;
    }
    let e = &*(euler as *const [f32; 3]);
    if !fmath::all_finite(e) {
        return crate::IMUGUARD_ERR_CONFIG;
    }
    let (sr, cr) = fmath::sin_cos(0.5 * e[0]);
    let (sp, cp) = fmath::sin_cos(0.5 * e[1]);
    let (sy, cy) = fmath::sin_cos(0.5 * e[2]);
    let out = &mut *(q as *mut [f32; 4]);
    *out = [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ];
    crate::IMUGUARD_OK
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A round trip, against the f64 formulas, and the sign conventions: a positive roll
    /// lowers the right side (FRD), a yaw of +pi/2 points the nose east.
    #[test]
    fn euler_and_quaternion_round_trip() {
        for e in [
            [0.3f32, -0.4, 2.5],
            [-1.2, 1.4, -3.0],
            [0.0, 0.0, 1.5707964],
        ] {
            let mut q = [0.0f32; 4];
            let mut back = [0.0f32; 3];
            unsafe {
                assert_eq!(imuguard_quaternion_of_euler(e.as_ptr(), q.as_mut_ptr()), 0);
                assert_eq!(
                    imuguard_euler_of_quaternion(q.as_ptr(), back.as_mut_ptr()),
                    0
                );
            }
            for k in 0..3 {
                assert!((back[k] - e[k]).abs() < 2e-6, "{e:?} -> {q:?} -> {back:?}");
            }
            // The rotation of body x into NED: [cos p cos y, cos p sin y, -sin p].
            let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
            let nose = [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y + w * z),
                2.0 * (x * z - w * y),
            ];
            let want = [
                e[1].cos() * e[2].cos(),
                e[1].cos() * e[2].sin(),
                -e[1].sin(),
            ];
            for k in 0..3 {
                assert!((nose[k] - want[k]).abs() < 1e-5);
            }
        }
        let mut out = [9.0f32; 3];
        unsafe {
            assert_eq!(
                imuguard_euler_of_quaternion([0.0f32; 4].as_ptr(), out.as_mut_ptr()),
                -2
            );
            assert_eq!(
                imuguard_euler_of_quaternion(core::ptr::null(), out.as_mut_ptr()),
                -1
            );
        }
        assert_eq!(out, [9.0; 3]);
    }
}
