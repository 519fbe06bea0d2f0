/*
 * Calling the imuguard guard from C firmware through include/imuguard.h.
 *
 * imuguard_c_example() initialises a guard for the paper vehicle preset (125 g) with its
 * (paper-vehicle) thresholds, flies 2 s of synthetic hover frames at 1 kHz (position fixes at
 * 50 Hz with a 25 ms delay, compass at 100 Hz, fused attitude at 400 Hz), then a 0.5 rad/s
 * pitch-rate gyro bias, and checks what the guard says: nominal in hover, the IMU isolated
 * and the recovery feeding the controller under the attack, and the status codes of bad calls.
 * It returns 0 when every check holds, else the number of the failed check.
 *
 * Built by the QEMU firmware (firmware/, arm-none-eabi-gcc, Cortex-M4F hard float) and by
 * scripts/embedded-report. Units SI, NED/FRD, rad, us (see the header).
 */
#include "imuguard.h"

static ImuguardStorage guard;

static ImuguardFrame hover_frame(uint32_t k, float hover)
{
    ImuguardFrame f = {0};
    f.t_us = k * 1000u;
    f.accel[2] = -9.80665f;
    f.position[2] = -1.0f;
    f.position_time_us = k * 1000u - 25000u;
    f.fresh = IMUGUARD_FRESH_GYRO | IMUGUARD_FRESH_ACCEL;
    if (k % 5u != 0u && k % 5u != 2u) f.fresh |= IMUGUARD_FRESH_ATTITUDE;
    if (k % 10u == 0u) f.fresh |= IMUGUARD_FRESH_HEADING;
    if (k % 20u == 0u) f.fresh |= IMUGUARD_FRESH_POSITION;
    for (int i = 0; i < 4; i++) f.u_prev[i] = hover;
    return f;
}

int imuguard_c_example(void)
{
    ImuguardParams params;
    ImuguardConfig config;
    ImuguardOutput out;
    if (imuguard_params_paper(&params) != IMUGUARD_OK) return 1;
    if (imuguard_config_default(&config) != IMUGUARD_OK) return 2;
    if (imuguard_state_bytes() > sizeof(ImuguardStorage)) return 3;

    /* Not initialised yet: refused. */
    ImuguardFrame f = hover_frame(1, 0.5f);
    if (imuguard_step(&guard, &f, &out) != IMUGUARD_ERR_NOT_INITIALISED) return 4;
    /* A bad configuration: refused. */
    ImuguardParams bad = params;
    bad.mass = -1.0f;
    if (imuguard_init(&guard, &bad, &config) != IMUGUARD_ERR_CONFIG) return 5;
    if (imuguard_init(&guard, &params, (const ImuguardConfig *)0) != IMUGUARD_ERR_NULL) return 6;

    if (imuguard_init(&guard, &params, &config) != IMUGUARD_OK) return 7;
    /* Hover command: thrust = weight, thrust_coeff * u^2 per motor. */
    float w = params.mass * params.gravity / (4.0f * params.thrust_coeff);
    float hover = 0.5f;
    for (int i = 0; i < 30; i++) hover = 0.5f * (hover + w / hover); /* sqrt by Newton */

    for (uint32_t k = 1; k <= 2000u; k++) {
        f = hover_frame(k, hover);
        if (imuguard_step(&guard, &f, &out) != IMUGUARD_OK) return 8;
    }
    if (out.state != IMUGUARD_DETECTION_STATE_NOMINAL) return 9;
    if (out.source != IMUGUARD_FEEDBACK_SOURCE_IMU) return 10;

    for (uint32_t k = 2001; k <= 2500u; k++) {
        f = hover_frame(k, hover);
        f.gyro[1] = 0.5f; /* attack: pitch-rate gyro bias */
        if (imuguard_step(&guard, &f, &out) != IMUGUARD_OK) return 11;
    }
    if (out.isolated != IMUGUARD_SENSOR_IMU) return 12;
    if (out.source != IMUGUARD_FEEDBACK_SOURCE_RECOVERY) return 13;

    uint32_t t_detect, t_isolate;
    uint8_t detected, isolated;
    if (imuguard_events(&guard, &t_detect, &detected, &t_isolate, &isolated) != IMUGUARD_OK) return 14;
    if (!isolated || t_isolate < 2001000u || t_isolate > 2050000u) return 15;

    /* A non-finite sample: reported as a fault, the output still valid. */
    f = hover_frame(2501, hover);
    f.heading = 1.0f / 0.0f;
    f.fresh |= IMUGUARD_FRESH_HEADING;
    if (imuguard_step(&guard, &f, &out) != IMUGUARD_INPUT_FAULT) return 16;
    if (!(out.faults & IMUGUARD_FRESH_HEADING)) return 17;
    if (imuguard_step(&guard, &f, (ImuguardOutput *)0) != IMUGUARD_ERR_NULL) return 18;
    return 0;
}

#ifdef IMUGUARD_EXAMPLE_MAIN
#include <stdio.h>
int main(void)
{
    int r = imuguard_c_example();
    printf("imuguard_c_example: %s (%d)\n", r == 0 ? "ok" : "FAILED", r);
    return r;
}
#endif
