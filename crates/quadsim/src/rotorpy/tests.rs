//! Invariants of the RotorPy port that need no RotorPy (the comparison with RotorPy's own
//! functions, tick by tick, is `tests/test_rotorpy_compiled.py`).

use super::multirotor::{accelerations, rk4, s_dot, Params};
use super::onboard::{wrap, Delay, Fix as DelayedFix, Fusion};
use super::se3::{update, Estimate, Flat, Gains};
use super::sensors::{product, Mocap};
use super::{matrix_of_quat, State, NSTATE, Q, ROTOR, W};

/// RotorPy's hummingbird (`rotorpy/vehicles/hummingbird_params.py`), its rotors at the
/// diagonals, spins +1 -1 +1 -1.
fn hummingbird() -> Params {
    let (ixx, iyy, izz) = (3.65e-3, 3.68e-3, 7.03e-3);
    let d = 0.17 / 2f64.sqrt();
    Params {
        mass: 0.5,
        inertia: [[ixx, 0.0, 0.0], [0.0, iyy, 0.0], [0.0, 0.0, izz]],
        inv_inertia: [
            [1.0 / ixx, 0.0, 0.0],
            [0.0, 1.0 / iyy, 0.0],
            [0.0, 0.0, 1.0 / izz],
        ],
        drag: [0.5e-2, 0.5e-2, 1e-2],
        rotor_pos: [[d, d, 0.0], [d, -d, 0.0], [-d, -d, 0.0], [-d, d, 0.0]],
        rotor_dir: [1.0, -1.0, 1.0, -1.0],
        k_eta: 5.57e-6,
        k_m: 1.36e-7,
        k_d: 1.19e-4,
        k_z: 2.32e-4,
        k_h: 3.39e-3,
        k_flap: 0.0,
        tau_m: 0.005,
        speed_min: 0.0,
        speed_max: 1500.0,
        g: 9.81,
    }
}

fn hover_speed(p: &Params) -> f64 {
    (p.mass * p.g / (4.0 * p.k_eta)).sqrt()
}

/// Level, at rest, 1 m up, rotors at `speed`.
fn level(speed: f64) -> State {
    let mut s = [0.0; NSTATE];
    s[2] = 1.0;
    s[Q + 3] = 1.0;
    for i in 0..4 {
        s[ROTOR + i] = speed;
    }
    s
}

#[test]
fn hover_is_an_equilibrium_and_more_thrust_climbs() {
    let p = hummingbird();
    let w = hover_speed(&p);
    let d = s_dot(&p, &level(w), &[w; 4]);
    for (k, v) in d.iter().enumerate() {
        assert!(v.abs() < 1e-12, "state {k}: {v}");
    }
    // Faster rotors push up (world z up), the rotor speeds follow their command.
    let d = s_dot(&p, &level(1.01 * w), &[1.1 * w; 4]);
    assert!(d[5] > 0.1 && d[3].abs() < 1e-12 && d[4].abs() < 1e-12);
    assert!((d[ROTOR] - 0.09 * w / p.tau_m).abs() < 1e-9 * w / p.tau_m);
}

#[test]
fn the_yaw_moment_follows_the_spin_and_a_roll_follows_the_rotor_pair() {
    let p = hummingbird();
    let w = hover_speed(&p);
    // The +1 rotors faster: the yaw moment +dir k_m w^2 about z up.
    let d = s_dot(&p, &level(w), &[w; 4]);
    let mut s = level(w);
    s[ROTOR] = 1.1 * w;
    s[ROTOR + 2] = 1.1 * w;
    let e = s_dot(&p, &s, &[w; 4]);
    assert!(e[W + 2] > 1.0 && d[W + 2].abs() < 1e-12);
    // The two rotors at y > 0 (r1, r4) faster: a roll about x, positive (y left, z up).
    let mut s = level(w);
    s[ROTOR] = 1.1 * w;
    s[ROTOR + 3] = 1.1 * w;
    let e = s_dot(&p, &s, &[w; 4]);
    assert!(e[W] > 1.0 && e[W + 1].abs() < 1e-9, "{:?}", &e[W..W + 3]);
}

#[test]
fn airspeed_drags_and_the_quaternion_stays_a_unit_one() {
    let p = hummingbird();
    let w = hover_speed(&p);
    let mut s = level(w);
    s[3] = 2.0; // flying +x in still air: drag along -x
    let d = s_dot(&p, &s, &[w; 4]);
    assert!(d[3] < -0.05, "{}", d[3]);
    // Wind from +x on a vehicle at rest: pushed along +x.
    let mut s = level(w);
    s[13] = 2.0;
    assert!(s_dot(&p, &s, &[w; 4])[3] > 0.05);
    let mut s = level(w);
    s[W] = 3.0;
    s[W + 1] = -2.0;
    s[W + 2] = 1.0;
    for _ in 0..500 {
        s = rk4(&p, &s, &[w; 4], 1e-3);
    }
    let n: f64 = s[Q..Q + 4].iter().map(|v| v * v).sum();
    assert!((n - 1.0).abs() < 1e-12);
    // The accelerations clip the command to the rotor range first.
    let (a, _) = accelerations(&p, &level(w), &[1e9; 4]);
    let (b, _) = accelerations(&p, &level(w), &[p.speed_max; 4]);
    assert_eq!(a, b);
}

#[test]
fn the_attitude_noise_and_products_are_rotations() {
    let (a, b) = ([0.1, -0.2, 0.3, 0.9], [-0.3, 0.1, 0.2, 0.8]);
    let n = |q: [f64; 4]| {
        let m = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        q.map(|v| v / m)
    };
    let (a, b) = (n(a), n(b));
    let ab = matrix_of_quat(product(a, b));
    let (ma, mb) = (matrix_of_quat(a), matrix_of_quat(b));
    for i in 0..3 {
        for j in 0..3 {
            let m: f64 = (0..3).map(|k| ma[i][k] * mb[k][j]).sum();
            assert!((ab[i][j] - m).abs() < 1e-12);
        }
    }
    // Without noise the fix is the state; with it, the attitude moves by atan(|dphi|).
    let quiet = Mocap {
        rate_scale: 5.0,
        pos_density: [0.0; 3],
        vel_density: [0.0; 3],
        att_density: [0.0; 3],
        rate_density: [0.0; 3],
    };
    let mut s = level(0.0);
    s[Q..Q + 4].copy_from_slice(&[0.0, 0.0, 0.6, 0.8]);
    let f = quiet.measurement(&s, &mut || 1.0);
    assert_eq!(f.x, [0.0, 0.0, 1.0]);
    for (a, b) in f.q.iter().zip([0.0, 0.0, 0.6, 0.8]) {
        assert!((a - b).abs() < 1e-15);
    }
    let noisy = Mocap {
        att_density: [0.0, 0.0, 0.01],
        ..quiet
    };
    let f = noisy.measurement(&level(0.0), &mut || 1.0);
    let angle = 2.0 * f.q[2].atan2(f.q[3]);
    assert!((angle - (0.05f64).atan()).abs() < 1e-12, "{angle}");
}

fn gains(p: &Params) -> Gains {
    // TM_to_f of a symmetric X: the inverse of RotorPy's f_to_TM (rows 1, y, -x, k dir).
    let k = p.k_m / p.k_eta;
    let mut f_to_tm = [[0.0; 4]; 4];
    for i in 0..4 {
        let r = p.rotor_pos[i];
        f_to_tm[0][i] = 1.0;
        f_to_tm[1][i] = r[1];
        f_to_tm[2][i] = -r[0];
        f_to_tm[3][i] = k * p.rotor_dir[i];
    }
    let mut tm_to_f = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            // (Orthogonal rows: the inverse is the transpose over the rows' squared norms.)
            let norm2: f64 = f_to_tm[j].iter().map(|v| v * v).sum();
            tm_to_f[i][j] = f_to_tm[j][i] / norm2;
        }
    }
    Gains {
        mass: p.mass,
        inertia: p.inertia,
        g: p.g,
        kp_pos: [6.5, 6.5, 15.0],
        kd_pos: [4.0, 4.0, 9.0],
        kp_att: 544.0,
        kd_att: 46.64,
        tm_to_f,
        k_eta: p.k_eta,
    }
}

#[test]
fn the_controller_holds_hover_and_answers_an_offset() {
    let p = hummingbird();
    let c = gains(&p);
    let at = Estimate {
        x: [0.0, 0.0, 1.0],
        v: [0.0; 3],
        q: [0.0, 0.0, 0.0, 1.0],
        w: [0.0; 3],
    };
    let flat = Flat {
        x: [0.0, 0.0, 1.0],
        x_dot: [0.0; 3],
        x_ddot: [0.0; 3],
        yaw: 0.0,
        yaw_dot: 0.0,
    };
    let w = update(&c, &at, &flat);
    for v in w {
        assert!((v - hover_speed(&p)).abs() < 1e-9 * v, "{w:?}");
    }
    // Below the reference: all four faster.
    let low = Estimate {
        x: [0.0, 0.0, 0.9],
        ..at
    };
    assert!(update(&c, &low, &flat)
        .iter()
        .all(|&v| v > hover_speed(&p) * 1.01));
    // Rolled right (about +x): the rotors on the left (y > 0: r1, r4) slow down.
    let h = (0.1f64 / 2.0).sin();
    let rolled = Estimate {
        q: [h, 0.0, 0.0, (1.0 - h * h).sqrt()],
        ..at
    };
    let w = update(&c, &rolled, &flat);
    assert!(w[0] < w[1] && w[3] < w[2], "{w:?}");
    // (And the closed loop flown on the port holds hover from a level start.)
    let mut s = level(hover_speed(&p));
    for _ in 0..2000 {
        let est = Estimate {
            x: [s[0], s[1], s[2]],
            v: [s[3], s[4], s[5]],
            q: [s[Q], s[Q + 1], s[Q + 2], s[Q + 3]],
            w: [s[W], s[W + 1], s[W + 2]],
        };
        let cmd = update(&c, &est, &flat).map(|v| v.clamp(p.speed_min, p.speed_max));
        s = rk4(&p, &s, &cmd, 1e-3);
    }
    assert!(
        (s[2] - 1.0).abs() < 1e-3 && s[0].abs() < 1e-3,
        "{:?}",
        &s[..3]
    );
}

#[test]
fn fusion_delay_and_wrap() {
    for a in [-7.0, -3.2, 0.0, 3.1, 3.2, 9.0] {
        let w = wrap(a);
        assert!((-std::f64::consts::PI..std::f64::consts::PI).contains(&w));
        let turns = (a - w) / std::f64::consts::TAU;
        assert!((turns - turns.round()).abs() < 1e-12);
    }
    // At rest, level, the fusion stays level; tilted accelerometer readings pull it over.
    let mut f = Fusion::default();
    for _ in 0..100 {
        f.step([0.0; 3], [0.0, 0.0, -9.81], Some(0.0), 1e-3);
    }
    assert_eq!(f.e, [0.0; 3]);
    let (s, c) = (0.2f64.sin(), 0.2f64.cos());
    for _ in 0..8000 {
        f.step([0.0; 3], [0.0, -9.81 * s, -9.81 * c], Some(0.5), 1e-3);
    }
    assert!(
        (f.e[0] - 0.2).abs() < 1e-3 && (f.e[2] - 0.5).abs() < 1e-3,
        "{:?}",
        f.e
    );
    // The delay hands over the last fix due, none before its time.
    let mut d = Delay::default();
    let fix = |t: f64| DelayedFix {
        deliver: t + 0.025,
        time: t,
        position: [t; 3],
        velocity: [0.0; 3],
        yaw: 0.0,
    };
    d.push(fix(0.0));
    d.push(fix(0.02));
    assert_eq!(d.due(0.024), None);
    assert_eq!(d.due(0.025).map(|f| f.time), Some(0.0));
    d.push(fix(0.04));
    assert_eq!(d.due(0.07).map(|f| f.time), Some(0.04));
    assert_eq!(d.due(1.0), None);
}

#[test]
fn the_vector_helpers() {
    use super::{add, cross, dot, mul, mul_t, norm, sub};
    let (a, b) = ([1.0, 2.0, 3.0], [4.0, -5.0, 6.0]);
    assert_eq!(
        (add(a, b), sub(a, b)),
        ([5.0, -3.0, 9.0], [-3.0, 7.0, -3.0])
    );
    assert_eq!(dot(a, b), 12.0);
    assert_eq!(cross(a, b), [27.0, 6.0, -13.0]);
    assert_eq!(norm([3.0, 4.0, 12.0]), 13.0);
    let m = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 10.0]];
    assert_eq!(mul(&m, [1.0, -1.0, 2.0]), [5.0, 11.0, 19.0]);
    assert_eq!(mul_t(&m, [1.0, -1.0, 2.0]), [11.0, 13.0, 17.0]);
    // scipy normalises first: any scale of a quaternion is the same rotation, orthonormal.
    let r = matrix_of_quat([0.2, -0.4, 0.6, 1.6]);
    assert_eq!(r, matrix_of_quat([0.1, -0.2, 0.3, 0.8]));
    for i in 0..3 {
        for j in 0..3 {
            let d: f64 = (0..3).map(|k| r[k][i] * r[k][j]).sum();
            assert!((d - (i == j) as u8 as f64).abs() < 1e-12);
        }
    }
    // Body to world: the body's x axis of a yaw by 90 deg points along world y.
    let h = std::f64::consts::FRAC_PI_4;
    assert!(
        (mul(
            &matrix_of_quat([0.0, 0.0, h.sin(), h.cos()]),
            [1.0, 0.0, 0.0]
        )[1] - 1.0)
            .abs()
            < 1e-15
    );
}

#[test]
fn the_dynamics_turn_with_the_world() {
    // A state flying, turning, in wind, its rotors uneven; the same state yawed by psi about
    // world z: the world-frame derivatives turn by psi, the body-frame ones do not.
    let p = hummingbird();
    let w = hover_speed(&p);
    let n = (0.1f64 * 0.1 + 0.2 * 0.2 + 0.05 * 0.05 + 0.97 * 0.97).sqrt();
    let q = [0.1 / n, -0.2 / n, 0.05 / n, 0.97 / n];
    let mut s = level(w);
    s[3..6].copy_from_slice(&[1.5, -0.7, 0.4]);
    s[Q..Q + 4].copy_from_slice(&q);
    s[W..W + 3].copy_from_slice(&[0.5, -1.0, 0.3]);
    s[13..16].copy_from_slice(&[-0.8, 0.3, 0.1]);
    for (i, k) in [0.9, 1.05, 1.1, 0.95].iter().enumerate() {
        s[ROTOR + i] = k * w;
    }
    let psi = 0.7f64;
    let (c, sn) = (psi.cos(), psi.sin());
    let turn = |v: [f64; 3]| [c * v[0] - sn * v[1], sn * v[0] + c * v[1], v[2]];
    let mut t = s;
    let qz = [0.0, 0.0, (psi / 2.0).sin(), (psi / 2.0).cos()];
    t[Q..Q + 4].copy_from_slice(&product(qz, q));
    t[3..6].copy_from_slice(&turn([s[3], s[4], s[5]]));
    t[13..16].copy_from_slice(&turn([s[13], s[14], s[15]]));
    let cmd = [w, 1.2 * w, 0.8 * w, w];
    let (ds, dt) = (s_dot(&p, &s, &cmd), s_dot(&p, &t, &cmd));
    let v = turn([ds[3], ds[4], ds[5]]);
    for k in 0..3 {
        assert!(
            (dt[3 + k] - v[k]).abs() < 1e-12,
            "v_dot {k}: {} {}",
            dt[3 + k],
            v[k]
        );
        assert!((dt[W + k] - ds[W + k]).abs() < 1e-10, "w_dot {k}");
    }
    for i in 0..4 {
        assert_eq!(dt[ROTOR + i], ds[ROTOR + i]);
    }
    assert!(
        ds[3].abs() > 0.1 && ds[W].abs() > 0.1,
        "a state that moves: {ds:?}"
    );
}
