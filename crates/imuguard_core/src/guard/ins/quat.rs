//! The INS step test's attitude algebra (Hamilton quaternions, scalar first, body FRD to
//! world NED; ZYX Euler angles, rad).

/// `q` turned by the small body-frame rotation vector `r` (rad), normalised.
#[inline(never)]
#[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // 50 Hz
pub(super) fn rotate(q: [f32; 4], r: [f32; 3]) -> [f32; 4] {
    let [w, x, y, z] = q;
    let [hx, hy, hz] = [0.5 * r[0], 0.5 * r[1], 0.5 * r[2]];
    let n = [
        w - x * hx - y * hy - z * hz,
        x + w * hx + y * hz - z * hy,
        y + w * hy - x * hz + z * hx,
        z + w * hz + x * hy - y * hx,
    ];
    let s = n[0] * n[0] + n[1] * n[1] + n[2] * n[2] + n[3] * n[3];
    let inv = if s > 0.0 { 1.0 / fmath::sqrt(s) } else { 0.0 };
    if !(inv > 0.0 && inv.is_finite()) {
        return [1.0, 0.0, 0.0, 0.0];
    }
    [n[0] * inv, n[1] * inv, n[2] * inv, n[3] * inv]
}

/// The rotation matrix of `q` (body to world), by rows.
#[inline]
pub(super) fn rot(q: [f32; 4]) -> [[f32; 3]; 3] {
    let [w, a, b, c] = q;
    [
        [
            1.0 - 2.0 * (b * b + c * c),
            2.0 * (a * b - w * c),
            2.0 * (a * c + w * b),
        ],
        [
            2.0 * (a * b + w * c),
            1.0 - 2.0 * (a * a + c * c),
            2.0 * (b * c - w * a),
        ],
        [
            2.0 * (a * c - w * b),
            2.0 * (b * c + w * a),
            1.0 - 2.0 * (a * a + b * b),
        ],
    ]
}

/// Row `i` of `r` times `v`: the world component `i` of the body-frame vector `v`.
#[inline]
pub(super) fn row_dot(r: &[[f32; 3]; 3], i: usize, v: [f32; 3]) -> f32 {
    r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2]
}

/// The world-frame vector `v` in the body frame of `r`: `R^T v`.
#[inline]
pub(super) fn to_body(r: &[[f32; 3]; 3], v: [f32; 3]) -> [f32; 3] {
    [
        r[0][0] * v[0] + r[1][0] * v[1] + r[2][0] * v[2],
        r[0][1] * v[0] + r[1][1] * v[1] + r[2][1] * v[2],
        r[0][2] * v[0] + r[1][2] * v[1] + r[2][2] * v[2],
    ]
}

/// The quaternion of the ZYX Euler attitude `e` (roll, pitch, yaw; rad): `q_z q_y q_x`.
#[inline(never)]
pub(super) fn euler_quat(e: [f32; 3]) -> [f32; 4] {
    let (sr, cr) = fmath::sin_cos(0.5 * e[0]);
    let (sp, cp) = fmath::sin_cos(0.5 * e[1]);
    let (sy, cy) = fmath::sin_cos(0.5 * e[2]);
    [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]
}

/// The body-frame rotation vector (rad, small-angle) from `q` to the ZYX Euler attitude `e`.
#[inline]
pub(super) fn error(q: [f32; 4], e: [f32; 3]) -> [f32; 3] {
    let f = euler_quat(e);
    let [w, x, y, z] = q;
    // conj(q) f
    let ew = w * f[0] + x * f[1] + y * f[2] + z * f[3];
    let ex = w * f[1] - x * f[0] - y * f[3] + z * f[2];
    let ey = w * f[2] + x * f[3] - y * f[0] - z * f[1];
    let ez = w * f[3] - x * f[2] + y * f[1] - z * f[0];
    let s = if ew >= 0.0 { 2.0 } else { -2.0 };
    [s * ex, s * ey, s * ez]
}
