/* The header as a firmware build sees it: compiled as C99 and as C++11 with every warning an
 * error (.ci/run), using every name it defines, so that a macro or a type that only works in
 * one language, or trips -Wconversion where it is used, fails CI. Run on the host too
 * (-DIMUGUARD_HEADER_CHECK_MAIN): the values and the aliasing check. */
#include "imuguard.h"

#define CHECK(name, cond) typedef char imuguard_check_##name[(cond) ? 1 : -1]

CHECK(storage, IMUGUARD_STORAGE_BYTES == IMUGUARD_STORAGE_WORDS * 8);
CHECK(stack, IMUGUARD_STACK_BYTES_INIT <= 1024 && IMUGUARD_STACK_BYTES_STEP <= 1024);
CHECK(abi, IMUGUARD_ABI_VERSION >= 1);
CHECK(groups, IMUGUARD_GROUP_CROSS < IMUGUARD_GROUPS);
CHECK(errors, IMUGUARD_ERR_NULL < 0 && IMUGUARD_ERR_CONFIG < 0 && IMUGUARD_ERR_NOT_INITIALISED < 0
                  && IMUGUARD_ERR_ALIGNMENT < 0 && IMUGUARD_ERR_ALIASING < 0 && IMUGUARD_OK == 0
                  && IMUGUARD_INPUT_FAULT > 0);
CHECK(states, (IMUGUARD_STATES_POSITION | IMUGUARD_STATES_VELOCITY | IMUGUARD_STATES_ROLL_PITCH
               | IMUGUARD_STATES_YAW | IMUGUARD_STATES_RATES) == 0x0FFF);

int imuguard_header_check(struct ImuguardStorage *s);
int imuguard_header_check(struct ImuguardStorage *s) {
    ImuguardParams p;
    ImuguardConfig c;
    ImuguardFrame f;
    ImuguardOutput o;
    uint32_t t_detect = 0, t_isolate = 0;
    uint8_t detected = 0, isolated = 0;
    int32_t st;
    const char *version = imuguard_version();
    if (imuguard_abi_version() != IMUGUARD_ABI_VERSION || version == NULL || version[0] == '\0') {
        return 1;
    }
    if (imuguard_params_paper(&p) != IMUGUARD_OK || imuguard_config_default(&c) != IMUGUARD_OK) {
        return 2;
    }
    c.threshold[IMUGUARD_GROUP_POSITION] = 15.0f;
    c.nominal[IMUGUARD_GROUP_ROLL_PITCH] = c.nominal[IMUGUARD_GROUP_HEADING];
    c.detector = IMUGUARD_DETECTOR_INNOVATION;
    c.recovery_mode = IMUGUARD_RECOVERY_OBSERVER;
    p.layout = IMUGUARD_LAYOUT_QUAD_X;
    c.motor_input = IMUGUARD_MOTOR_PX4;
    c.motor_expo = 1.0f; /* THR_MDL_FAC 1: PX4's command is the model's */
    c.motor_pwm_us[0] = 1000.0f;
    c.motor_pwm_us[1] = 2000.0f;
    c.motor_spin[0] = 0.0f;
    c.motor_spin[1] = 1.0f;
    (void)IMUGUARD_MOTOR_COMMAND; (void)IMUGUARD_MOTOR_THRUST; (void)IMUGUARD_MOTOR_ARDUPILOT;
    (void)IMUGUARD_MOTOR_PWM;
    (void)IMUGUARD_LAYOUT_QUAD_PLUS; (void)IMUGUARD_LAYOUT_HEXA_X; (void)IMUGUARD_LAYOUT_HEXA_PLUS;
    (void)IMUGUARD_LAYOUT_OCTO_X; (void)IMUGUARD_LAYOUT_OCTO_PLUS; (void)IMUGUARD_LAYOUT_CUSTOM;
    (void)IMUGUARD_DETECTOR_PAPER; (void)IMUGUARD_DETECTOR_RESIDUAL_ONLY; (void)IMUGUARD_RECOVERY_PAPER;
    c.recovery_history_spacing_us = 1900u;
    c.recovery_fit_window = 7u;
    {
        char field[24];
        ImuguardConfig bad = c;
        bad.recovery_max_span_s = -1.0f;
        if (imuguard_check(&p, &c, field, sizeof field) != IMUGUARD_OK
            || imuguard_check(&p, &bad, field, sizeof field) != IMUGUARD_ERR_CONFIG || field[0] == '\0') {
            return 11;
        }
    }
    if (imuguard_state_bytes() > (size_t)IMUGUARD_STORAGE_BYTES || imuguard_init(s, &p, &c) != IMUGUARD_OK) {
        return 3;
    }
    f.t_us = 1000u;
    f.gyro[0] = f.gyro[1] = f.gyro[2] = 0.0f;
    f.accel[0] = f.accel[1] = 0.0f;
    f.accel[2] = -9.80665f;
    f.attitude[0] = f.attitude[1] = f.attitude[2] = 0.0f;
    f.heading = 0.0f;
    f.position[0] = f.position[1] = 0.0f;
    f.position[2] = -1.0f;
    f.position_time_us = 0u;
    f.velocity[0] = f.velocity[1] = f.velocity[2] = 0.0f;
    f.fresh = (uint8_t)(IMUGUARD_FRESH_GYRO | IMUGUARD_FRESH_ACCEL | IMUGUARD_FRESH_ATTITUDE
                        | IMUGUARD_FRESH_HEADING | IMUGUARD_FRESH_POSITION);
    (void)IMUGUARD_FRESH_VELOCITY;
    {
        size_t i;
        for (i = 0; i < (size_t)IMUGUARD_MAX_ROTORS; i++) {
            f.u_prev[i] = 0.6f;
        }
    }
    st = imuguard_step(s, &f, &o);
    if (st < 0 || o.source != IMUGUARD_FEEDBACK_SOURCE_IMU || o.state != IMUGUARD_DETECTION_STATE_WARMUP
        || o.isolated != IMUGUARD_SENSOR_NONE || o.feedback.valid != true) {
        return 4;
    }
    (void)IMUGUARD_FEEDBACK_SOURCE_RECOVERY; (void)IMUGUARD_FEEDBACK_SOURCE_HELD;
    (void)IMUGUARD_DETECTION_STATE_NOMINAL; (void)IMUGUARD_DETECTION_STATE_ANOMALY;
    (void)IMUGUARD_DETECTION_STATE_ISOLATED; (void)IMUGUARD_SENSOR_IMU; (void)IMUGUARD_SENSOR_POSITION;
    (void)IMUGUARD_SENSOR_COMPASS; (void)IMUGUARD_SENSOR_ACTUATOR;
    if ((o.report.flags & (IMUGUARD_REPORT_MOTOR_CLAMPED | IMUGUARD_REPORT_GIMBAL_CLAMPED
                           | IMUGUARD_REPORT_STATE_RESET)) != 0) {
        return 5;
    }
    if ((o.report.rejected & IMUGUARD_STATES_RATES) != 0 || (o.stale & IMUGUARD_FRESH_GYRO) != 0
        || (o.faults & IMUGUARD_FAULT_MOTORS) != 0) {
        return 6;
    }
    if (IMUGUARD_STALE_US_GYRO > IMUGUARD_STALE_US_POSITION || IMUGUARD_STALE_US_ACCEL == 0u
        || IMUGUARD_STALE_US_ATTITUDE == 0u || IMUGUARD_STALE_US_HEADING == 0u) {
        return 7;
    }
    /* Idle at the first tick: not feeding back, not ready, no fix yet. */
    if (o.recovery.usable || o.recovery.ready || o.recovery.reason != IMUGUARD_HEALTH_NO_FIX
        || o.recovery.correction_age_us <= IMUGUARD_MAX_CORRECTION_AGE_US) {
        return 10;
    }
    (void)IMUGUARD_HEALTH_READY; (void)IMUGUARD_HEALTH_FIT_INVALID; (void)IMUGUARD_HEALTH_FIT_TOO_OLD;
    (void)IMUGUARD_HEALTH_STARTING;
    {
        uint16_t skipped = o.recovery.skipped;
        (void)skipped;
    }
    {
        /* The diagnostics record after the first tick. */
        ImuguardDiagnostics d;
        if (imuguard_diagnostics(s, &d) != IMUGUARD_OK || d.ticks != 1u || d.t_us != f.t_us
            || d.state != o.state || d.rule != IMUGUARD_RULE_NONE
            || (d.events & (IMUGUARD_DIAG_DETECTED | IMUGUARD_DIAG_ISOLATED)) != 0
            || (d.health & (IMUGUARD_DIAG_USABLE | IMUGUARD_DIAG_READY)) != 0
            || d.health_reason != o.recovery.reason || d.ratio[IMUGUARD_GROUP_RATES] != o.ratio[IMUGUARD_GROUP_RATES]
            || d.innovation[IMUGUARD_STATES - 1] != 0.0f || (d.corrected & IMUGUARD_STATES_RATES) != IMUGUARD_STATES_RATES) {
            return 14;
        }
        (void)IMUGUARD_RULE_RATES; (void)IMUGUARD_RULE_POSITION; (void)IMUGUARD_RULE_HEADING;
        (void)IMUGUARD_RULE_HEADING_DRIFT; (void)IMUGUARD_RULE_CROSS_IMPULSE; (void)IMUGUARD_RULE_CROSS_PERSIST;
        (void)IMUGUARD_RULE_ATTITUDE_CROSS; (void)IMUGUARD_RULE_INS_STEP; (void)IMUGUARD_RULE_MOTOR;
        (void)IMUGUARD_RULE_PAPER_CHATTERING; (void)IMUGUARD_RULE_PAPER_HEADING;
        (void)IMUGUARD_RULE_PAPER_POSITION; (void)IMUGUARD_RULE_LARGEST_RATIO;
        /* Over the storage: refused. */
        if (imuguard_diagnostics(s, (ImuguardDiagnostics *)(void *)s) != IMUGUARD_ERR_ALIASING) {
            return 15;
        }
    }
    if (imuguard_update_detector(s, &c) != IMUGUARD_OK) {
        return 12;
    }
    {
        float q[4], e[3] = {0.1f, -0.2f, 0.3f}, back[3];
        if (imuguard_quaternion_of_euler(e, q) != IMUGUARD_OK || imuguard_euler_of_quaternion(q, back) != IMUGUARD_OK) {
            return 13;
        }
    }
    if (imuguard_events(s, &t_detect, &detected, &t_isolate, &isolated) != IMUGUARD_OK
        || imuguard_reset(s) != IMUGUARD_OK) {
        return 8;
    }
    /* The aliasing check: the output over the frame. */
    if (imuguard_step(s, &f, (ImuguardOutput *)(void *)&f) != IMUGUARD_ERR_ALIASING) {
        return 9;
    }
    return 0;
}

#ifdef IMUGUARD_HEADER_CHECK_MAIN
#include <stdio.h>
int main(void) {
    static ImuguardStorage storage;
    int r = imuguard_header_check(&storage);
    printf("header check: %d\n", r);
    return r;
}
#endif
