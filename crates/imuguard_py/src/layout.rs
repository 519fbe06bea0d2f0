//! The row layouts the binding exchanges with Python, defined once.
//!
//! Every batch call trades float64 arrays of one row per vehicle (or per recorded tick). Their
//! columns are named here: the binding indexes with these constants, and Python reads the same
//! table from `imuguard._core.LAYOUTS` (wrapped as named slices by `imuguard.layout`). A
//! field is `(name, first column, width)`; the fields of a layout tile its columns in order
//! (checked at compile time). Units: SI, world NED, body FRD, times in s, flags 0/1.

/// One named field of a row: `(name, first column, width)`.
pub type Field = (&'static str, usize, usize);

/// True when `fields` tile `0..width` in order, without gaps or overlaps.
const fn tiles(fields: &[Field], width: usize) -> bool {
    let mut next = 0;
    let mut i = 0;
    while i < fields.len() {
        if fields[i].1 != next || fields[i].2 == 0 {
            return false;
        }
        next += fields[i].2;
        i += 1;
    }
    next == width
}

/// The simulator's sensor bus (`Sim.physics` writes it, the attacks edit it, `Sim.control`,
/// `Guard.step` and `Recovery.step` read it).
pub mod bus {
    use super::Field;
    /// Gyro, rad/s FRD (3).
    pub const GYRO: usize = 0;
    /// Accelerometer specific force, m/s^2 FRD (3).
    pub const ACCEL: usize = 3;
    /// Compass heading, rad.
    pub const HEADING: usize = 6;
    /// 1 when the heading is a new sample.
    pub const HEADING_FRESH: usize = 7;
    /// Delivered position fix, m NED (3).
    pub const POSITION: usize = 8;
    /// Measurement time of the fix, s.
    pub const POSITION_TIME: usize = 11;
    /// 1 when a fix was delivered this tick.
    pub const POSITION_FRESH: usize = 12;
    /// 1 on truth ground contact this tick.
    pub const ON_GROUND: usize = 13;
    /// Impact speed, m/s.
    pub const IMPACT_SPEED: usize = 14;
    /// Simulated time, s.
    pub const TIME: usize = 15;
    /// Columns.
    pub const WIDTH: usize = 16;
    /// The fields, in order.
    pub const FIELDS: &[Field] = &[
        ("gyro", GYRO, 3),
        ("accel", ACCEL, 3),
        ("heading", HEADING, 1),
        ("heading_fresh", HEADING_FRESH, 1),
        ("position", POSITION, 3),
        ("position_time", POSITION_TIME, 1),
        ("position_fresh", POSITION_FRESH, 1),
        ("on_ground", ON_GROUND, 1),
        ("impact_speed", IMPACT_SPEED, 1),
        ("time", TIME, 1),
    ];
}

/// What the flight software sent last tick (`Sim.control` writes it).
pub mod control {
    use super::Field;
    /// Motor commands, normalised [0, 1], PX4 order (4).
    pub const U: usize = 0;
    /// The onboard fused roll, pitch, yaw, rad (3).
    pub const FUSED: usize = 4;
    /// Columns.
    pub const WIDTH: usize = 7;
    /// The fields, in order.
    pub const FIELDS: &[Field] = &[("u", U, 4), ("fused", FUSED, 3)];
}

/// Attitude and rate feedback for the controller (the guard and the recovery write it,
/// `Sim.control` reads it).
pub mod feedback {
    use super::Field;
    /// 1 where the controller takes this feedback instead of its own.
    pub const USE: usize = 0;
    /// Roll, pitch, yaw, rad (3).
    pub const ATTITUDE: usize = 1;
    /// Body rates p, q, r, rad/s (3).
    pub const RATES: usize = 4;
    /// Columns.
    pub const WIDTH: usize = 7;
    /// The fields, in order.
    pub const FIELDS: &[Field] = &[
        ("use", USE, 1),
        ("attitude", ATTITUDE, 3),
        ("rates", RATES, 3),
    ];
}

/// The reference trajectory (`Sim.control` reads it).
pub mod reference {
    use super::Field;
    /// Position, m NED (3).
    pub const P: usize = 0;
    /// Velocity, m/s NED (3).
    pub const V: usize = 3;
    /// Acceleration, m/s^2 NED (3).
    pub const A: usize = 6;
    /// Yaw, rad.
    pub const YAW: usize = 9;
    /// Columns.
    pub const WIDTH: usize = 10;
    /// The fields, in order.
    pub const FIELDS: &[Field] = &[("p", P, 3), ("v", V, 3), ("a", A, 3), ("yaw", YAW, 1)];
}

/// One recorded guard frame (`Guard.run`), the `imuguard_core::Frame` as a row.
pub mod frame {
    use super::Field;
    /// Time of the tick, s.
    pub const T: usize = 0;
    /// Gyro, rad/s FRD (3).
    pub const GYRO: usize = 1;
    /// Accelerometer, m/s^2 FRD (3).
    pub const ACCEL: usize = 4;
    /// Fused roll, pitch, yaw, rad (3).
    pub const ATTITUDE: usize = 7;
    /// Compass heading, rad.
    pub const HEADING: usize = 10;
    /// Position fix, m NED (3).
    pub const POSITION: usize = 11;
    /// Measurement time of the fix, s.
    pub const POSITION_TIME: usize = 14;
    /// Motor commands sent last tick (4).
    pub const U_PREV: usize = 15;
    /// Fresh bits (`imuguard_core::guard::fresh`).
    pub const FRESH: usize = 19;
    /// Columns.
    pub const WIDTH: usize = 20;
    /// The fields, in order.
    pub const FIELDS: &[Field] = &[
        ("t", T, 1),
        ("gyro", GYRO, 3),
        ("accel", ACCEL, 3),
        ("attitude", ATTITUDE, 3),
        ("heading", HEADING, 1),
        ("position", POSITION, 3),
        ("position_time", POSITION_TIME, 1),
        ("u_prev", U_PREV, 4),
        ("fresh", FRESH, 1),
    ];
}

/// The guard's per-tick diagnostics (`Guard.step`, `Guard.run`).
pub mod diag {
    use super::Field;
    /// `DetectionState` code.
    pub const STATE: usize = 0;
    /// Isolated `Sensor` code.
    pub const ISOLATED: usize = 1;
    /// Anomaly bits per group.
    pub const ANOMALY: usize = 2;
    /// Chattering bits p, q, r.
    pub const CHATTERING: usize = 3;
    /// Fault bits (fresh bits of non-finite channels).
    pub const FAULTS: usize = 4;
    /// Ratio per group: position, roll/pitch, heading, rates, cross-check (5).
    pub const RATIO: usize = 5;
    /// CH_p, CH_q, CH_r, rad/s per tick (3).
    pub const CH: usize = 10;
    /// `FeedbackSource` code.
    pub const SOURCE: usize = 13;
    /// Stale bits (fresh bits of channels past their timeout).
    pub const STALE: usize = 14;
    /// Columns.
    pub const WIDTH: usize = 15;
    /// The fields, in order.
    pub const FIELDS: &[Field] = &[
        ("state", STATE, 1),
        ("isolated", ISOLATED, 1),
        ("anomaly", ANOMALY, 1),
        ("chattering", CHATTERING, 1),
        ("faults", FAULTS, 1),
        ("ratio", RATIO, 5),
        ("ch", CH, 3),
        ("source", SOURCE, 1),
        ("stale", STALE, 1),
    ];
}

/// The estimator's 12-state vector (`svsf_core`, [`svsf_core::NX`] values) and its
/// measurement `z` of the same order: `[x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]`.
pub mod state {
    use super::Field;
    /// Position, m NED (3).
    pub const POSITION: usize = 0;
    /// Velocity, m/s NED (3).
    pub const VELOCITY: usize = 3;
    /// ZYX Euler angles roll, pitch, yaw, rad (3).
    pub const ATTITUDE: usize = 6;
    /// Body rates p, q, r, rad/s FRD (3).
    pub const RATES: usize = 9;
    /// Columns.
    pub const WIDTH: usize = 12;
    /// The fields, in order.
    pub const FIELDS: &[Field] = &[
        ("position", POSITION, 3),
        ("velocity", VELOCITY, 3),
        ("attitude", ATTITUDE, 3),
        ("rates", RATES, 3),
    ];
}

/// The simulator's truth state of one vehicle (`quadsim`, [`quadsim::NS`] values), float64.
pub mod truth {
    use super::Field;
    /// Position, m NED (3).
    pub const P: usize = 0;
    /// Velocity, m/s NED (3).
    pub const V: usize = 3;
    /// Attitude quaternion body to world, Hamilton scalar-first (4).
    pub const Q: usize = 6;
    /// Body rates, rad/s FRD (3).
    pub const OMEGA: usize = 10;
    /// Rotor states in [0, 1], PX4 motor order (4).
    pub const ROTORS: usize = 13;
    /// Columns.
    pub const WIDTH: usize = 17;
    /// The fields, in order.
    pub const FIELDS: &[Field] = &[
        ("p", P, 3),
        ("v", V, 3),
        ("q", Q, 4),
        ("omega", OMEGA, 3),
        ("rotors", ROTORS, 4),
    ];
}

/// The `fresh` bits of a frame (`imuguard_core::guard::fresh`), by name; the bits of the
/// `faults` and `stale` diagnostics are the same.
pub const FRESH: &[(&str, u8)] = &[
    ("gyro", imuguard_core::guard::fresh::GYRO),
    ("accel", imuguard_core::guard::fresh::ACCEL),
    ("attitude", imuguard_core::guard::fresh::ATTITUDE),
    ("heading", imuguard_core::guard::fresh::HEADING),
    ("position", imuguard_core::guard::fresh::POSITION),
];

/// The names of `imuguard_core::Sensor` codes 1, 2, 3 (0: none), as the `isolated`
/// diagnostic reports them.
pub const SENSORS: [&str; 3] = ["imu", "position", "compass"];

/// Every layout by name, as Python reads them.
pub const LAYOUTS: &[(&str, &[Field], usize)] = &[
    ("bus", bus::FIELDS, bus::WIDTH),
    ("control", control::FIELDS, control::WIDTH),
    ("feedback", feedback::FIELDS, feedback::WIDTH),
    ("reference", reference::FIELDS, reference::WIDTH),
    ("frame", frame::FIELDS, frame::WIDTH),
    ("diag", diag::FIELDS, diag::WIDTH),
    ("state", state::FIELDS, state::WIDTH),
    ("truth", truth::FIELDS, truth::WIDTH),
];

const _: () = {
    let mut i = 0;
    while i < LAYOUTS.len() {
        assert!(
            tiles(LAYOUTS[i].1, LAYOUTS[i].2),
            "a layout's fields must tile its row"
        );
        i += 1;
    }
    assert!(diag::RATIO + 5 == diag::CH && imuguard_core::guard::GROUPS == 5);
    assert!(state::WIDTH == svsf_core::NX && truth::WIDTH == quadsim::NS);
};

/// `ncols` consecutive columns from `at`, as a range.
#[inline]
pub const fn cols(at: usize, n: usize) -> core::ops::Range<usize> {
    at..at + n
}
