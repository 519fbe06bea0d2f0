# imuguard's diagnostics record (ImuguardDiagnostics, include/imuguard.h), one uORB topic.
#
# PX4's message generator orders the fields by the size of their element type, largest
# first, keeping the order of the file among equals, and pads the end to 8 bytes. This file
# declares them in that order, so the generated struct imuguard_status_s is `timestamp`
# followed by ImuguardDiagnostics byte for byte (144 bytes, no padding): fill it with
# imuguard_diagnostics(&guard, (ImuguardDiagnostics *)&msg.t_us). A test of the C ABI
# (the_diagnostics_record_is_one_uorb_topic) reads this file, lays it out as the generator
# does and compares every offset with the C struct's.
#
# Units SI; times in the frame's wrapping microseconds; angles rad; rates rad/s.

uint64 timestamp                  # time since system start (us), PX4's

uint32 t_us                       # time of the guard's last tick (us, the frame's clock)
uint32 ticks                      # ticks since init or reset (saturating)
float32[12] innovation            # z - x_prior per state [x y z vx vy vz roll pitch yaw p q r], from each state's last correction (this tick's where `corrected` has its bit)
float32[5] ratio                  # mean squared innovation over nominal per group: position, roll/pitch, heading, rates, cross-check
float32 heading_drift             # long-window heading test over its nominal
float32[2] ins                    # INS step test GLRs over their thresholds (0: off)
float32[3] chatter                # chattering signals CH_p, CH_q, CH_r (rad/s per tick)
float32 motor_efficiency          # failing motor's estimated efficiency (1: none)
uint32 detection_us               # first anomaly (us), valid with events bit DETECTED
uint32 isolation_us               # isolation (us), valid with events bit ISOLATED
uint32 correction_age_us          # time since the recovery's last aligned fit (us; 4294967295: none)

uint16 corrected                  # states corrected on the estimator's last tick (bit j: state j)
uint16 skipped                    # position fits the recovery could not align
uint16 run                        # ticks of the current anomalous run

uint8 state                       # STATE_*
uint8 source                      # SOURCE_*
uint8 isolated                    # SENSOR_*
uint8 isolated_motor              # failing motor, from 1 in PX4 order (0: none)
uint8 rule                        # RULE_*: the rule that made the isolation
uint8 anomaly                     # anomaly bits: the groups, 5 heading drift, 6 INS step
uint8 chattering                  # chattering bits p, q, r
uint8 faults                      # non-finite channels (IMUGUARD_FRESH_* bits), 64 a bad motor command
uint8 stale                       # stale channels (IMUGUARD_FRESH_* bits)
uint8 report_flags                # estimator flags: 1 motor clamped, 2 gimbal clamped, 4 state reset
uint8 events                      # 1 DETECTED, 2 ISOLATED
uint8 health                      # 1 USABLE, 2 READY (the recovery)
uint8 health_reason               # IMUGUARD_HEALTH_*: why not usable (feeding back) or not ready (idle)
uint8 reserved                    # zero

uint8 STATE_WARMUP = 0
uint8 STATE_NOMINAL = 1
uint8 STATE_ANOMALY = 2
uint8 STATE_ISOLATED = 3
uint8 SOURCE_IMU = 0
uint8 SOURCE_RECOVERY = 1
uint8 SOURCE_HELD = 2
uint8 SENSOR_NONE = 0
uint8 SENSOR_IMU = 1
uint8 SENSOR_POSITION = 2
uint8 SENSOR_COMPASS = 3
uint8 SENSOR_ACTUATOR = 4
uint8 RULE_NONE = 0
uint8 RULE_RATES = 1
uint8 RULE_POSITION = 2
uint8 RULE_HEADING = 3
uint8 RULE_HEADING_DRIFT = 4
uint8 RULE_CROSS_IMPULSE = 5
uint8 RULE_CROSS_PERSIST = 6
uint8 RULE_ATTITUDE_CROSS = 7
uint8 RULE_INS_STEP = 8
uint8 RULE_MOTOR = 9
uint8 RULE_PAPER_CHATTERING = 10
uint8 RULE_PAPER_HEADING = 11
uint8 RULE_PAPER_POSITION = 12
uint8 RULE_LARGEST_RATIO = 13
