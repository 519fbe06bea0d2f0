//! Shared by the closed-loop tests: the `paper` vehicle preset's parameters
//! (python/imuguard/vehicles/presets/paper.toml) and its sensor suite.
#![allow(dead_code)]

use svsf_core::{MotorLayout, VehicleParams};

pub fn params() -> VehicleParams {
    VehicleParams {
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
        layout: MotorLayout::QuadX,
        custom: Default::default(),
    }
}

pub fn sensors() -> quadsim::sim::SensorSpec {
    quadsim::sim::SensorSpec::paper()
}
