//! RotorPy's `Multirotor` dynamics (`rotorpy/vehicles/multirotor.py`): `_s_dot_fn`,
//! `compute_body_wrench` (with `aero = True`, ground contact off: the engine's settings),
//! `statedot`, and the engine's fixed-step RK4 (`imuguard.rotorpy.engine._rk4`). RotorPy's
//! frames (see the module above); SI.

use super::{add, cross, matrix_of_quat, mul, mul_t, norm, quat, rotors, sub, three, State, V3};
use super::{M3, NSTATE, Q, ROTOR, ROTORS, W, WIND};

/// The parameters of one RotorPy vehicle, as its `Multirotor` holds them.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    /// `mass`, kg.
    pub mass: f64,
    /// `inertia` and `inv_inertia`, kg m^2 and its inverse (RotorPy's own `inv`).
    pub inertia: M3,
    pub inv_inertia: M3,
    /// The diagonal of `drag_matrix` (`c_Dx`, `c_Dy`, `c_Dz`), N/(m/s)^2.
    pub drag: V3,
    /// `rotor_geometry`: each rotor's hub from the centre of mass, m (body FLU).
    pub rotor_pos: [V3; ROTORS],
    /// `rotor_dir`: +1 or -1 per rotor (yaw moment `dir k_m w^2` about body z up).
    pub rotor_dir: [f64; ROTORS],
    /// `k_eta` thrust, N/(rad/s)^2; `k_m` yaw moment, N m/(rad/s)^2.
    pub k_eta: f64,
    pub k_m: f64,
    /// `k_d` rotor drag, `k_z` induced inflow, kg/rad; `k_h` translational lift, kg/m;
    /// `k_flap` flapping moment, kg m/rad.
    pub k_d: f64,
    pub k_z: f64,
    pub k_h: f64,
    pub k_flap: f64,
    /// `tau_m`: the motor's time constant, s.
    pub tau_m: f64,
    /// `rotor_speed_min`, `rotor_speed_max`, rad/s.
    pub speed_min: f64,
    pub speed_max: f64,
    /// `g`, m/s^2 (`weight = [0, 0, -mass g]`).
    pub g: f64,
}

/// `compute_body_wrench`: the total force and moment on the body, body frame, from the body
/// rates `w`, the rotor speeds and the body-frame airspeed.
pub fn body_wrench(p: &Params, w: V3, speeds: &[f64; ROTORS], air: V3) -> (V3, V3) {
    let (mut hub, mut m_force, mut m_rotor) = ([0.0; 3], [0.0; 3], [0.0; 3]);
    for i in 0..ROTORS {
        let (r, s) = (p.rotor_pos[i], speeds[i]);
        let local = add(air, cross(w, r));
        let s2 = s * s;
        // Thrust with translational lift, and rotor drag (the H force), at the hub.
        let lift = p.k_h * (local[0] * local[0] + local[1] * local[1]);
        let thrust = [0.0, 0.0, p.k_eta * s2 + lift];
        let h = [
            -s * (p.k_d * local[0]),
            -s * (p.k_d * local[1]),
            -s * (p.k_z * local[2]),
        ];
        let f = add(thrust, h);
        hub = add(hub, f);
        // The hub force's moment; the yaw moment and the flapping moment (hat(local) e3).
        m_force = add(m_force, cross(r, f));
        let k = -p.k_flap * s;
        m_rotor = add(
            m_rotor,
            [k * local[1], k * -local[0], p.rotor_dir[i] * (p.k_m * s2)],
        );
    }
    // Parasitic drag at the centre of mass.
    let drag = -norm(air);
    let d = [
        drag * p.drag[0] * air[0],
        drag * p.drag[1] * air[1],
        drag * p.drag[2] * air[2],
    ];
    (add(hub, d), add(m_force, m_rotor))
}

/// `_s_dot_fn(t, s, cmd_rotor_speeds)`: the state's derivative.
pub fn s_dot(p: &Params, s: &State, cmd: &[f64; ROTORS]) -> State {
    let q = quat(s);
    let r = matrix_of_quat(q);
    let (v, w) = (three(s, 3), three(s, W));
    let speeds = rotors(s);
    let air = mul_t(&r, sub(v, three(s, WIND)));
    let (f_body, m_body) = body_wrench(p, w, &speeds, air);
    let f = mul(&r, f_body);
    let mut d = [0.0; NSTATE];
    d[..3].copy_from_slice(&v);
    let weight = [0.0, 0.0, -p.mass * p.g];
    let a = add(weight, f);
    for k in 0..3 {
        d[3 + k] = a[k] / p.mass;
    }
    // quat_dot: 0.5 G^T w, G = [[q3, q2, -q1, -q0], [-q2, q3, q0, -q1], [q1, -q0, q3, -q2]].
    let g = [
        [q[3], q[2], -q[1], -q[0]],
        [-q[2], q[3], q[0], -q[1]],
        [q[1], -q[0], q[3], -q[2]],
    ];
    for j in 0..4 {
        d[Q + j] = 0.5 * (g[0][j] * w[0] + g[1][j] * w[1] + g[2][j] * w[2]);
    }
    let jw = mul(&p.inertia, w);
    let wd = mul(&p.inv_inertia, sub(m_body, cross(w, jw)));
    d[W..W + 3].copy_from_slice(&wd);
    // (The wind's derivative is zero: the wind is set from outside each tick.)
    for i in 0..ROTORS {
        d[ROTOR + i] = (1.0 / p.tau_m) * (cmd[i] - speeds[i]);
    }
    d
}

/// `statedot`: the linear acceleration (world) and the angular acceleration (body) at `s`
/// under `cmd`, clipped to the rotor speed range first (as RotorPy does).
pub fn accelerations(p: &Params, s: &State, cmd: &[f64; ROTORS]) -> (V3, V3) {
    let c = cmd.map(|c| c.clamp(p.speed_min, p.speed_max));
    let d = s_dot(p, s, &c);
    (three(&d, 3), three(&d, W))
}

/// One classic RK4 step of `dt` s under `cmd`, then the quaternion normalised (the engine's
/// `_rk4`).
pub fn rk4(p: &Params, s: &State, cmd: &[f64; ROTORS], dt: f64) -> State {
    let stage = |k: &State, h: f64| -> State { core::array::from_fn(|i| s[i] + h * k[i]) };
    let k1 = s_dot(p, s, cmd);
    let k2 = s_dot(p, &stage(&k1, 0.5 * dt), cmd);
    let k3 = s_dot(p, &stage(&k2, 0.5 * dt), cmd);
    let k4 = s_dot(p, &stage(&k3, dt), cmd);
    let h = dt / 6.0;
    let mut out: State =
        core::array::from_fn(|i| s[i] + h * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    let q = quat(&out);
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    for j in 0..4 {
        out[Q + j] = q[j] / n;
    }
    out
}
