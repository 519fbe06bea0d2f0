/*
 * A reference integration shaped like a PX4 work-queue module at 400 Hz (docs/integration.md).
 *
 * The module's Run() is scheduled on every new gyro sample (400 Hz, PX4's IMU_GYRO_RATEMAX
 * default). Each input arrives on its own topic at its own rate, as uORB delivers them; Run()
 * copies the ones that updated, builds one ImuguardFrame with their fresh bits, steps the guard
 * and publishes the attitude and the angular velocity the controllers are to use (the IMU's
 * own while it is trusted, the recovered ones once it is isolated), with the guard's status;
 * every fourth Run() it also publishes the diagnostics record for the logger (ImuguardStatus).
 *
 *   topic (PX4 name)              rate    what the guard reads
 *   vehicle_angular_velocity      400 Hz  gyro, body FRD rad/s
 *   vehicle_acceleration          400 Hz  specific force, body FRD m/s^2
 *   vehicle_attitude              200 Hz  q (w, x, y, z), body FRD to NED: the fused attitude
 *   heading (from sensor_mag)      50 Hz  compass heading, rad from north
 *   vehicle_mocap_odometry         50 Hz  position NED m with its timestamp_sample (20 ms old)
 *   actuator_motors               400 Hz  control[] in [0, 1], NaN stopped, THR_MDL_FAC 0.3
 *
 * The world here is a synthetic hover (no simulator): noise from an integer generator, so the
 * run is the same bit for bit on the host and on the Cortex-M4F; at 3 s the gyro's pitch rate
 * is spoofed by +0.5 rad/s (and the fused attitude, driven by it, drifts). The checks: nominal
 * before, the IMU isolated within 50 ms after, the recovered attitude then published and its
 * health usable, the log naming the rule. imuguard_module_example() returns 0 when they hold (else the failed check's
 * number) and a checksum of every published output, which CI compares between the host build
 * and the QEMU firmware (scripts/embedded-report).
 *
 * Build (host): cc -std=c99 -ffp-contract=off -Iinclude -Iexamples/c/px4_module
 *   -DIMUGUARD_MODULE_MAIN examples/c/px4_module/imuguard_module.c libimuguard.a -lm
 * No C library is needed (the firmware has none): copies are written out, and the one square
 * root is Newton's.
 */
#include "imuguard.h"
#include "imuguard_paper_400hz.h"

/* ---- uORB-like topics: the fields the guard reads ---------------------------------------- */
typedef struct { uint64_t timestamp, timestamp_sample; float xyz[3]; } vehicle_angular_velocity_s;
typedef struct { uint64_t timestamp, timestamp_sample; float xyz[3]; } vehicle_acceleration_s;
typedef struct { uint64_t timestamp; float q[4]; } vehicle_attitude_s;
typedef struct { uint64_t timestamp; float heading; } heading_s;
typedef struct { uint64_t timestamp, timestamp_sample; float position[3]; } vehicle_odometry_s;
typedef struct { uint64_t timestamp; float control[12]; } actuator_motors_s;
/* What the module publishes for the controllers. */
typedef struct { uint64_t timestamp; float q[4]; float rates[3]; uint8_t valid, source, state, isolated, reason; }
    guarded_attitude_s;
/* What it logs: the ImuguardStatus topic (ImuguardStatus.msg: PX4's generated struct is its
 * timestamp followed by ImuguardDiagnostics byte for byte). */
typedef struct { uint64_t timestamp; ImuguardDiagnostics d; } imuguard_status_s;
#define STATUS_EVERY 4u /* 100 Hz: the logger's rate, not the loop's */

/* A topic: its last message and a generation counter (orb_check / orb_copy). */
#define TOPIC(T) struct { T msg; uint32_t generation; }
static TOPIC(vehicle_angular_velocity_s) t_gyro;
static TOPIC(vehicle_acceleration_s) t_accel;
static TOPIC(vehicle_attitude_s) t_att;
static TOPIC(heading_s) t_heading;
static TOPIC(vehicle_odometry_s) t_odom;
static TOPIC(actuator_motors_s) t_motors;

/* ---- the module ------------------------------------------------------------------------ */
typedef struct {
    ImuguardStorage guard; /* IMUGUARD_STORAGE_BYTES, 8-byte aligned */
    uint32_t seen_gyro, seen_accel, seen_att, seen_heading, seen_odom, seen_motors;
    ImuguardFrame frame; /* the latest sample of every input */
    ImuguardOutput out;
    guarded_attitude_s published;
    imuguard_status_s status;
    uint32_t runs;
    uint32_t checksum;
} ImuguardModule;

static ImuguardModule module;

static void copy3(float *to, const float *from)
{
    for (int i = 0; i < 3; i++) to[i] = from[i];
}

static float abs_f(float x) { return x < 0.0f ? -x : x; }

static uint32_t fnv(uint32_t h, const void *p, size_t n)
{
    const uint8_t *b = (const uint8_t *)p;
    for (size_t i = 0; i < n; i++) h = (h ^ b[i]) * 16777619u;
    return h;
}

static int module_init(ImuguardModule *m)
{
    /* (The module is a static: zero from the start.) */
    ImuguardConfig config = IMUGUARD_PAPER_CONFIG;
    config.motor_input = IMUGUARD_MOTOR_PX4; /* actuator_motors as it is */
    config.motor_expo = 0.3f;                /* THR_MDL_FAC */
    /* The INS step test off: the Cortex-M4F library is built without it (docs/embedded.md);
     * a firmware with room for it keeps the exported thresholds. */
    config.ins_threshold[0] = config.ins_threshold[1] = 1e30f;
    if (imuguard_abi_version() != IMUGUARD_ABI_VERSION) return -100;
    m->checksum = 2166136261u;
    return imuguard_init(&m->guard, &IMUGUARD_PAPER_PARAMS, &config);
}

/* Run(): on every new gyro sample. */
static int module_run(ImuguardModule *m, uint64_t now)
{
    ImuguardFrame *f = &m->frame;
    f->fresh = 0;
    f->t_us = (uint32_t)now; /* the guard's clock: wrapping microseconds */
    if (t_gyro.generation != m->seen_gyro) {
        m->seen_gyro = t_gyro.generation;
        copy3(f->gyro, t_gyro.msg.xyz);
        f->fresh |= IMUGUARD_FRESH_GYRO;
    }
    if (t_accel.generation != m->seen_accel) {
        m->seen_accel = t_accel.generation;
        copy3(f->accel, t_accel.msg.xyz);
        f->fresh |= IMUGUARD_FRESH_ACCEL;
    }
    if (t_att.generation != m->seen_att) {
        m->seen_att = t_att.generation;
        if (imuguard_euler_of_quaternion(t_att.msg.q, f->attitude) == IMUGUARD_OK) f->fresh |= IMUGUARD_FRESH_ATTITUDE;
    }
    if (t_heading.generation != m->seen_heading) {
        m->seen_heading = t_heading.generation;
        f->heading = t_heading.msg.heading;
        f->fresh |= IMUGUARD_FRESH_HEADING;
    }
    if (t_odom.generation != m->seen_odom) {
        m->seen_odom = t_odom.generation;
        copy3(f->position, t_odom.msg.position);
        f->position_time_us = (uint32_t)t_odom.msg.timestamp_sample; /* measured, not received */
        f->fresh |= IMUGUARD_FRESH_POSITION;
    }
    if (t_motors.generation != m->seen_motors) {
        m->seen_motors = t_motors.generation;
        for (int i = 0; i < IMUGUARD_MAX_ROTORS; i++) f->u_prev[i] = t_motors.msg.control[i];
    }
    int32_t st = imuguard_step(&m->guard, f, &m->out);
    if (st < 0) return (int)st;
    /* Publish: the feedback the controllers use, as a quaternion and rates. */
    guarded_attitude_s *p = &m->published;
    p->timestamp = now;
    if (imuguard_quaternion_of_euler(m->out.feedback.attitude, p->q) != IMUGUARD_OK) return -101;
    copy3(p->rates, m->out.feedback.rates);
    p->valid = m->out.feedback.valid;
    p->source = (uint8_t)m->out.source;
    p->state = (uint8_t)m->out.state;
    p->isolated = (uint8_t)m->out.isolated;
    p->reason = m->out.recovery.reason;
    m->checksum = fnv(m->checksum, p->q, sizeof p->q);
    m->checksum = fnv(m->checksum, p->rates, sizeof p->rates);
    m->checksum = fnv(m->checksum, &p->valid, 5);
    /* The status topic, at the logger's rate: between ticks, none of its cost in the tick. */
    if (++m->runs % STATUS_EVERY == 0u) {
        if (imuguard_diagnostics(&m->guard, &m->status.d) != IMUGUARD_OK) return -102;
        m->status.timestamp = now;
        m->checksum = fnv(m->checksum, &m->status.d, sizeof m->status.d);
    }
    return (int)st;
}

/* ---- the synthetic world --------------------------------------------------------------- */
static uint32_t rng = 12345u;
static float noise(float sigma) /* integer generator: the same on every target */
{
    rng = rng * 1664525u + 1013904223u;
    return sigma * ((float)(int32_t)(rng >> 8) / 8388608.0f - 1.0f);
}

static void publish_world(uint64_t now, uint32_t k, float fused_pitch, float attack, float motor)
{
    t_gyro.msg.timestamp = now;
    t_gyro.msg.timestamp_sample = now - 1000u;
    t_gyro.msg.xyz[0] = noise(0.002f);
    t_gyro.msg.xyz[1] = noise(0.002f) + attack;
    t_gyro.msg.xyz[2] = noise(0.002f);
    t_gyro.generation++;
    t_accel.msg.timestamp = now;
    t_accel.msg.xyz[0] = noise(0.05f);
    t_accel.msg.xyz[1] = noise(0.05f);
    t_accel.msg.xyz[2] = -9.80665f + noise(0.05f);
    t_accel.generation++;
    if (k % 2u == 0u) { /* 200 Hz */
        float e[3] = {noise(0.0001f), fused_pitch + noise(0.0001f), noise(0.0001f)};
        t_att.msg.timestamp = now;
        (void)imuguard_quaternion_of_euler(e, t_att.msg.q);
        t_att.generation++;
    }
    if (k % 8u == 0u) { /* 50 Hz */
        t_heading.msg.timestamp = now;
        t_heading.msg.heading = noise(0.01f);
        t_heading.generation++;
        t_odom.msg.timestamp = now;
        t_odom.msg.timestamp_sample = now - 20000u;
        t_odom.msg.position[0] = noise(0.0005f);
        t_odom.msg.position[1] = noise(0.0005f);
        t_odom.msg.position[2] = -1.0f + noise(0.0005f);
        t_odom.generation++;
    }
    t_motors.msg.timestamp = now;
    for (int i = 0; i < 12; i++) t_motors.msg.control[i] = i < 4 ? motor : __builtin_nanf(""); /* NaN: no motor */
    t_motors.generation++;
}

int imuguard_module_example(uint32_t *checksum)
{
    int st = module_init(&module);
    if (st != IMUGUARD_OK) return 1000 + st;
    /* The hover command in PX4's convention: 0.3 c^2 + 0.7 c = m g / (4 C_L). */
    const ImuguardParams *p = &IMUGUARD_PAPER_PARAMS;
    float t = p->mass * p->gravity / (4.0f * p->thrust_coeff), e = 0.3f;
    float d = (1.0f - e) * (1.0f - e) + 4.0f * e * t, r = 1.0f;
    for (int i = 0; i < 30; i++) r = 0.5f * (r + d / r); /* sqrt by Newton */
    float motor = (-(1.0f - e) + r) / (2.0f * e);
    const uint64_t t0 = 4000000000ull; /* past 2^32 us: the guard's clock wraps meanwhile */
    float fused_pitch = 0.0f;
    uint32_t isolated_at = 0, usable_at = 0;
    for (uint32_t k = 1; k <= 2400u; k++) { /* 6 s at 400 Hz */
        uint64_t now = t0 + (uint64_t)k * 2500u;
        float attack = k > 1200u ? 0.5f : 0.0f; /* from 3 s */
        fused_pitch += attack * 0.0025f;        /* the EKF integrates the spoofed rate */
        publish_world(now, k, fused_pitch, attack, motor);
        st = module_run(&module, now);
        if (st < 0) return 2000 - st;
        if (st != IMUGUARD_OK) return 3;
        const guarded_attitude_s *g = &module.published;
        if (k == 1200u) {
            if (g->state != IMUGUARD_DETECTION_STATE_NOMINAL || g->source != IMUGUARD_FEEDBACK_SOURCE_IMU) return 4;
            if (!g->valid) return 5;
            /* The fallback would work: the recovery is ready. */
            if (!module.out.recovery.ready) return 6;
        }
        if (isolated_at == 0 && g->isolated == IMUGUARD_SENSOR_IMU) isolated_at = k;
        if (isolated_at != 0 && usable_at == 0 && g->valid) usable_at = k;
    }
    if (isolated_at == 0 || isolated_at > 1200u + 20u) return 7; /* within 50 ms */
    if (module.published.source != IMUGUARD_FEEDBACK_SOURCE_RECOVERY) return 8;
    if (usable_at == 0 || usable_at > isolated_at + 200u) return 9; /* usable within 0.5 s */
    /* The log says why: the rates rule (the gyro against the model), at the isolation's time,
     * and the recovery usable. */
    {
        const ImuguardDiagnostics *d = &module.status.d;
        if (d->rule != IMUGUARD_RULE_RATES || (d->events & IMUGUARD_DIAG_ISOLATED) == 0) return 11;
        if (d->isolation_us != (uint32_t)(t0 + (uint64_t)isolated_at * 2500u)) return 12;
        if ((d->health & IMUGUARD_DIAG_USABLE) == 0 || d->state != IMUGUARD_DETECTION_STATE_ISOLATED) return 13;
    }
    /* The recovered attitude is level (the vehicle hovers), not the spoofed drift. */
    if (abs_f(module.out.feedback.attitude[1]) > 0.05f || fused_pitch < 1.0f) return 10;
    *checksum = module.checksum;
    return 0;
}

#ifdef IMUGUARD_MODULE_MAIN
#include <stdio.h>
int main(void)
{
    uint32_t checksum = 0;
    int r = imuguard_module_example(&checksum);
    printf("imuguard_module_example: %s (%d) checksum %08lx\n", r == 0 ? "ok" : "FAILED", r,
           (unsigned long)checksum);
    return r;
}
#endif
