//! The C ABI's named values: status codes, the ABI version, the stack bounds, the storage's
//! size, and every bit, mask, index and code of the structs (each checked against the core's
//! at compile time).

/// Success.
pub const IMUGUARD_OK: i32 = 0;
/// The step ran and `out` is valid, but a fresh channel of the frame (or a motor command) was
/// not finite: that sensor is reported in `out.faults` and its sample was ignored.
pub const IMUGUARD_INPUT_FAULT: i32 = 1;
/// A pointer argument was NULL.
pub const IMUGUARD_ERR_NULL: i32 = -1;
/// `imuguard_init`: a vehicle parameter or a setting is non-finite or out of range.
pub const IMUGUARD_ERR_CONFIG: i32 = -2;
/// The storage was not initialised by `imuguard_init`, or was overwritten where it is checked:
/// its first word and the word after the state (a canary). A stray write elsewhere inside the
/// state is not detected (a checksum of the whole state every tick would cost more than the
/// tick itself).
pub const IMUGUARD_ERR_NOT_INITIALISED: i32 = -3;
/// A pointer argument is not aligned for its type (the storage: 8 bytes; the others: 4).
pub const IMUGUARD_ERR_ALIGNMENT: i32 = -4;
/// Two arguments overlap in memory (`frame`, `out` and `storage` must be disjoint; so must
/// `params`, `config` and `storage`). Forbidden by the contract, rejected where checked.
pub const IMUGUARD_ERR_ALIASING: i32 = -5;

/// The version of this interface: the layout of every struct, the meaning of every field,
/// code and bit. Changed whenever one changes; a firmware built against one header checks
/// `imuguard_abi_version() == IMUGUARD_ABI_VERSION` before anything else.
pub const IMUGUARD_ABI_VERSION: u32 = 2;

/// `ImuguardStepReport::flags` bit: a motor command was non-finite (its rotor state was held)
/// or outside `[0, 1]` (clamped).
pub const IMUGUARD_REPORT_MOTOR_CLAMPED: u8 = 1;
/// `ImuguardStepReport::flags` bit: the pitch estimate was at the Euler singularity; the
/// kinematics were clamped.
pub const IMUGUARD_REPORT_GIMBAL_CLAMPED: u8 = 2;
/// `ImuguardStepReport::flags` bit: the estimator's state had become non-finite and was reset
/// to the last measurements.
pub const IMUGUARD_REPORT_STATE_RESET: u8 = 4;
/// `ImuguardStepReport::corrected` / `rejected` bits, one per estimator state in the order
/// x, y, z, vx, vy, vz, roll, pitch, yaw, p, q, r (bit 0 = x): the position.
pub const IMUGUARD_STATES_POSITION: u16 = 0x0007;
/// The velocity (corrected by pseudo-measurements; no sensor of the guard measures it).
pub const IMUGUARD_STATES_VELOCITY: u16 = 0x0038;
/// Roll and pitch.
pub const IMUGUARD_STATES_ROLL_PITCH: u16 = 0x00C0;
/// Yaw (the compass).
pub const IMUGUARD_STATES_YAW: u16 = 0x0100;
/// The body rates (the gyro).
pub const IMUGUARD_STATES_RATES: u16 = 0x0E00;
/// `ImuguardOutput::stale` timeouts, us, per channel: gyro, accelerometer, attitude, heading,
/// position (bits 1, 2, 4, 8, 16 of `IMUGUARD_FRESH_*`).
pub const IMUGUARD_STALE_US_GYRO: u32 = 50_000;
/// Accelerometer timeout, us.
pub const IMUGUARD_STALE_US_ACCEL: u32 = 50_000;
/// Fused attitude timeout, us.
pub const IMUGUARD_STALE_US_ATTITUDE: u32 = 250_000;
/// Heading timeout, us.
pub const IMUGUARD_STALE_US_HEADING: u32 = 500_000;
/// Position timeout, us.
pub const IMUGUARD_STALE_US_POSITION: u32 = 500_000;

const _: () = {
    use svsf_core::{flags, mask};
    assert!(IMUGUARD_REPORT_MOTOR_CLAMPED == flags::MOTOR_CLAMPED);
    assert!(IMUGUARD_REPORT_GIMBAL_CLAMPED == flags::GIMBAL_CLAMPED);
    assert!(IMUGUARD_REPORT_STATE_RESET == flags::STATE_RESET);
    assert!(
        IMUGUARD_STATES_POSITION == mask::POSITION && IMUGUARD_STATES_VELOCITY == mask::VELOCITY
    );
    assert!(IMUGUARD_STATES_ROLL_PITCH == mask::ROLL_PITCH && IMUGUARD_STATES_YAW == mask::YAW);
    assert!(IMUGUARD_STATES_RATES == mask::RATES);
    let s = imuguard_core::guard::STALE_US;
    assert!(IMUGUARD_STALE_US_GYRO == s[0] && IMUGUARD_STALE_US_ACCEL == s[1]);
    assert!(IMUGUARD_STALE_US_ATTITUDE == s[2] && IMUGUARD_STALE_US_HEADING == s[3]);
    assert!(IMUGUARD_STALE_US_POSITION == s[4]);
};

/// Ticks the estimator's residual window holds at most (`ImuguardConfig::svsf_window_s`).
pub const IMUGUARD_WINDOW_CAPACITY: usize = 20;
const _: () = assert!(IMUGUARD_WINDOW_CAPACITY == imuguard_core::guard::GUARD_WINDOW_CAPACITY);

/// Number of estimator states (`ImuguardDiagnostics::innovation`): `[x, y, z, vx, vy, vz,
/// roll, pitch, yaw, p, q, r]`, the bit order of the `IMUGUARD_STATES_*` masks.
pub const IMUGUARD_STATES: usize = 12;
const _: () = assert!(IMUGUARD_STATES == svsf_core::NX);

/// `ImuguardDiagnostics::events` bit: `detection_us` holds the first anomaly's time.
pub const IMUGUARD_DIAG_DETECTED: u8 = 1;
/// `ImuguardDiagnostics::events` bit: `isolation_us` holds the isolation's time.
pub const IMUGUARD_DIAG_ISOLATED: u8 = 2;
/// `ImuguardDiagnostics::health` bit: the recovery feeds back and may be flown on
/// (`ImuguardRecoveryHealth::usable`).
pub const IMUGUARD_DIAG_USABLE: u8 = 1;
/// `ImuguardDiagnostics::health` bit: a recovery started now would be corrected
/// (`ImuguardRecoveryHealth::ready`).
pub const IMUGUARD_DIAG_READY: u8 = 2;
const _: () = {
    use imuguard_core::guard::{diagnostics_event as e, diagnostics_health as h};
    assert!(IMUGUARD_DIAG_DETECTED == e::DETECTED && IMUGUARD_DIAG_ISOLATED == e::ISOLATED);
    assert!(IMUGUARD_DIAG_USABLE == h::USABLE && IMUGUARD_DIAG_READY == h::READY);
};

/// Bytes of [`ImuguardStorage`]: the guard's whole state (no other memory is used). 4.75 KiB
/// since the INS step test (4.25 KiB since the guard knew up to 8 motors and tested the
/// actuators; `imuguard_state_bytes` gives the size actually used).
pub const IMUGUARD_STORAGE_BYTES: usize = 4352;

/// The most stack, in bytes, `imuguard_init` uses on the Cortex-M4F library (measured by
/// stack painting under QEMU, `scripts/embedded-report` `stack_bytes_init`, which fails above
/// this). The guard is built in place in the storage, not on the stack.
pub const IMUGUARD_STACK_BYTES_INIT: usize = 1024;
/// The most stack, in bytes, `imuguard_step` uses (`stack_bytes_step`; every other call,
/// `imuguard_reset` included, uses no more).
pub const IMUGUARD_STACK_BYTES_STEP: usize = 1024;

/// `ImuguardFrame::fresh` / `ImuguardOutput::faults` bit: a new gyro sample.
pub const IMUGUARD_FRESH_GYRO: u8 = 1;
/// Bit: a new accelerometer sample.
pub const IMUGUARD_FRESH_ACCEL: u8 = 2;
/// Bit: a new fused attitude from the flight software's attitude filter.
pub const IMUGUARD_FRESH_ATTITUDE: u8 = 4;
/// Bit: a new compass heading.
pub const IMUGUARD_FRESH_HEADING: u8 = 8;
/// Bit: a new position fix (with its measurement time).
pub const IMUGUARD_FRESH_POSITION: u8 = 16;
/// Bit: `ImuguardFrame::velocity` holds the position sensor's velocity with this fix (a GNSS
/// receiver's Doppler velocity, NED m/s, measured at the fix's time).
pub const IMUGUARD_FRESH_VELOCITY: u8 = 32;
/// Number of statistic groups (`ImuguardOutput::ratio`, `ImuguardConfig::nominal/threshold`).
pub const IMUGUARD_GROUPS: usize = 5;
/// Group index (and `ImuguardOutput::anomaly` bit): position.
pub const IMUGUARD_GROUP_POSITION: usize = 0;
/// Group index: roll/pitch (the fused attitude).
pub const IMUGUARD_GROUP_ROLL_PITCH: usize = 1;
/// Group index: heading.
pub const IMUGUARD_GROUP_HEADING: usize = 2;
/// Group index: body rates (the gyro).
pub const IMUGUARD_GROUP_RATES: usize = 3;
/// Group index: the attitude cross-check (fused against position + heading recovered).
pub const IMUGUARD_GROUP_CROSS: usize = 4;

// The C constants are the core's.
const _: () = {
    use imuguard_core::guard::{fresh, GROUPS, GROUP_CROSS, GROUP_HEADING, GROUP_POSITION};
    use imuguard_core::guard::{GROUP_RATES, GROUP_ROLL_PITCH};
    assert!(IMUGUARD_FRESH_GYRO == fresh::GYRO && IMUGUARD_FRESH_ACCEL == fresh::ACCEL);
    assert!(IMUGUARD_FRESH_ATTITUDE == fresh::ATTITUDE && IMUGUARD_FRESH_HEADING == fresh::HEADING);
    assert!(IMUGUARD_FRESH_POSITION == fresh::POSITION && IMUGUARD_GROUPS == GROUPS);
    assert!(IMUGUARD_FRESH_VELOCITY == fresh::VELOCITY);
    assert!(
        IMUGUARD_GROUP_POSITION == GROUP_POSITION && IMUGUARD_GROUP_ROLL_PITCH == GROUP_ROLL_PITCH
    );
    assert!(IMUGUARD_GROUP_HEADING == GROUP_HEADING && IMUGUARD_GROUP_RATES == GROUP_RATES);
    assert!(IMUGUARD_GROUP_CROSS == GROUP_CROSS);
};

/// `ImuguardConfig::detector`: per-sensor innovation tests with the attitude cross-check (ours).
pub const IMUGUARD_DETECTOR_INNOVATION: u8 = 0;
/// `ImuguardConfig::detector`: the paper's residual + chattering rule.
pub const IMUGUARD_DETECTOR_PAPER: u8 = 1;
/// `ImuguardConfig::detector`: residuals alone, each naming its own sensor (baseline).
pub const IMUGUARD_DETECTOR_RESIDUAL_ONLY: u8 = 2;
/// `ImuguardConfig::recovery_mode`: the paper's plain thrust-vector recovery.
pub const IMUGUARD_RECOVERY_PAPER: u8 = 0;
/// `ImuguardConfig::recovery_mode`: the delay-compensated model observer (ours).
pub const IMUGUARD_RECOVERY_OBSERVER: u8 = 1;
/// `ImuguardParams::layout`: quad X, PX4 motor order (4 motors).
pub const IMUGUARD_LAYOUT_QUAD_X: u8 = 0;
/// `ImuguardParams::layout`: quad +, PX4 motor order (4 motors).
pub const IMUGUARD_LAYOUT_QUAD_PLUS: u8 = 1;
/// `ImuguardParams::layout`: hexa X, PX4 motor order (6 motors).
pub const IMUGUARD_LAYOUT_HEXA_X: u8 = 2;
/// `ImuguardParams::layout`: hexa +, PX4 motor order (6 motors).
pub const IMUGUARD_LAYOUT_HEXA_PLUS: u8 = 3;
/// `ImuguardParams::layout`: octo X, PX4 motor order (8 motors).
pub const IMUGUARD_LAYOUT_OCTO_X: u8 = 4;
/// `ImuguardParams::layout`: octo +, PX4 motor order (8 motors).
pub const IMUGUARD_LAYOUT_OCTO_PLUS: u8 = 5;
/// `ImuguardParams::layout`: the table `ImuguardParams::rotors` (`motor_count` of them, 3 to
/// `IMUGUARD_MAX_ROTORS`), as PX4's `CA_ROTORn_*` parameters give it.
pub const IMUGUARD_LAYOUT_CUSTOM: u8 = 6;
/// Size of every motor array (`ImuguardFrame::u_prev`, `ImuguardParams::rotors`); entries past
/// the vehicle's motor count are ignored.
pub const IMUGUARD_MAX_ROTORS: usize = 8;
const _: () = assert!(IMUGUARD_MAX_ROTORS == svsf_core::MAX_ROTORS);

/// `ImuguardOutput::recovery.reason` (`ImuguardRecoveryHealth`): ready (idle) or usable
/// (feeding back).
pub const IMUGUARD_HEALTH_READY: u8 = 0;
/// No fit aligned with the attitude history within `IMUGUARD_MAX_CORRECTION_AGE_US`, and no
/// attempt failed since: the position fixes stopped, or none came yet.
pub const IMUGUARD_HEALTH_NO_FIX: u8 = 1;
/// The last fit was not valid: too few fixes within its span, a gap, or the specific force
/// below the least trusted (near free fall).
pub const IMUGUARD_HEALTH_FIT_INVALID: u8 = 2;
/// The last fit refers to a time older than the attitude history reaches: the position's
/// delay plus the fit's lag exceed the history's span. The recovery cannot correct on this
/// sensor with these settings; docs/integration.md gives the envelope.
pub const IMUGUARD_HEALTH_FIT_TOO_OLD: u8 = 3;
/// Feeding back and ready, but not corrected since it started (the first fix measured after
/// the isolation has not come yet): the feedback is the attitude trusted at the isolation,
/// propagated on the model.
pub const IMUGUARD_HEALTH_STARTING: u8 = 4;
/// How old the last aligned fit may be for the recovery to be ready, us.
pub const IMUGUARD_MAX_CORRECTION_AGE_US: u32 = 500_000;

const _: () = {
    use imuguard_core::recovery::{why, MAX_CORRECTION_AGE_US};
    assert!(IMUGUARD_HEALTH_READY == why::READY && IMUGUARD_HEALTH_NO_FIX == why::NO_FIX);
    assert!(IMUGUARD_HEALTH_FIT_INVALID == why::FIT_INVALID);
    assert!(IMUGUARD_HEALTH_FIT_TOO_OLD == why::FIT_TOO_OLD);
    assert!(IMUGUARD_HEALTH_STARTING == why::STARTING);
    assert!(IMUGUARD_MAX_CORRECTION_AGE_US == MAX_CORRECTION_AGE_US);
};

/// `ImuguardOutput::faults` bit (beside the `IMUGUARD_FRESH_*` channels): a motor command was
/// non-finite (its rotor state held) or outside its range (clamped); `imuguard_step` then
/// returns `IMUGUARD_INPUT_FAULT`.
pub const IMUGUARD_FAULT_MOTORS: u8 = 64;
const _: () = assert!(IMUGUARD_FAULT_MOTORS == imuguard_core::guard::FAULT_MOTORS);

/// `ImuguardConfig::motor_input`: `ImuguardFrame::u_prev` holds the model's command `u` in
/// `[0, 1]`, thrust `thrust_coeff * u^2` (the default).
pub const IMUGUARD_MOTOR_COMMAND: u8 = 0;
/// `u_prev` holds each motor's thrust as a fraction of its full thrust, `[0, 1]`.
pub const IMUGUARD_MOTOR_THRUST: u8 = 1;
/// `u_prev` holds PX4's `actuator_motors.control[]`: `[0, 1]` (the reversible range below 0 is
/// out of range here), NaN for a stopped motor (zero thrust, not a fault), thrust
/// `e c^2 + (1 - e) c` with `e = motor_expo` = `THR_MDL_FAC`.
pub const IMUGUARD_MOTOR_PX4: u8 = 2;
/// `u_prev` holds ArduPilot's actuator outputs (`[0, 1]`, the PWM fraction): over
/// `motor_spin` = `[MOT_SPIN_MIN, MOT_SPIN_MAX]`, then thrust `e c^2 + (1 - e) c` with
/// `e = motor_expo` = `MOT_THST_EXPO`.
pub const IMUGUARD_MOTOR_ARDUPILOT: u8 = 3;
/// `u_prev` holds the PWM pulse widths, us: over `motor_pwm_us` (`[PWM_MIN, PWM_MAX]`), then
/// as `IMUGUARD_MOTOR_ARDUPILOT` (`motor_spin` `[0, 1]` for PX4's PWM outputs).
pub const IMUGUARD_MOTOR_PWM: u8 = 4;
