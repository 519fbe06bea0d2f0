//! The row layouts the binding exchanges with Python, defined once.
//!
//! Every batch call trades float64 arrays of one row per vehicle (or per recorded tick). Their
//! columns are named here: the binding indexes with these constants, and Python reads the same
//! table from `imuguard._core.LAYOUTS` (wrapped as named slices by `imuguard.layout`). A
//! field is `(name, first column, width)`; the fields of a layout tile its columns in order
//! (by construction, [`layout!`]). Units: SI, world NED, body FRD, times in s, flags 0/1.

/// One named field of a row: `(name, first column, width)`.
pub type Field = (&'static str, usize, usize);

/// One layout module: a `pub const` per field (its first column, each field starting where
/// the one before it ends), `WIDTH` (the columns) and `FIELDS` (`(name, first column,
/// width)`, in order, as Python reads them). The columns follow from the widths, so the fields
/// tile the row by construction.
macro_rules! layout {
    ($(#[$doc:meta])* $module:ident {
        $($(#[$fdoc:meta])* $name:ident = $field:literal ($width:expr)),+ $(,)?
    }) => {
        $(#[$doc])*
        pub mod $module {
            use super::Field;
            layout!(@at 0; $($(#[$fdoc])* $name ($width)),+);
            /// Columns.
            pub const WIDTH: usize = 0 $(+ $width)+;
            /// The fields, in order.
            pub const FIELDS: &[Field] = &[$(($field, $name, $width)),+];
        }
    };
    (@at $at:expr; $(#[$fdoc:meta])* $name:ident ($width:expr) $(, $($rest:tt)+)?) => {
        $(#[$fdoc])*
        pub const $name: usize = $at;
        $(layout!(@at $name + $width; $($rest)+);)?
    };
}

layout! {
    /// The simulator's sensor bus (`Sim.physics` writes it, the attacks edit it, `Sim.control`,
    /// `Guard.step` and `Recovery.step` read it).
    bus {
        /// Gyro, rad/s FRD.
        GYRO = "gyro" (3),
        /// Accelerometer specific force, m/s^2 FRD.
        ACCEL = "accel" (3),
        /// Compass heading, rad.
        HEADING = "heading" (1),
        /// 1 when the heading is a new sample.
        HEADING_FRESH = "heading_fresh" (1),
        /// Delivered position fix, m NED.
        POSITION = "position" (3),
        /// Measurement time of the fix, s.
        POSITION_TIME = "position_time" (1),
        /// 1 when a fix was delivered this tick.
        POSITION_FRESH = "position_fresh" (1),
        /// The position sensor's velocity (GNSS Doppler), m/s NED, measured with the fix.
        VELOCITY = "velocity" (3),
        /// 1 when a velocity was delivered this tick (with the fix).
        VELOCITY_FRESH = "velocity_fresh" (1),
        /// 1 on truth ground contact this tick.
        ON_GROUND = "on_ground" (1),
        /// Impact speed, m/s.
        IMPACT_SPEED = "impact_speed" (1),
        /// Simulated time, s.
        TIME = "time" (1),
    }
}

layout! {
    /// What the flight software sent last tick (`Sim.control` writes it).
    control {
        /// Motor commands, normalised [0, 1], PX4 order (8 slots; past the rotor count 0).
        U = "u" (svsf_core::MAX_ROTORS),
        /// The onboard fused roll, pitch, yaw, rad.
        FUSED = "fused" (3),
    }
}

layout! {
    /// Attitude and rate feedback for the controller (the guard and the recovery write it,
    /// `Sim.control` reads it).
    feedback {
        /// 1 where the controller takes this feedback instead of its own.
        USE = "use" (1),
        /// Roll, pitch, yaw, rad.
        ATTITUDE = "attitude" (3),
        /// Body rates p, q, r, rad/s.
        RATES = "rates" (3),
    }
}

layout! {
    /// The reference trajectory (`Sim.control` reads it).
    reference {
        /// Position, m NED.
        P = "p" (3),
        /// Velocity, m/s NED.
        V = "v" (3),
        /// Acceleration, m/s^2 NED.
        A = "a" (3),
        /// Yaw, rad.
        YAW = "yaw" (1),
    }
}

layout! {
    /// One recorded guard frame (`Guard.run`), the `imuguard_core::Frame` as a row.
    frame {
        /// Time of the tick, s.
        T = "t" (1),
        /// Gyro, rad/s FRD.
        GYRO = "gyro" (3),
        /// Accelerometer, m/s^2 FRD.
        ACCEL = "accel" (3),
        /// Fused roll, pitch, yaw, rad.
        ATTITUDE = "attitude" (3),
        /// Compass heading, rad.
        HEADING = "heading" (1),
        /// Position fix, m NED.
        POSITION = "position" (3),
        /// Measurement time of the fix, s.
        POSITION_TIME = "position_time" (1),
        /// The position sensor's velocity with the fix, m/s NED (fresh bit `velocity`).
        VELOCITY = "velocity" (3),
        /// Motor commands sent last tick (8 slots, PX4 order; past the rotor count ignored).
        U_PREV = "u_prev" (svsf_core::MAX_ROTORS),
        /// Fresh bits (`imuguard_core::guard::fresh`).
        FRESH = "fresh" (1),
    }
}

layout! {
    /// The guard's per-tick diagnostics (`Guard.step`, `Guard.run`).
    diag {
        /// `DetectionState` code.
        STATE = "state" (1),
        /// Isolated `Sensor` code.
        ISOLATED = "isolated" (1),
        /// Anomaly bits per group.
        ANOMALY = "anomaly" (1),
        /// Chattering bits p, q, r.
        CHATTERING = "chattering" (1),
        /// Fault bits (fresh bits of non-finite channels).
        FAULTS = "faults" (1),
        /// Ratio per group: position, roll/pitch, heading, rates, cross-check.
        RATIO = "ratio" (5),
        /// CH_p, CH_q, CH_r, rad/s per tick.
        CH = "ch" (3),
        /// `FeedbackSource` code.
        SOURCE = "source" (1),
        /// Stale bits (fresh bits of channels past their timeout).
        STALE = "stale" (1),
        /// The failing motor, from 1 in PX4 order (0: none).
        MOTOR = "motor" (1),
        /// Its estimated efficiency (1: none).
        MOTOR_EFFICIENCY = "motor_efficiency" (1),
        /// The long-window heading test's statistic over its nominal.
        HEADING_DRIFT = "heading_drift" (1),
        /// The INS step test's two GLRs over their thresholds: a velocity step in the
        /// position, an acceleration step in the INS (0 while it settles, or off).
        INS = "ins" (2),
    }
}

layout! {
    /// The estimator's 12-state vector (`svsf_core`, [`svsf_core::NX`] values) and its
    /// measurement `z` of the same order: `[x, y, z, vx, vy, vz, phi, theta, psi, p, q, r]`.
    state {
        /// Position, m NED.
        POSITION = "position" (3),
        /// Velocity, m/s NED.
        VELOCITY = "velocity" (3),
        /// ZYX Euler angles roll, pitch, yaw, rad.
        ATTITUDE = "attitude" (3),
        /// Body rates p, q, r, rad/s FRD.
        RATES = "rates" (3),
    }
}

layout! {
    /// The simulator's truth state of one vehicle (`quadsim`, [`quadsim::NS`] values), float64.
    truth {
        /// Position, m NED.
        P = "p" (3),
        /// Velocity, m/s NED.
        V = "v" (3),
        /// Attitude quaternion body to world, Hamilton scalar-first.
        Q = "q" (4),
        /// Body rates, rad/s FRD.
        OMEGA = "omega" (3),
        /// Rotor states in [0, 1], PX4 motor order.
        ROTORS = "rotors" (svsf_core::MAX_ROTORS),
    }
}

layout! {
    /// One recorded tick of one vehicle in the simulator's block loop (`Sim.run_block`):
    /// the rows of the other layouts side by side, as they stood at the end of the tick.
    record {
        /// The truth state (`truth`).
        TRUTH = "truth" (super::truth::WIDTH),
        /// The sensor bus after the attacks (`bus`).
        BUS = "bus" (super::bus::WIDTH),
        /// The flight software's commands and fused attitude (`control`).
        CONTROL = "control" (super::control::WIDTH),
        /// The reference (`reference`).
        REFERENCE = "reference" (super::reference::WIDTH),
        /// The guard's diagnostics (`diag`; zeros without a guard).
        DIAG = "diag" (super::diag::WIDTH),
        /// The guard's feedback (`feedback`; zeros without a guard).
        FEEDBACK = "feedback" (super::feedback::WIDTH),
    }
}

/// The `fresh` bits of a frame (`imuguard_core::guard::fresh`), by name; the bits of the
/// `faults` and `stale` diagnostics are the same.
pub const FRESH: &[(&str, u8)] = &[
    ("gyro", imuguard_core::guard::fresh::GYRO),
    ("accel", imuguard_core::guard::fresh::ACCEL),
    ("attitude", imuguard_core::guard::fresh::ATTITUDE),
    ("heading", imuguard_core::guard::fresh::HEADING),
    ("position", imuguard_core::guard::fresh::POSITION),
    ("velocity", imuguard_core::guard::fresh::VELOCITY),
];

/// The names of `imuguard_core::Sensor` codes 1 to 4 (0: none), as the `isolated`
/// diagnostic reports them.
pub const SENSORS: [&str; 4] = ["imu", "position", "compass", "actuator"];

/// The detector's rules by their codes (`imuguard_core::Rule`, from 0: none), as
/// `Guard.diagnostics` names them.
pub const RULES: [&str; 14] = [
    "none",
    "rates",
    "position",
    "heading",
    "heading_drift",
    "cross_impulse",
    "cross_persist",
    "attitude_cross",
    "ins_step",
    "motor",
    "paper_chattering",
    "paper_heading",
    "paper_position",
    "largest_ratio",
];
const _: () = assert!(imuguard_core::Rule::LargestRatio as usize == RULES.len() - 1);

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
    ("record", record::FIELDS, record::WIDTH),
];

const _: () = {
    assert!(diag::RATIO + 5 == diag::CH && imuguard_core::guard::GROUPS == 5);
    assert!(state::WIDTH == svsf_core::NX && truth::WIDTH == quadsim::NS);
};

/// `ncols` consecutive columns from `at`, as a range.
#[inline]
pub const fn cols(at: usize, n: usize) -> core::ops::Range<usize> {
    at..at + n
}
