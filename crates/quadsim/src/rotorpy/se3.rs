//! RotorPy's `SE3Control.update` (`rotorpy/controllers/quadrotor_control.py`), the part
//! that gives the commanded rotor speeds. RotorPy's frames; SI.

use super::{add, cross, dot, matrix_of_quat, mul, norm, sub, V3};
use super::{M3, ROTORS};

/// The controller's gains and the vehicle numbers it uses, as its `SE3Control` holds them.
#[derive(Clone, Debug, PartialEq)]
pub struct Gains {
    /// `mass`, kg; `inertia`, kg m^2; `g`, m/s^2.
    pub mass: f64,
    pub inertia: M3,
    pub g: f64,
    /// `kp_pos` (1/s^2), `kd_pos` (1/s), per world axis.
    pub kp_pos: V3,
    pub kd_pos: V3,
    /// `kp_att` (1/s^2), `kd_att` (1/s).
    pub kp_att: f64,
    pub kd_att: f64,
    /// `TM_to_f`: thrust and moments to rotor thrusts (RotorPy's `inv(f_to_TM)`).
    pub tm_to_f: [[f64; 4]; ROTORS],
    /// `k_eta`, N/(rad/s)^2.
    pub k_eta: f64,
}

/// The state the controller is given (RotorPy's dict `x`, `v`, `q`, `w`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    pub x: V3,
    pub v: V3,
    /// `[x, y, z, w]`, body to world.
    pub q: [f64; 4],
    pub w: V3,
}

/// The flat outputs it tracks (`x`, `x_dot`, `x_ddot`, `yaw`, `yaw_dot`; the jerk and snap
/// are not read).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Flat {
    pub x: V3,
    pub x_dot: V3,
    pub x_ddot: V3,
    pub yaw: f64,
    pub yaw_dot: f64,
}

fn normalize(v: V3) -> V3 {
    let n = norm(v);
    [v[0] / n, v[1] / n, v[2] / n]
}

/// `update(t, state, flat_output)["cmd_motor_speeds"]`, rad/s (not clipped: RotorPy's
/// `Multirotor` clips).
pub fn update(c: &Gains, s: &Estimate, f: &Flat) -> [f64; ROTORS] {
    let pos_err = sub(s.x, f.x);
    let dpos_err = sub(s.v, f.x_dot);
    let f_des: V3 = core::array::from_fn(|k| {
        let g = if k == 2 { c.g } else { 0.0 };
        c.mass * (-c.kp_pos[k] * pos_err[k] - c.kd_pos[k] * dpos_err[k] + f.x_ddot[k] + g)
    });
    let r = matrix_of_quat(s.q);
    let b3 = [r[0][2], r[1][2], r[2][2]];
    let u1 = dot(f_des, b3);
    let b3_des = normalize(f_des);
    let c1_des = [f.yaw.cos(), f.yaw.sin(), 0.0];
    let b2_des = normalize(cross(b3_des, c1_des));
    let b1_des = cross(b2_des, b3_des);
    // R_des has the columns b1, b2, b3; S = 0.5 (R_des^T R - R^T R_des); att_err = vee(S).
    let cols = [b1_des, b2_des, b3_des];
    let rd_t_r =
        |i: usize, j: usize| cols[i][0] * r[0][j] + cols[i][1] * r[1][j] + cols[i][2] * r[2][j];
    let s_err = |i: usize, j: usize| 0.5 * (rd_t_r(i, j) - rd_t_r(j, i));
    let att_err = [-s_err(1, 2), s_err(0, 2), -s_err(0, 1)];
    let w_err = sub(s.w, [0.0, 0.0, f.yaw_dot]);
    let torque: V3 = core::array::from_fn(|k| -c.kp_att * att_err[k] - c.kd_att * w_err[k]);
    let u2 = add(mul(&c.inertia, torque), cross(s.w, mul(&c.inertia, s.w)));
    let tm = [u1, u2[0], u2[1], u2[2]];
    core::array::from_fn(|i| {
        let m = &c.tm_to_f[i];
        let thrust = m[0] * tm[0] + m[1] * tm[1] + m[2] * tm[2] + m[3] * tm[3];
        let s = thrust / c.k_eta;
        s.signum() * s.abs().sqrt()
    })
}
