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
        u_prev: [hover; 4],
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
        assert_eq!(out.faults, fresh::GYRO);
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
fn bad_configuration_is_an_error_and_leaves_the_storage_invalid() {
    let (mut s, p, c) = setup();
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
        Box::new(|_, c| c.dt = 0.0),
    ];
    for (i, edit) in cases.iter().enumerate() {
        let (mut p2, mut c2) = (p, c);
        edit(&mut p2, &mut c2);
        unsafe {
            assert_eq!(imuguard_init(&mut *s, &p, &c), IMUGUARD_OK);
            assert_eq!(
                imuguard_init(&mut *s, &p2, &c2),
                IMUGUARD_ERR_CONFIG,
                "case {i}"
            );
            assert_eq!(
                imuguard_step(&mut *s, &frame(1, 0.6), &mut out),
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
    let p = PAPER_PARAMS;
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
}
