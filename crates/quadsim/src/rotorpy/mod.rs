//! RotorPy's quadrotor world, ported operation for operation to run compiled: the RotorPy
//! engine's fast path (`imuguard.rotorpy.engine`, `compiled=True`).
//!
//! RotorPy 3.0.0 (PyPI `rotorpy`, MIT, University of Pennsylvania) is the foreign simulator
//! the guard is tested on. Its Python runs at about 0.3x real time in closed loop; this is the
//! same arithmetic, in the same order where it matters, so that the engine flies RotorPy's
//! own dynamics at hundreds of times real time:
//!
//! - [`multirotor`]: `Multirotor._s_dot_fn` and `compute_body_wrench` (rigid body, rotor
//!   thrust and yaw moment, parasitic drag, rotor drag, induced inflow, translational lift,
//!   blade flapping, motor lag), and the engine's fixed-step RK4 of it;
//! - [`se3`]: `SE3Control.update` (the commanded rotor speeds);
//! - [`sensors`]: `Imu.measurement` and `MotionCapture.measurement`, their white noise from
//!   standard normals the caller supplies (the engine draws them from numpy's legacy global
//!   generator in RotorPy's order, so both engines see the same noise).
//!
//! Every number comes from RotorPy's own objects (`Multirotor`, `SE3Control`, `Imu`,
//! `MotionCapture` built from the vehicle's `quad_params`), read on the Python side;
//! `tests/test_rotorpy_compiled.py` checks each function against RotorPy's at random states,
//! and whole flights against the Python engine.
//!
//! **Frames: RotorPy's**, not ours: world z up, body FLU, quaternions `[x, y, z, w]` (scipy's
//! order) body to world, rates in the body frame, rotor speeds rad/s, gravity `[0, 0, -g]`.
//! The conversion to NED/FRD is the engine's (`imuguard_py`'s `rotorpy.rs`), at the edge.
//!
//! The engine's flight-software parts, which RotorPy lacks (the attitude fusion, the motion
//! capture's transport delay), are in [`onboard`], in NED/FRD.

pub mod multirotor;
pub mod onboard;
pub mod se3;
pub mod sensors;
#[cfg(test)]
mod tests;

/// A 3-vector, f64.
pub type V3 = [f64; 3];
/// A 3 x 3 matrix, rows.
pub type M3 = [[f64; 3]; 3];

/// RotorPy's rotors of a quadrotor.
pub const ROTORS: usize = 4;

/// RotorPy's packed state (`Multirotor._pack_state`): `x` 0..3 (m), `v` 3..6 (m/s), `q` 6..10
/// (`[x, y, z, w]`), `w` 10..13 (rad/s, body), `wind` 13..16 (m/s), rotor speeds 16..20 (rad/s).
pub const NSTATE: usize = 16 + ROTORS;
/// One packed state.
pub type State = [f64; NSTATE];

/// Index of the quaternion in [`State`].
pub const Q: usize = 6;
/// Index of the body rates in [`State`].
pub const W: usize = 10;
/// Index of the wind in [`State`].
pub const WIND: usize = 13;
/// Index of the first rotor speed in [`State`].
pub const ROTOR: usize = 16;

pub(crate) fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

pub(crate) fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `m @ v`.
pub(crate) fn mul(m: &M3, v: V3) -> V3 {
    [dot(m[0], v), dot(m[1], v), dot(m[2], v)]
}

/// `m.T @ v`.
pub(crate) fn mul_t(m: &M3, v: V3) -> V3 {
    [
        m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
        m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
        m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
    ]
}

/// `(v[0]**2 + v[1]**2 + v[2]**2)**0.5` (RotorPy's `_norm`).
pub(crate) fn norm(v: V3) -> f64 {
    dot(v, v).sqrt()
}

/// scipy's `Rotation.from_quat(q).as_matrix()` for `q = [x, y, z, w]`: `q` normalised
/// first (scipy does), then the matrix, body to world.
pub fn matrix_of_quat(q: [f64; 4]) -> M3 {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let (x, y, z, w) = (q[0] / n, q[1] / n, q[2] / n, q[3] / n);
    let (x2, y2, z2, w2) = (x * x, y * y, z * z, w * w);
    let (xy, zw, xz, yw, yz, xw) = (x * y, z * w, x * z, y * w, y * z, x * w);
    [
        [x2 - y2 - z2 + w2, 2.0 * (xy - zw), 2.0 * (xz + yw)],
        [2.0 * (xy + zw), -x2 + y2 - z2 + w2, 2.0 * (yz - xw)],
        [2.0 * (xz - yw), 2.0 * (yz + xw), -x2 - y2 + z2 + w2],
    ]
}

/// The quaternion (`[x, y, z, w]`) of a state.
pub fn quat(s: &State) -> [f64; 4] {
    [s[Q], s[Q + 1], s[Q + 2], s[Q + 3]]
}

/// Three values of `s` from `at`.
pub fn three(s: &[f64], at: usize) -> V3 {
    [s[at], s[at + 1], s[at + 2]]
}

/// The rotor speeds (rad/s) of a state.
pub fn rotors(s: &State) -> [f64; ROTORS] {
    [s[ROTOR], s[ROTOR + 1], s[ROTOR + 2], s[ROTOR + 3]]
}
