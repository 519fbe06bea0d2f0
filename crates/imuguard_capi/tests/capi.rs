//! The C ABI on the host: status codes, NULLs, bad configurations, uninitialised storage,
//! non-finite frames, and agreement with the Rust guard.

use core::ptr::{null, null_mut};
use imuguard::*;
use imuguard_core::guard::fresh;

fn setup() -> (Box<ImuguardStorage>, ImuguardParams, ImuguardConfig) {
    let s = Box::new(ImuguardStorage {
        opaque: [0xA5A5_A5A5_A5A5_A5A5; IMUGUARD_STORAGE_WORDS],
    });
    let mut p = unsafe { core::mem::zeroed::<ImuguardParams>() };
    let mut c = unsafe { core::mem::zeroed::<ImuguardConfig>() };
    unsafe {
        assert_eq!(imuguard_params_paper(&mut p), IMUGUARD_OK);
        assert_eq!(imuguard_config_default(&mut c), IMUGUARD_OK);
    }
    (s, p, c)
}

fn frame(k: u32, hover: f32) -> ImuguardFrame {
    ImuguardFrame {
        t_us: k * 1000,
        gyro: [0.0; 3],
        accel: [0.0, 0.0, -9.8],
        attitude: [0.0; 3],
        heading: 0.0,
        position: [0.0, 0.0, -1.0],
        position_time_us: (k * 1000).wrapping_sub(25_000),
        velocity: [0.0; 3],
        fresh: fresh::GYRO
            | fresh::ACCEL
            | fresh::ATTITUDE
            | if k.is_multiple_of(10) {
                fresh::HEADING
            } else {
                0
            }
            | if k.is_multiple_of(20) {
                fresh::POSITION
            } else {
                0
            },
        u_prev: [hover; 8],
    }
}

#[test]
fn init_step_reset_and_status_codes() {
    let (mut s, p, c) = setup();
    let mut out = unsafe { core::mem::zeroed::<ImuguardOutput>() };
    unsafe {
        // Not initialised (the storage holds garbage): detected, out untouched.
        assert_eq!(
            imuguard_step(&mut *s, &frame(1, 0.6), &mut out),
            IMUGUARD_ERR_NOT_INITIALISED
        );
        assert_eq!(imuguard_reset(&mut *s), IMUGUARD_ERR_NOT_INITIALISED);
        assert_eq!(imuguard_init(&mut *s, &p, &c), IMUGUARD_OK);
        assert!(imuguard_state_bytes() <= IMUGUARD_STORAGE_BYTES);
        let hover = (p.mass * p.gravity / (4.0 * p.thrust_coeff)).sqrt();
        for k in 1..=1500 {
            assert_eq!(
                imuguard_step(&mut *s, &frame(k, hover), &mut out),
                IMUGUARD_OK
            );
        }
        assert_eq!(out.state, DetectionState::Nominal);
        assert_eq!(out.source, FeedbackSource::Imu);
        // NULLs.
        assert_eq!(
            imuguard_step(null_mut(), &frame(1, hover), &mut out),
            IMUGUARD_ERR_NULL
        );
        assert_eq!(imuguard_step(&mut *s, null(), &mut out), IMUGUARD_ERR_NULL);
        assert_eq!(
            imuguard_step(&mut *s, &frame(1, hover), null_mut()),
            IMUGUARD_ERR_NULL
        );
        assert_eq!(imuguard_init(null_mut(), &p, &c), IMUGUARD_ERR_NULL);
        assert_eq!(imuguard_init(&mut *s, null(), &c), IMUGUARD_ERR_NULL);
        assert_eq!(imuguard_params_paper(null_mut()), IMUGUARD_ERR_NULL);
        assert_eq!(imuguard_config_default(null_mut()), IMUGUARD_ERR_NULL);
        // Non-finite input: a fault, the output still valid and finite.
        let mut f = frame(1501, hover);
        f.gyro[1] = f32::NAN;
        f.u_prev[0] = f32::INFINITY;
        assert_eq!(imuguard_step(&mut *s, &f, &mut out), IMUGUARD_INPUT_FAULT);
        assert_eq!(out.faults, fresh::GYRO | IMUGUARD_FAULT_MOTORS);
        assert!(out.feedback.attitude.iter().all(|v| v.is_finite()));
        // Events.
        let (mut a, mut da, mut b, mut db) = (7u32, 7u8, 7u32, 7u8);
        assert_eq!(
            imuguard_events(&mut *s, &mut a, &mut da, &mut b, &mut db),
            IMUGUARD_OK
        );
        assert_eq!((da, db), (0, 0));
        assert_eq!(
            imuguard_events(&mut *s, null_mut(), &mut da, &mut b, &mut db),
            IMUGUARD_ERR_NULL
        );
        assert_eq!(imuguard_reset(&mut *s), IMUGUARD_OK);
        imuguard_step(&mut *s, &frame(1, hover), &mut out);
        assert_eq!(out.state, DetectionState::Warmup);
    }
}

#[test]
fn a_bad_configuration_is_an_error_and_leaves_the_storage_as_it_was() {
    let (mut s, p, c) = setup();
    let (mut reference, _, _) = setup();
    let mut want = unsafe { core::mem::zeroed::<ImuguardOutput>() };
    let mut out = unsafe { core::mem::zeroed::<ImuguardOutput>() };
    type Edit = Box<dyn Fn(&mut ImuguardParams, &mut ImuguardConfig)>;
    let cases: Vec<Edit> = vec![
        Box::new(|p, _| p.mass = f32::NAN),
        Box::new(|p, _| p.jz = -1.0),
        Box::new(|p, _| p.layout = 9),
        Box::new(|_, c| c.detector = 7),
        Box::new(|_, c| c.recovery_mode = 7),
        Box::new(|_, c| c.fdi = 2),
        Box::new(|_, c| c.threshold[4] = f32::INFINITY),
        Box::new(|_, c| c.nominal[0] = 0.0),
        Box::new(|_, c| c.persist = 0),
        Box::new(|_, c| c.heading_drift_nominal = 0.0),
        Box::new(|_, c| c.heading_drift_threshold = f32::NAN),
        Box::new(|_, c| c.ins_gain[2] = f32::INFINITY),
        Box::new(|_, c| c.ins_innovation_var = 0.0),
        Box::new(|_, c| c.ins_fix_dt = 1.5),
        Box::new(|_, c| c.ins_threshold[1] = -1.0),
        Box::new(|_, c| c.dt = 0.0),
    ];
    for (i, edit) in cases.iter().enumerate() {
        let (mut p2, mut c2) = (p, c);
        edit(&mut p2, &mut c2);
        unsafe {
            // A running guard keeps running, bit for bit as one that never saw the call.
            assert_eq!(imuguard_init(&mut *s, &p, &c), IMUGUARD_OK);
            assert_eq!(imuguard_init(&mut *reference, &p, &c), IMUGUARD_OK);
            for k in 0..30 {
                imuguard_step(&mut *s, &frame(k, 0.6), &mut out);
                imuguard_step(&mut *reference, &frame(k, 0.6), &mut want);
            }
            assert_eq!(
                imuguard_init(&mut *s, &p2, &c2),
                IMUGUARD_ERR_CONFIG,
                "case {i}"
            );
            for k in 30..60 {
                assert_eq!(
                    imuguard_step(&mut *s, &frame(k, 0.6), &mut out),
                    imuguard_step(&mut *reference, &frame(k, 0.6), &mut want),
                    "case {i}"
                );
                assert_eq!(format!("{out:?}"), format!("{want:?}"), "case {i}");
            }
            // Storage that held no guard still holds none.
            let mut blank = Box::new(ImuguardStorage {
                opaque: [0; IMUGUARD_STORAGE_WORDS],
            });
            assert_eq!(imuguard_init(&mut *blank, &p2, &c2), IMUGUARD_ERR_CONFIG);
            assert_eq!(
                imuguard_step(&mut *blank, &frame(1, 0.6), &mut out),
                IMUGUARD_ERR_NOT_INITIALISED,
                "case {i}"
            );
        }
    }
}

#[test]
fn the_c_abi_gives_the_rust_guards_outputs() {
    let (mut s, p, c) = setup();
    let params = p.to_vehicle_params().unwrap();
    let cfg = imuguard_core::GuardConfig {
        detector: imuguard_core::DetectorConfig {
            nominal: c.nominal,
            threshold: c.threshold,
            chatter_band: c.chatter_band,
            ..Default::default()
        },
        ..imuguard_core::GuardConfig::improved(1e-3, Default::default())
    };
    let mut g = imuguard_core::DefaultGuard::new(params, cfg).unwrap();
    let mut out = unsafe { core::mem::zeroed::<ImuguardOutput>() };
    unsafe { assert_eq!(imuguard_init(&mut *s, &p, &c), IMUGUARD_OK) };
    let hover = params.hover_command();
    for k in 1..=3000u32 {
        let mut f = frame(k, hover);
        if k > 2000 {
            f.gyro[1] = 0.5; // a gyro bias: the IMU is isolated and the recovery takes over
        }
        let r = g.step(&f);
        unsafe { imuguard_step(&mut *s, &f, &mut out) };
        assert_eq!(r, out, "tick {k}");
    }
    assert_eq!(out.isolated, Sensor::Imu);
    assert_eq!(out.source, FeedbackSource::Recovery);
}

#[test]
fn paper_params_are_the_paper_preset() {
    let toml = include_str!("../../../python/imuguard/vehicles/presets/paper.toml");
    let get = |name: &str| -> f32 {
        let line = toml
            .lines()
            .find(|l| l.starts_with(&format!("{name} = ")))
            .unwrap_or_else(|| panic!("{name}"));
        let v = line.split('=').nth(1).unwrap().split('#').next().unwrap();
        v.trim().parse().unwrap()
    };
    let p = IMUGUARD_PAPER_PARAMS;
    for (name, v) in [
        ("mass", p.mass),
        ("jx", p.jx),
        ("jy", p.jy),
        ("jz", p.jz),
        ("arm_length", p.arm_length),
        ("thrust_coeff", p.thrust_coeff),
        ("drag_torque_coeff", p.drag_torque_coeff),
        ("motor_time_constant", p.motor_time_constant),
        ("linear_drag", p.linear_drag),
        ("rotational_drag", p.rotational_drag),
    ] {
        assert_eq!(get(name), v, "{name}");
    }
    assert!(toml.contains("layout = \"x\""));
}

#[test]
fn default_thresholds_are_the_paper_presets() {
    let toml = include_str!("../../../python/imuguard/vehicles/presets/paper.toml");
    let read = |name: &str| -> Vec<f32> {
        let line = toml
            .lines()
            .find(|l| l.starts_with(&format!("{name} = [")))
            .unwrap();
        let inner = &line[line.find('[').unwrap() + 1..line.find(']').unwrap()];
        inner
            .split(',')
            .map(|v| v.trim().parse().unwrap())
            .collect()
    };
    let mut c = unsafe { core::mem::zeroed::<ImuguardConfig>() };
    unsafe { imuguard_config_default(&mut c) };
    assert_eq!(read("nominal"), c.nominal.to_vec());
    assert_eq!(read("threshold"), c.threshold.to_vec());
    assert_eq!(read("chatter_band"), c.chatter_band.to_vec());
    let one = |name: &str| -> f32 {
        let line = toml
            .lines()
            .find(|l| l.starts_with(&format!("{name} = ")))
            .unwrap();
        let v = line.split('=').nth(1).unwrap().split('#').next().unwrap();
        v.trim().parse().unwrap()
    };
    assert_eq!(one("heading_drift_nominal"), c.heading_drift_nominal);
    assert_eq!(one("heading_drift_threshold"), c.heading_drift_threshold);
    assert_eq!(one("cross_persist"), c.cross_persist as f32);
    assert_eq!(one("cross_impulse"), c.cross_impulse as f32);
}

/// The ABI's numbers, written out by hand (a firmware build compiled against an older header
/// relies on them): a change here is a breaking change of the C interface.
#[test]
fn the_abi_numbers_are_the_published_ones() {
    assert_eq!(
        [
            IMUGUARD_OK,
            IMUGUARD_INPUT_FAULT,
            IMUGUARD_ERR_NULL,
            IMUGUARD_ERR_CONFIG,
            IMUGUARD_ERR_NOT_INITIALISED
        ],
        [0, 1, -1, -2, -3]
    );
    assert_eq!(
        (IMUGUARD_STORAGE_BYTES, IMUGUARD_STORAGE_WORDS),
        (4352, 544)
    );
    assert_eq!(
        core::mem::size_of::<ImuguardStorage>(),
        IMUGUARD_STORAGE_BYTES
    );
    assert_eq!(
        [
            IMUGUARD_FRESH_GYRO,
            IMUGUARD_FRESH_ACCEL,
            IMUGUARD_FRESH_ATTITUDE,
            IMUGUARD_FRESH_HEADING,
            IMUGUARD_FRESH_POSITION
        ],
        [1, 2, 4, 8, 16]
    );
    assert_eq!(
        [
            IMUGUARD_GROUP_POSITION,
            IMUGUARD_GROUP_ROLL_PITCH,
            IMUGUARD_GROUP_HEADING,
            IMUGUARD_GROUP_RATES,
            IMUGUARD_GROUP_CROSS,
            IMUGUARD_GROUPS
        ],
        [0, 1, 2, 3, 4, 5]
    );
    assert_eq!(
        [
            IMUGUARD_DETECTOR_INNOVATION,
            IMUGUARD_DETECTOR_PAPER,
            IMUGUARD_DETECTOR_RESIDUAL_ONLY
        ],
        [0, 1, 2]
    );
    assert_eq!(
        [IMUGUARD_RECOVERY_PAPER, IMUGUARD_RECOVERY_OBSERVER],
        [0, 1]
    );
    assert_eq!([IMUGUARD_LAYOUT_QUAD_X, IMUGUARD_LAYOUT_QUAD_PLUS], [0, 1]);
    assert_eq!(
        [Sensor::None, Sensor::Imu, Sensor::Position, Sensor::Compass].map(|s| s as u8),
        [0, 1, 2, 3]
    );
    assert_eq!(
        [
            FeedbackSource::Imu,
            FeedbackSource::Recovery,
            FeedbackSource::Held
        ]
        .map(|s| s as u8),
        [0, 1, 2]
    );
    // The state fits the storage, and is the guard's (not an empty shell).
    let n = imuguard_state_bytes();
    assert!(n <= IMUGUARD_STORAGE_BYTES);
    assert!(
        n >= core::mem::size_of::<imuguard_core::DefaultGuard>() + 4,
        "{n}"
    );
}

/// The core configuration each C setting stands for, written out independently of `to_core`.
fn expected(
    c: &ImuguardConfig,
    kind: imuguard_core::DetectorKind,
    mode: imuguard_core::RecoveryMode,
) -> (svsf_core::VehicleParams, imuguard_core::GuardConfig) {
    let params = svsf_core::VehicleParams {
        mass: 0.125,
        jx: 6.0e-5,
        jy: 6.5e-5,
        jz: 1.02e-4,
        arm_length: 0.05,
        thrust_coeff: 0.8,
        drag_torque_coeff: 0.0064,
        motor_time_constant: 0.02,
        linear_drag: 0.046,
        rotational_drag: 1e-4,
        gravity: 9.80665,
        layout: svsf_core::MotorLayout::QuadX,
        custom: Default::default(),
    };
    let mut svsf = svsf_core::SvsfConfig::paper(c.dt);
    svsf.gamma = c.svsf_gamma;
    svsf.boundary = c.svsf_boundary;
    // The window in ticks of dt (the paper's 20 ms: 20 at 1 kHz, 8 at 400 Hz).
    svsf.residual_window = (c.svsf_window_s / c.dt).round() as usize;
    svsf.chattering.forgetting = c.chatter_forgetting;
    svsf.chattering.enabled = c.chattering != 0;
    let cfg = imuguard_core::GuardConfig {
        svsf,
        detector: imuguard_core::DetectorConfig {
            kind,
            nominal: c.nominal,
            threshold: c.threshold,
            chatter_band: c.chatter_band,
            persist: c.persist,
            release: c.release,
            confirm: c.confirm,
            imu_confirm: c.imu_confirm,
            actuator_window: c.actuator_window,
            warmup: c.warmup,
            heading_drift_nominal: c.heading_drift_nominal,
            heading_drift_threshold: c.heading_drift_threshold,
            cross_persist: c.cross_persist,
            cross_impulse: c.cross_impulse,
            ins_gain: c.ins_gain,
            ins_innovation_var: c.ins_innovation_var,
            ins_fix_dt: c.ins_fix_dt,
            ins_threshold: c.ins_threshold,
        },
        recovery: imuguard_core::RecoveryConfig {
            dt: c.dt,
            ..Default::default()
        },
        recovery_mode: mode,
        fdi: c.fdi != 0,
        recover: c.recover != 0,
    };
    (params, cfg)
}

#[test]
fn each_c_setting_maps_to_the_core_setting_it_names() {
    use imuguard_core::{DetectorKind as K, RecoveryMode as M};
    let (_, p, c0) = setup();
    // The default configuration is the documented one: innovation, observer, FDI and
    // recovery on, chattering off, 1 kHz, the paper preset's thresholds.
    assert_eq!(
        (
            c0.dt,
            c0.detector,
            c0.recovery_mode,
            c0.fdi,
            c0.recover,
            c0.chattering
        ),
        (1e-3, 0, 1, 1, 1, 0)
    );
    assert_eq!(
        (
            c0.persist,
            c0.release,
            c0.confirm,
            c0.imu_confirm,
            c0.actuator_window,
            c0.warmup
        ),
        (3, 200, 50, 0, 20, 1000)
    );
    // The estimator's settings are the paper's.
    assert_eq!(
        (
            c0.svsf_gamma,
            c0.svsf_boundary,
            c0.svsf_window_s,
            c0.chatter_forgetting
        ),
        ([0.1; 12], [0.0; 12], 0.02, 0.998)
    );
    // The INS step test is off by default (the core's defaults).
    let d = imuguard_core::DetectorConfig::default();
    assert_eq!(
        (
            c0.ins_gain,
            c0.ins_innovation_var,
            c0.ins_fix_dt,
            c0.ins_threshold
        ),
        (d.ins_gain, d.ins_innovation_var, d.ins_fix_dt, [1e30; 2])
    );
    for (code, kind) in [(0u8, K::Innovation), (1, K::Paper), (2, K::ResidualOnly)] {
        for (rcode, mode) in [(0u8, M::Paper), (1, M::Observer)] {
            for flags in 0..8u8 {
                let mut c = c0;
                c.detector = code;
                c.recovery_mode = rcode;
                c.fdi = flags & 1;
                c.recover = (flags >> 1) & 1;
                c.chattering = (flags >> 2) & 1;
                c.dt = 2.5e-3;
                c.persist = 7;
                c.release = 11;
                c.confirm = 13;
                c.imu_confirm = 15;
                c.actuator_window = 16;
                c.warmup = 17;
                c.ins_gain = [0.5, 2.0, 3.0, 4.0];
                c.ins_innovation_var = 0.25;
                c.ins_fix_dt = 0.04;
                c.ins_threshold = [30.0, 40.0];
                c.svsf_gamma = core::array::from_fn(|j| 0.05 + 0.01 * j as f32);
                c.svsf_boundary = core::array::from_fn(|j| 0.001 * j as f32);
                c.svsf_window_s = 0.01; // 4 ticks at 400 Hz
                c.chatter_forgetting = 0.99;
                let got = to_core(&p, &c);
                assert_eq!(got.unwrap().1.svsf.residual_window, 4);
                assert_eq!(
                    got,
                    Some(expected(&c, kind, mode)),
                    "{code} {rcode} {flags}"
                );
            }
        }
    }
    // Quad +; unknown codes and flags beyond 1 are refused.
    let mut q = p;
    q.layout = 1;
    assert_eq!(
        to_core(&q, &c0).unwrap().0.layout,
        svsf_core::MotorLayout::QuadPlus
    );
    for edit in [
        |c: &mut ImuguardConfig| c.detector = 3,
        |c: &mut ImuguardConfig| c.recovery_mode = 2,
        |c: &mut ImuguardConfig| c.fdi = 2,
        |c: &mut ImuguardConfig| c.recover = 2,
        |c: &mut ImuguardConfig| c.chattering = 2,
    ] {
        let mut c = c0;
        edit(&mut c);
        assert_eq!(to_core(&p, &c), None);
    }
    // Every layout code names its layout and needs its motor count.
    use svsf_core::MotorLayout as L;
    for (code, layout, n) in [
        (IMUGUARD_LAYOUT_QUAD_X, L::QuadX, 4u8),
        (IMUGUARD_LAYOUT_QUAD_PLUS, L::QuadPlus, 4),
        (IMUGUARD_LAYOUT_HEXA_X, L::HexaX, 6),
        (IMUGUARD_LAYOUT_HEXA_PLUS, L::HexaPlus, 6),
        (IMUGUARD_LAYOUT_OCTO_X, L::OctoX, 8),
        (IMUGUARD_LAYOUT_OCTO_PLUS, L::OctoPlus, 8),
    ] {
        let mut r = p;
        r.layout = code;
        r.motor_count = n;
        assert_eq!(r.to_vehicle_params().map(|v| v.layout), Some(layout));
        r.motor_count = n - 1;
        assert_eq!(
            r.to_vehicle_params(),
            None,
            "{layout:?} with {} motors",
            n - 1
        );
    }
    // Hexa X needs its six motors; a custom table its count and valid rotors.
    q.layout = IMUGUARD_LAYOUT_HEXA_X;
    assert_eq!(to_core(&q, &c0), None);
    assert_eq!(q.to_vehicle_params(), None);
    q.motor_count = 6;
    let hexa = q.to_vehicle_params().unwrap();
    assert_eq!(
        (hexa.layout, hexa.rotor_count()),
        (svsf_core::MotorLayout::HexaX, 6)
    );
    let mut t = p;
    t.layout = IMUGUARD_LAYOUT_CUSTOM;
    t.motor_count = 2;
    assert_eq!(t.to_vehicle_params(), None);
    t.motor_count = 4;
    let quad = svsf_core::VehicleParams {
        layout: svsf_core::MotorLayout::QuadX,
        ..p.to_vehicle_params().unwrap()
    }
    .rotors();
    t.rotors = quad.rotor;
    let custom = t.to_vehicle_params().unwrap();
    assert_eq!(custom.rotors(), quad);
    unsafe {
        let mut s = Box::new(core::mem::zeroed::<ImuguardStorage>());
        assert_eq!(imuguard_init(&mut *s, &t, &c0), IMUGUARD_OK);
        assert_eq!(imuguard_init(&mut *s, &q, &c0), IMUGUARD_OK);
        t.rotors[1].spin = 0.0;
        assert_eq!(imuguard_init(&mut *s, &t, &c0), IMUGUARD_ERR_CONFIG);
    }
}

#[test]
fn every_detector_and_recovery_mode_through_the_c_abi_is_the_rust_guard() {
    use imuguard_core::{DetectorKind as K, RecoveryMode as M};
    let (mut s, p, c0) = setup();
    let mut isolated = Vec::new();
    for (code, kind) in [(0u8, K::Innovation), (1, K::Paper), (2, K::ResidualOnly)] {
        for (rcode, mode) in [(0u8, M::Paper), (1, M::Observer)] {
            let mut c = c0;
            c.detector = code;
            c.recovery_mode = rcode;
            c.chattering = 1;
            let (params, cfg) = expected(&c, kind, mode);
            let mut g = imuguard_core::DefaultGuard::new(params, cfg).unwrap();
            let mut out = unsafe { core::mem::zeroed::<ImuguardOutput>() };
            unsafe { assert_eq!(imuguard_init(&mut *s, &p, &c), IMUGUARD_OK) };
            let hover = params.hover_command();
            for k in 1..=2600u32 {
                let mut f = frame(k, hover);
                if k > 2000 {
                    // A gyro resonance: every rule isolates something, each its own way.
                    f.gyro[1] = if k % 2 == 0 { 0.5 } else { -0.5 };
                }
                let r = g.step(&f);
                let status = unsafe { imuguard_step(&mut *s, &f, &mut out) };
                assert_eq!(status, IMUGUARD_OK);
                assert_eq!(r, out, "{code} {rcode} tick {k}");
            }
            let (mut a, mut da, mut b, mut db) = (0u32, 0u8, 0u32, 0u8);
            unsafe { imuguard_events(&mut *s, &mut a, &mut da, &mut b, &mut db) };
            assert_eq!((da != 0, db != 0), (true, true), "{code} {rcode}");
            assert_eq!(Some(a), g.first_detection_us());
            assert_eq!(Some(b), g.isolation_us());
            assert!((2_001_000..2_100_000).contains(&b), "{code} {rcode}: {b}");
            isolated.push((code, rcode, out.isolated, out.source));
        }
    }
    // The innovation and residual-only rules name the IMU for this 500 Hz gyro oscillation,
    // and the recovery takes over in either mode; the paper's rule sees no chattering beyond
    // its band and blames the position sensor, so the IMU's feedback stays (as for the 250 Hz
    // sinusoids of the literature campaign, docs/campaigns.md).
    for (code, rcode, sensor, source) in isolated {
        let want = if code == 1 {
            (Sensor::Position, FeedbackSource::Imu)
        } else {
            (Sensor::Imu, FeedbackSource::Recovery)
        };
        assert_eq!((sensor, source), want, "{code} {rcode}");
    }
}

#[test]
fn the_ins_step_test_through_the_c_abi_is_the_rust_guards() {
    // Its thresholds set (a gain for 0.1 m fixes at 50 Hz): the C ABI's outputs are the Rust
    // guard's tick by tick, and `out.ins` reports its GLRs once it has settled, here on a
    // position drift of 0.5 m/s from 11 s.
    let (mut s, p, mut c) = setup();
    c.ins_gain = [0.064_121_73, 0.106_220_17, -0.055_620_3, -0.013_681_22];
    c.ins_innovation_var = 0.010_685_15;
    c.ins_fix_dt = 0.02;
    c.ins_threshold = [40.0, 40.0];
    let (params, cfg) = expected(
        &c,
        imuguard_core::DetectorKind::Innovation,
        imuguard_core::RecoveryMode::Observer,
    );
    let mut g = imuguard_core::DefaultGuard::new(params, cfg).unwrap();
    let mut out = unsafe { core::mem::zeroed::<ImuguardOutput>() };
    unsafe { assert_eq!(imuguard_init(&mut *s, &p, &c), IMUGUARD_OK) };
    let hover = params.hover_command();
    let mut seen = [0.0f32; 2];
    for k in 1..=23_000u32 {
        let mut f = frame(k, hover);
        if k > 21_000 {
            f.position[0] = 0.5e-3 * (k - 21_000) as f32;
        }
        let r = g.step(&f);
        unsafe { imuguard_step(&mut *s, &f, &mut out) };
        assert_eq!(r, out, "tick {k}");
        assert!(
            out.ins.iter().all(|v| v.is_finite() && *v >= 0.0),
            "tick {k}"
        );
        if k < 20_000 {
            assert_eq!(out.ins, [0.0; 2], "settling, tick {k}");
        }
        seen = [seen[0].max(out.ins[0]), seen[1].max(out.ins[1])];
    }
    assert!(seen[0] > 0.0, "{seen:?}");
}

#[test]
fn a_non_finite_or_out_of_range_motor_command_is_an_input_fault_with_its_bit() {
    let (mut s, p, c) = setup();
    let mut out = unsafe { core::mem::zeroed::<ImuguardOutput>() };
    unsafe {
        assert_eq!(imuguard_init(&mut *s, &p, &c), IMUGUARD_OK);
        let hover = (p.mass * p.gravity / (4.0 * p.thrust_coeff)).sqrt();
        for i in 0..4 {
            let mut f = frame(1 + i as u32, hover);
            f.u_prev[i] = [f32::NAN, 1.7, -0.1, f32::INFINITY][i];
            assert_eq!(imuguard_step(&mut *s, &f, &mut out), IMUGUARD_INPUT_FAULT);
            assert_eq!(out.faults, IMUGUARD_FAULT_MOTORS, "motor {i}");
        }
        // Past the vehicle's rotor count nothing is read; 0 and 1 are in range.
        let mut f = frame(5, hover);
        f.u_prev[4] = f32::NAN;
        f.u_prev[0] = 1.0;
        f.u_prev[1] = 0.0;
        assert_eq!(imuguard_step(&mut *s, &f, &mut out), IMUGUARD_OK);
        assert_eq!(out.faults, 0);
        // A fault in the frame alone, too.
        let mut f = frame(10, hover);
        f.accel[2] = f32::INFINITY;
        assert_eq!(imuguard_step(&mut *s, &f, &mut out), IMUGUARD_INPUT_FAULT);
        assert_eq!(out.faults, IMUGUARD_FRESH_ACCEL);
        assert_eq!(
            imuguard_step(&mut *s, &frame(11, hover), &mut out),
            IMUGUARD_OK
        );
    }
}

#[test]
fn the_tick_counts_sit_together_before_warmup() {
    // confirm, imu_confirm and actuator_window: three u16 in a row, then the u32 warm-up.
    use core::mem::{offset_of, size_of};
    let c = offset_of!(ImuguardConfig, confirm);
    assert_eq!(offset_of!(ImuguardConfig, imu_confirm), c + 2);
    assert_eq!(offset_of!(ImuguardConfig, actuator_window), c + 4);
    assert_eq!(offset_of!(ImuguardConfig, warmup), c + 8);
    // Then the slow-attack settings (appended: the struct grew by 12 bytes with them).
    let w = offset_of!(ImuguardConfig, warmup);
    assert_eq!(offset_of!(ImuguardConfig, heading_drift_nominal), w + 4);
    assert_eq!(offset_of!(ImuguardConfig, heading_drift_threshold), w + 8);
    assert_eq!(offset_of!(ImuguardConfig, cross_persist), w + 12);
    assert_eq!(offset_of!(ImuguardConfig, cross_impulse), w + 14);
    // Then the INS step test's (appended: 32 bytes more).
    assert_eq!(offset_of!(ImuguardConfig, ins_gain), w + 16);
    assert_eq!(offset_of!(ImuguardConfig, ins_innovation_var), w + 32);
    assert_eq!(offset_of!(ImuguardConfig, ins_fix_dt), w + 36);
    assert_eq!(offset_of!(ImuguardConfig, ins_threshold), w + 40);
    // Then the motor convention (appended: 24 bytes more).
    assert_eq!(offset_of!(ImuguardConfig, motor_input), w + 48);
    assert_eq!(offset_of!(ImuguardConfig, motor_expo), w + 52);
    assert_eq!(offset_of!(ImuguardConfig, motor_pwm_us), w + 56);
    assert_eq!(offset_of!(ImuguardConfig, motor_spin), w + 64);
    // Then the recovery's (appended: 36 bytes more, 2 of them padding).
    assert_eq!(offset_of!(ImuguardConfig, recovery_gains), w + 72);
    assert_eq!(
        offset_of!(ImuguardConfig, recovery_history_spacing_us),
        w + 100
    );
    assert_eq!(offset_of!(ImuguardConfig, recovery_fit_window), w + 104);
    // Then the estimator's (appended: 104 bytes more, after 2 of padding).
    assert_eq!(offset_of!(ImuguardConfig, svsf_gamma), w + 108);
    assert_eq!(offset_of!(ImuguardConfig, svsf_boundary), w + 156);
    assert_eq!(offset_of!(ImuguardConfig, svsf_window_s), w + 204);
    assert_eq!(offset_of!(ImuguardConfig, chatter_forgetting), w + 208);
    assert_eq!(size_of::<ImuguardConfig>(), w + 212);
    // Eight motor slots in the frame and in the custom table.
    assert_eq!(
        size_of::<ImuguardFrame>() - offset_of!(ImuguardFrame, u_prev),
        4 * IMUGUARD_MAX_ROTORS
    );
}

#[test]
fn misaligned_or_overlapping_arguments_are_rejected_and_nothing_is_written() {
    let (mut s, p, c) = setup();
    let mut out = unsafe { core::mem::zeroed::<ImuguardOutput>() };
    unsafe {
        assert_eq!(imuguard_init(&mut *s, &p, &c), IMUGUARD_OK);
        // A storage 4 bytes off its alignment.
        let bytes = (&mut *s as *mut ImuguardStorage).cast::<u8>();
        let off = bytes.add(4).cast::<ImuguardStorage>();
        assert_eq!(imuguard_init(off, &p, &c), IMUGUARD_ERR_ALIGNMENT);
        assert_eq!(
            imuguard_step(off, &frame(1, 0.6), &mut out),
            IMUGUARD_ERR_ALIGNMENT
        );
        assert_eq!(imuguard_reset(off), IMUGUARD_ERR_ALIGNMENT);
        // The frame and the output over each other, or over the storage.
        let mut buf = Box::new([0u64; 64]);
        let f = buf.as_mut_ptr().cast::<ImuguardFrame>();
        f.write(frame(1, 0.6));
        let o = buf.as_mut_ptr().add(4).cast::<ImuguardOutput>();
        let before = *buf;
        assert_eq!(imuguard_step(&mut *s, f, o), IMUGUARD_ERR_ALIASING);
        assert_eq!(*buf, before, "nothing written");
        let inside = (&mut *s as *mut ImuguardStorage).cast::<u64>().add(8);
        assert_eq!(
            imuguard_step(&mut *s, &frame(1, 0.6), inside.cast()),
            IMUGUARD_ERR_ALIASING
        );
        let params_inside = inside.cast::<ImuguardParams>();
        assert_eq!(
            imuguard_init(&mut *s, params_inside, &c),
            IMUGUARD_ERR_ALIASING
        );
        // Side by side is not overlap, either way round; four bytes over is.
        let bytes = buf.as_mut_ptr().cast::<u8>();
        let o2 = bytes
            .add(size_of::<ImuguardFrame>())
            .cast::<ImuguardOutput>();
        assert_eq!(imuguard_step(&mut *s, f, o2), IMUGUARD_OK);
        let o3 = buf.as_mut_ptr().cast::<ImuguardOutput>();
        let f3 = bytes
            .add(size_of::<ImuguardOutput>())
            .cast::<ImuguardFrame>();
        f3.write(frame(2, 0.6));
        assert_eq!(imuguard_step(&mut *s, f3, o3), IMUGUARD_OK);
        let f4 = bytes
            .add(size_of::<ImuguardOutput>() - 4)
            .cast::<ImuguardFrame>();
        f4.write(frame(3, 0.6));
        assert_eq!(imuguard_step(&mut *s, f4, o3), IMUGUARD_ERR_ALIASING);
    }
}

#[test]
fn an_overwritten_first_or_last_word_is_detected() {
    let (mut s, p, c) = setup();
    let mut out = unsafe { core::mem::zeroed::<ImuguardOutput>() };
    let last = imuguard_state_bytes() / 4 - 1;
    for word in [0, last] {
        unsafe {
            assert_eq!(imuguard_init(&mut *s, &p, &c), IMUGUARD_OK);
            assert_eq!(
                imuguard_step(&mut *s, &frame(1, 0.6), &mut out),
                IMUGUARD_OK
            );
            let w = (&mut *s as *mut ImuguardStorage).cast::<u32>().add(word);
            let saved = w.read();
            w.write(saved ^ 0x0100);
            assert_eq!(
                imuguard_step(&mut *s, &frame(2, 0.6), &mut out),
                IMUGUARD_ERR_NOT_INITIALISED,
                "word {word}"
            );
            w.write(saved);
            assert_eq!(
                imuguard_step(&mut *s, &frame(3, 0.6), &mut out),
                IMUGUARD_OK
            );
        }
    }
}

/// The ABI version names one layout: a change of any C struct's size or of the state's
/// fails here until `IMUGUARD_ABI_VERSION` is raised and these sizes with it.
#[test]
fn the_abi_version_pins_the_layout() {
    assert_eq!(imuguard_abi_version(), IMUGUARD_ABI_VERSION);
    let version = unsafe { core::ffi::CStr::from_ptr(imuguard_version()) };
    assert_eq!(version.to_str().unwrap(), env!("CARGO_PKG_VERSION"));
    assert_eq!(
        (
            IMUGUARD_ABI_VERSION,
            size_of::<ImuguardParams>(),
            size_of::<ImuguardConfig>(),
            size_of::<ImuguardFrame>(),
            size_of::<ImuguardOutput>(),
            size_of::<ImuguardDiagnostics>(),
            IMUGUARD_STORAGE_BYTES,
        ),
        (2, 208, 288, 108, 104, 136, 4352)
    );
}

/// The autopilots' motor commands, each converted to the model's: a guard fed PX4's
/// actuator_motors (THR_MDL_FAC 0.3), ArduPilot's outputs (MOT_THST_EXPO 0.3, spin 0.15 to
/// 0.95) or PWM flies bit for bit as one fed the model's command; NaN is a stopped PX4 motor,
/// not a fault; a setting out of range is refused.
#[test]
fn the_autopilots_motor_conventions_are_the_models_command() {
    let (mut s, p, c) = setup();
    let hover = (p.mass * p.gravity / (4.0 * p.thrust_coeff)).sqrt();
    let (t, e) = (hover * hover, 0.3f32);
    let cmd = (-(1.0 - e) + ((1.0 - e) * (1.0 - e) + 4.0 * e * t).sqrt()) / (2.0 * e);
    let a = 0.15 + 0.8 * cmd;
    let cases = [
        (IMUGUARD_MOTOR_THRUST, t),
        (IMUGUARD_MOTOR_PX4, cmd),
        (IMUGUARD_MOTOR_ARDUPILOT, a),
        (IMUGUARD_MOTOR_PWM, 1100.0 + 800.0 * a),
    ];
    for (kind, x) in cases {
        let mut c2 = c;
        c2.motor_input = kind;
        c2.motor_expo = e;
        c2.motor_pwm_us = [1100.0, 1900.0];
        c2.motor_spin = [0.15, 0.95];
        let (mut s2, _, _) = setup();
        let (mut o1, mut o2) = unsafe {
            (
                core::mem::zeroed::<ImuguardOutput>(),
                core::mem::zeroed::<ImuguardOutput>(),
            )
        };
        unsafe {
            assert_eq!(imuguard_init(&mut *s, &p, &c), IMUGUARD_OK);
            assert_eq!(imuguard_init(&mut *s2, &p, &c2), IMUGUARD_OK);
            for k in 1..200 {
                let f1 = frame(k, hover);
                let mut f2 = f1;
                f2.u_prev = [x; IMUGUARD_MAX_ROTORS];
                assert_eq!(
                    imuguard_step(&mut *s, &f1, &mut o1),
                    imuguard_step(&mut *s2, &f2, &mut o2)
                );
                // (The conversion is f32 arithmetic: the same to 1e-6, the decisions equal.)
                assert_eq!(
                    (o1.state, o1.isolated, o1.faults),
                    (o2.state, o2.isolated, o2.faults),
                    "{kind}"
                );
                for (a, b) in o1.ratio.iter().zip(o2.ratio.iter()) {
                    assert!((a - b).abs() <= 1e-3 * a.abs().max(1e-6), "{kind}: {a} {b}");
                }
            }
            if kind == IMUGUARD_MOTOR_PX4 {
                let mut f = frame(300, hover);
                f.u_prev = [cmd, f32::NAN, cmd, cmd, 0.0, 0.0, 0.0, 0.0];
                assert_eq!(imuguard_step(&mut *s2, &f, &mut o2), IMUGUARD_OK);
                f.u_prev[1] = 1.3;
                assert_eq!(imuguard_step(&mut *s2, &f, &mut o2), IMUGUARD_INPUT_FAULT);
                assert_eq!(o2.faults, IMUGUARD_FAULT_MOTORS);
            }
        }
    }
    let mut bad = c;
    bad.motor_input = IMUGUARD_MOTOR_PWM;
    bad.motor_pwm_us = [2000.0, 1000.0];
    assert_eq!(
        unsafe { imuguard_init(&mut *s, &p, &bad) },
        IMUGUARD_ERR_CONFIG
    );
}

/// `imuguard_check` names the first bad field as the C struct spells it; `imuguard_init`
/// refuses the same settings.
#[test]
fn the_check_names_the_bad_field() {
    let (mut s, p, c) = setup();
    type Edit = fn(&mut ImuguardParams, &mut ImuguardConfig);
    let cases: [(Edit, &str); 28] = [
        (|p, _| p.mass = f32::NAN, "mass"),
        (
            |p, _| {
                p.layout = IMUGUARD_LAYOUT_CUSTOM;
                p.motor_count = 2;
            },
            "motor_count",
        ),
        (
            |_, c| c.detector = IMUGUARD_DETECTOR_RESIDUAL_ONLY + 1,
            "detector",
        ),
        (|_, c| c.recovery_mode = 9, "recovery_mode"),
        (|_, c| c.recover = 2, "recover"),
        (|_, c| c.chattering = 2, "chattering"),
        (|p, _| p.layout = 9, "layout"),
        (|p, _| p.motor_count = 6, "motor_count"),
        (|_, c| c.detector = 7, "detector"),
        (|_, c| c.fdi = 2, "fdi"),
        (|_, c| c.threshold[4] = -1.0, "threshold"),
        (|_, c| c.persist = 0, "persist"),
        (|_, c| c.motor_input = 9, "motor_input"),
        (|_, c| c.motor_pwm_us = [2000.0, 1000.0], "motor_pwm_us"),
        (|_, c| c.recovery_gains[1] = -1.0, "recovery_gains"),
        (|_, c| c.recovery_yaw_gains[0] = -1.0, "recovery_yaw_gains"),
        (|_, c| c.recovery_fit_window = 40, "recovery_fit_window"),
        (|_, c| c.recovery_max_span_s = -1.0, "recovery_max_span_s"),
        (
            |_, c| c.recovery_min_specific_force = f32::NAN,
            "recovery_min_specific_force",
        ),
        (
            |_, c| c.recovery_history_spacing_us = 0,
            "recovery_history_spacing_us",
        ),
        (|_, c| c.dt = 0.0, "dt"),
        (|_, c| c.svsf_gamma[9] = 1.0, "svsf_gamma"),
        (|_, c| c.svsf_boundary[2] = -0.1, "svsf_boundary"),
        (|_, c| c.svsf_window_s = 0.05, "svsf_window_s"),
        (|_, c| c.svsf_window_s = 0.0206, "svsf_window_s"), // 21 ticks: one over
        (|_, c| c.svsf_window_s = 0.0004, "svsf_window_s"),
        (|_, c| c.svsf_window_s = f32::NAN, "svsf_window_s"),
        (|_, c| c.chatter_forgetting = 0.0, "chatter_forgetting"),
    ];
    let mut buf = [0x55 as core::ffi::c_char; 32];
    unsafe {
        assert_eq!(
            imuguard_check(&p, &c, buf.as_mut_ptr(), buf.len()),
            IMUGUARD_OK
        );
        for (edit, name) in cases {
            let (mut p2, mut c2) = (p, c);
            edit(&mut p2, &mut c2);
            assert_eq!(
                imuguard_check(&p2, &c2, buf.as_mut_ptr(), buf.len()),
                IMUGUARD_ERR_CONFIG
            );
            let got = core::ffi::CStr::from_ptr(buf.as_ptr()).to_str().unwrap();
            assert_eq!(got, name);
            assert_eq!(
                imuguard_init(&mut *s, &p2, &c2),
                IMUGUARD_ERR_CONFIG,
                "{name}"
            );
        }
        // Every code of the detector, the recovery and the switches is accepted (up to its
        // last: the switches 0 off, 1 on).
        type Code = fn(&mut ImuguardConfig, u8);
        let codes: [(Code, u8, &str); 5] = [
            (
                |c, v| c.detector = v,
                IMUGUARD_DETECTOR_RESIDUAL_ONLY,
                "detector",
            ),
            (
                |c, v| c.recovery_mode = v,
                IMUGUARD_RECOVERY_OBSERVER,
                "recovery_mode",
            ),
            (|c, v| c.fdi = v, 1, "fdi"),
            (|c, v| c.recover = v, 1, "recover"),
            (|c, v| c.chattering = v, 1, "chattering"),
        ];
        for (set, last, name) in codes {
            for v in 0..=last {
                let mut ok = c;
                set(&mut ok, v);
                assert_eq!(
                    imuguard_check(&p, &ok, buf.as_mut_ptr(), buf.len()),
                    IMUGUARD_OK,
                    "{name} = {v}"
                );
            }
        }
        // The window rounds to ticks: 20.4 and 0.5 ticks are 20 and 1, within the capacity.
        for w in [0.0204, 0.0005] {
            let mut ok = c;
            ok.svsf_window_s = w;
            assert_eq!(
                imuguard_check(&p, &ok, buf.as_mut_ptr(), buf.len()),
                IMUGUARD_OK,
                "{w}"
            );
        }
        // Cut to the buffer, NUL-terminated.
        let mut small = [0x55 as core::ffi::c_char; 3];
        let mut bad = c;
        bad.motor_pwm_us = [1.0, 0.0];
        assert_eq!(
            imuguard_check(&p, &bad, small.as_mut_ptr(), 3),
            IMUGUARD_ERR_CONFIG
        );
        assert_eq!(small, [b'm' as _, b'o' as _, 0]);
        assert_eq!(
            imuguard_check(&p, &bad, core::ptr::null_mut(), 0),
            IMUGUARD_ERR_CONFIG
        );
        assert_eq!(
            imuguard_check(core::ptr::null(), &c, core::ptr::null_mut(), 0),
            IMUGUARD_ERR_NULL
        );
    }
}

/// The recovery's settings reach the recovery: a history spaced for 25 Hz position is
/// ready where the default one is not (the envelope of docs/integration.md).
#[test]
fn the_recovery_settings_are_the_recoverys() {
    let (_, _, c) = setup();
    let (_, cfg) = to_core(&setup().1, &c).unwrap();
    let r = imuguard_core::RecoveryConfig::default();
    assert_eq!(
        (cfg.recovery.gains, cfg.recovery.yaw_gains, cfg.recovery.fit),
        (r.gains, r.yaw_gains, r.fit)
    );
    assert_eq!(cfg.recovery.history_spacing_us, r.history_spacing_us);
    let mut c2 = c;
    c2.recovery_history_spacing_us = 3237;
    c2.recovery_gains = [0.05, 0.5, 1.0];
    let (_, cfg) = to_core(&setup().1, &c2).unwrap();
    assert_eq!(
        (cfg.recovery.history_spacing_us, cfg.recovery.gains),
        (3237, [0.05, 0.5, 1.0])
    );
}

/// A live update of the detector keeps the running guard's state: a latched isolation stays,
/// the recovery goes on; a bad update changes nothing.
#[test]
fn the_detector_is_updated_live() {
    let (mut s, p, c) = setup();
    let mut out = unsafe { core::mem::zeroed::<ImuguardOutput>() };
    let hover = (p.mass * p.gravity / (4.0 * p.thrust_coeff)).sqrt();
    unsafe {
        assert_eq!(imuguard_init(&mut *s, &p, &c), IMUGUARD_OK);
        for k in 1..=1600 {
            let mut f = frame(k, hover);
            if k > 1500 {
                f.gyro[1] = 0.5;
            }
            imuguard_step(&mut *s, &f, &mut out);
        }
        assert_eq!(out.isolated, Sensor::Imu);
        let mut bad = c;
        bad.persist = 0;
        assert_eq!(imuguard_update_detector(&mut *s, &bad), IMUGUARD_ERR_CONFIG);
        let mut c2 = c;
        c2.threshold = [1.0e6; IMUGUARD_GROUPS];
        assert_eq!(imuguard_update_detector(&mut *s, &c2), IMUGUARD_OK);
        let mut f = frame(1601, hover);
        f.gyro[1] = 0.5;
        imuguard_step(&mut *s, &f, &mut out);
        assert_eq!(
            (out.isolated, out.source),
            (Sensor::Imu, FeedbackSource::Recovery)
        );
        assert_eq!(
            imuguard_update_detector(core::ptr::null_mut(), &c2),
            IMUGUARD_ERR_NULL
        );
    }
}

/// `imuguard_diagnostics`: the Rust guard's record, tick by tick; its argument checks.
#[test]
fn the_diagnostics_record_is_the_rust_guards() {
    let (mut s, p, c) = setup();
    let mut d = ImuguardDiagnostics::default();
    unsafe {
        assert_eq!(
            imuguard_diagnostics(&*s, &mut d),
            IMUGUARD_ERR_NOT_INITIALISED
        );
        assert_eq!(imuguard_init(&mut *s, &p, &c), IMUGUARD_OK);
        assert_eq!(imuguard_diagnostics(null(), &mut d), IMUGUARD_ERR_NULL);
        assert_eq!(imuguard_diagnostics(&*s, null_mut()), IMUGUARD_ERR_NULL);
        let over = (&mut *s as *mut ImuguardStorage).cast::<ImuguardDiagnostics>();
        assert_eq!(imuguard_diagnostics(&*s, over), IMUGUARD_ERR_ALIASING);
        let mut buf = [0u32; 64];
        let odd = (buf.as_mut_ptr() as *mut u8)
            .add(1)
            .cast::<ImuguardDiagnostics>();
        assert_eq!(imuguard_diagnostics(&*s, odd), IMUGUARD_ERR_ALIGNMENT);
    }
    let (params, cfg) = to_core(&p, &c).unwrap();
    let mut g = imuguard_core::DefaultGuard::new(params, cfg).unwrap();
    let mut out = ImuguardOutput::default();
    let hover = params.hover_command();
    for k in 1..=3000u32 {
        let mut f = frame(k, hover);
        if k > 2000 {
            f.gyro[1] = 0.5;
        }
        g.step(&f);
        unsafe {
            imuguard_step(&mut *s, &f, &mut out);
            assert_eq!(imuguard_diagnostics(&*s, &mut d), IMUGUARD_OK);
        }
        assert_eq!(d, g.diagnostics(), "tick {k}");
    }
    assert_eq!((d.isolated, d.rule), (Sensor::Imu, Rule::Rates));
    assert_eq!(d.events, IMUGUARD_DIAG_DETECTED | IMUGUARD_DIAG_ISOLATED);
}

/// examples/c/px4_module/ImuguardStatus.msg laid out as PX4's generator lays a message out
/// (fields by element size, largest first, stable; `timestamp` first) is `timestamp` and then
/// `ImuguardDiagnostics` byte for byte; its constants are the C enums'.
#[test]
fn the_diagnostics_record_is_one_uorb_topic() {
    use core::mem::{offset_of, size_of};
    let msg = include_str!("../../../examples/c/px4_module/ImuguardStatus.msg");
    let mut fields = Vec::new();
    let mut constants = std::collections::HashMap::new();
    for line in msg.lines() {
        let line = line.split('#').next().unwrap().trim();
        if line.is_empty() {
            continue;
        }
        let words: Vec<&str> = line.split_whitespace().collect();
        if words.len() == 4 && words[2] == "=" {
            constants.insert(words[1].to_string(), words[3].parse::<u8>().unwrap());
            continue;
        }
        let (ty, name) = (words[0], words[1]);
        let (base, n) = match ty.split_once('[') {
            Some((b, n)) => (b, n.trim_end_matches(']').parse::<usize>().unwrap()),
            None => (ty, 1),
        };
        let size = match base {
            "uint64" => 8,
            "uint32" | "float32" => 4,
            "uint16" => 2,
            "uint8" => 1,
            other => panic!("type {other}"),
        };
        fields.push((name.to_string(), size, n));
    }
    // The generator's order (a stable sort), and the offsets it gives.
    fields.sort_by_key(|f| std::cmp::Reverse(f.1));
    let mut at = 0usize;
    let mut offsets = std::collections::HashMap::new();
    for (name, size, n) in &fields {
        assert_eq!(at % size, 0, "{name}: padding before it");
        offsets.insert(name.clone(), at);
        at += size * n;
    }
    assert_eq!(offsets["timestamp"], 0);
    assert_eq!(
        at,
        8 + size_of::<ImuguardDiagnostics>(),
        "the message's size"
    );
    assert_eq!(at % 8, 0, "no end padding");
    macro_rules! same {
        ($($f:ident),*) => {
            let names = [$(stringify!($f)),*];
            assert_eq!(names.len() + 1, fields.len(), "every field of the message is compared");
            $(assert_eq!(offsets[stringify!($f)] - 8, offset_of!(ImuguardDiagnostics, $f), stringify!($f));)*
        };
    }
    same!(
        t_us,
        ticks,
        innovation,
        ratio,
        heading_drift,
        ins,
        chatter,
        motor_efficiency,
        detection_us,
        isolation_us,
        correction_age_us,
        corrected,
        skipped,
        run,
        state,
        source,
        isolated,
        isolated_motor,
        rule,
        anomaly,
        chattering,
        faults,
        stale,
        report_flags,
        events,
        health,
        health_reason,
        reserved
    );
    // The constants.
    let rules = [
        ("NONE", Rule::None),
        ("RATES", Rule::Rates),
        ("POSITION", Rule::Position),
        ("HEADING", Rule::Heading),
        ("HEADING_DRIFT", Rule::HeadingDrift),
        ("CROSS_IMPULSE", Rule::CrossImpulse),
        ("CROSS_PERSIST", Rule::CrossPersist),
        ("ATTITUDE_CROSS", Rule::AttitudeCross),
        ("INS_STEP", Rule::InsStep),
        ("MOTOR", Rule::Motor),
        ("PAPER_CHATTERING", Rule::PaperChattering),
        ("PAPER_HEADING", Rule::PaperHeading),
        ("PAPER_POSITION", Rule::PaperPosition),
        ("LARGEST_RATIO", Rule::LargestRatio),
    ];
    for (name, r) in rules {
        assert_eq!(constants[&format!("RULE_{name}")], r as u8, "RULE_{name}");
    }
    let sensors = [
        ("NONE", Sensor::None),
        ("IMU", Sensor::Imu),
        ("POSITION", Sensor::Position),
        ("COMPASS", Sensor::Compass),
        ("ACTUATOR", Sensor::Actuator),
    ];
    for (name, v) in sensors {
        assert_eq!(
            constants[&format!("SENSOR_{name}")],
            v as u8,
            "SENSOR_{name}"
        );
    }
    let states = [
        ("WARMUP", DetectionState::Warmup),
        ("NOMINAL", DetectionState::Nominal),
        ("ANOMALY", DetectionState::Anomaly),
        ("ISOLATED", DetectionState::Isolated),
    ];
    for (name, v) in states {
        assert_eq!(constants[&format!("STATE_{name}")], v as u8, "STATE_{name}");
    }
    let sources = [
        ("IMU", FeedbackSource::Imu),
        ("RECOVERY", FeedbackSource::Recovery),
        ("HELD", FeedbackSource::Held),
    ];
    for (name, v) in sources {
        assert_eq!(
            constants[&format!("SOURCE_{name}")],
            v as u8,
            "SOURCE_{name}"
        );
    }
    assert_eq!(
        constants.len(),
        rules.len() + sensors.len() + states.len() + sources.len()
    );
}
