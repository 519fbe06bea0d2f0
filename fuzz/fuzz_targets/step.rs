//! The guard's step on arbitrary frame sequences, through the Rust API: every output finite,
//! the estimator's state finite (or, after a non-finite input was rejected, unchanged), and
//! identical outputs from the C ABI on the same frames.
#![no_main]

mod common;

use core::mem::MaybeUninit;

use imuguard::*;
use imuguard_core::{
    DefaultGuard, DetectorConfig, DetectorKind, Frame, GuardConfig, Output, RecoveryMode,
};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.len() < 3 {
        return;
    }
    let (sel, rest) = (data[0], &data[2..]);
    let mut p = MaybeUninit::<ImuguardParams>::uninit();
    let mut c = MaybeUninit::<ImuguardConfig>::uninit();
    // SAFETY: valid out-pointers.
    let (p, mut c) = unsafe {
        assert_eq!(imuguard_params_paper(p.as_mut_ptr()), IMUGUARD_OK);
        assert_eq!(imuguard_config_default(c.as_mut_ptr()), IMUGUARD_OK);
        (p.assume_init(), c.assume_init())
    };
    c.detector = sel % 3;
    c.recovery_mode = (sel >> 2) & 1;
    c.fdi = (sel >> 3) & 1;
    c.recover = (sel >> 4) & 1;
    c.chattering = (sel >> 5) & 1;
    c.warmup = data[1] as u32; // reach the tests, the isolation and the recovery quickly
    if sel & 0x80 != 0 {
        // The INS step test on (off by default): a steady-state gain for 0.1 m fixes at
        // 50 Hz, thresholds low enough for the fuzzed frames to cross.
        c.ins_gain = [0.064_121_73, 0.106_220_17, -0.055_620_3, -0.013_681_22];
        c.ins_innovation_var = 0.010_685_15;
        c.ins_fix_dt = 0.02;
        c.ins_threshold = [4.0, 4.0];
    }
    // The same guard built through the Rust API, independently of the C ABI's mapping
    // (`to_core`): the paper vehicle written out, the Rust preset with the selected rule,
    // mode and switches.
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
    let mut cfg = GuardConfig::improved(
        1e-3,
        DetectorConfig {
            nominal: c.nominal,
            threshold: c.threshold,
            chatter_band: c.chatter_band,
            warmup: c.warmup,
            heading_drift_nominal: c.heading_drift_nominal,
            heading_drift_threshold: c.heading_drift_threshold,
            cross_persist: c.cross_persist,
            cross_impulse: c.cross_impulse,
            ins_gain: c.ins_gain,
            ins_innovation_var: c.ins_innovation_var,
            ins_fix_dt: c.ins_fix_dt,
            ins_threshold: c.ins_threshold,
            ..DetectorConfig::default()
        },
    );
    cfg.detector.kind = [
        DetectorKind::Innovation,
        DetectorKind::Paper,
        DetectorKind::ResidualOnly,
    ][(sel % 3) as usize];
    cfg.recovery_mode = if (sel >> 2) & 1 == 0 {
        RecoveryMode::Paper
    } else {
        RecoveryMode::Observer
    };
    cfg.fdi = (sel >> 3) & 1 == 1;
    cfg.recover = (sel >> 4) & 1 == 1;
    cfg.svsf.chattering.enabled = (sel >> 5) & 1 == 1;
    let mut g = DefaultGuard::new(params, cfg).expect("the paper preset is valid");
    let mut storage = MaybeUninit::<ImuguardStorage>::uninit();
    // SAFETY: valid pointers; the storage is ours alone.
    let st = unsafe { imuguard_init(storage.as_mut_ptr(), &p, &c) };
    assert_eq!(st, IMUGUARD_OK);

    // Raw frames (every bit pattern) or a hovering vehicle with perturbations, chosen by sel.
    let raw = sel & 0x40 != 0;
    let frames: Box<dyn Iterator<Item = Frame>> = if raw {
        Box::new(rest.chunks_exact(common::FRAME_BYTES).map(common::frame))
    } else {
        Box::new(
            rest.chunks_exact(5)
                .enumerate()
                .map(|(k, b)| common::near_hover(k as u32 + 1, b)),
        )
    };
    for f in frames {
        let a = g.step(&f);
        let mut b = Output::default();
        // SAFETY: initialised storage, valid pointers.
        let status = unsafe { imuguard_step(storage.as_mut_ptr(), &f, &mut b) };
        common::check(&a, status);
        assert_eq!(a, b, "C ABI and Rust API differ");
        let x = g.svsf().x_post();
        assert!(
            x.iter().all(|v| v.is_finite()),
            "estimator state not finite: {x:?}"
        );
    }
});
