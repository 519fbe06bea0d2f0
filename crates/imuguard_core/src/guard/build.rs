//! Building the guard: [`Guard::validate`] checks everything, [`Guard::init_at`] writes the
//! guard into caller memory in place (firmware set-up runs on a work queue's stack of a few
//! KiB: the C ABI's `imuguard_init` uses under 1 KiB), [`Guard::new`] returns it by value.

use core::mem::MaybeUninit;
use core::ptr::addr_of_mut;

use super::actuator::ActuatorTest;
use super::cross::CrossCheck;
use super::detector::{ticks_of, Detector, DRIFT_HOLD_S};
use super::drift::HeadingDrift;
use super::ins::InsStep;
use super::stale::StaleMonitor;
use super::trust::Trust;
use super::{DetectorConfig, DetectorKind, Guard, GuardConfig, Rule, Sensor, GROUPS};
use crate::recovery::RecoveryCore;
use svsf_core::residual::SENSOR_GROUPS;
use svsf_core::{Error, Field, Svsf, VehicleParams};

impl<const W: usize, const H: usize> Guard<W, H> {
    /// A guard for the vehicle `params`, or the error naming the bad field.
    pub fn new(params: VehicleParams, cfg: GuardConfig) -> Result<Self, Error> {
        let mut slot = MaybeUninit::uninit();
        Self::init_at(&mut slot, &params, &cfg)?;
        // SAFETY: `init_at` returned Ok: it wrote every field.
        #[allow(unsafe_code)]
        Ok(unsafe { slot.assume_init() })
    }

    /// Check what [`Guard::new`] would be given, nothing built: Ok exactly when `new` would
    /// succeed, else the error naming the first bad field.
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn validate(params: &VehicleParams, cfg: &GuardConfig) -> Result<(), Error> {
        cfg.detector.validate()?;
        if cfg.svsf.dt != cfg.recovery.dt {
            return Err(Error::InvalidConfig(Field::RecoveryDt));
        }
        // (Whether the chattering estimator runs is not checked.)
        Svsf::<W, SENSOR_GROUPS>::validate(params, &cfg.svsf)?;
        RecoveryCore::<H>::validate(params, &cfg.recovery)
    }

    /// [`Guard::new`] written into `slot` in place: no copy of the guard (4 KiB) on the stack,
    /// for firmware whose set-up runs on a work queue's stack of a few KiB (the C ABI's
    /// `imuguard_init`). On an error nothing is written: `slot` keeps what it held.
    #[cfg_attr(
        all(target_os = "none", imuguard_size_setup),
        optimize(size),
        inline(never)
    )] // set-up, not the 1 kHz path
    #[allow(unsafe_code)]
    pub fn init_at<'a>(
        slot: &'a mut MaybeUninit<Self>,
        params: &VehicleParams,
        cfg: &GuardConfig,
    ) -> Result<&'a mut Self, Error> {
        // Every check first, so that a failure writes nothing.
        Self::validate(params, cfg)?;
        let p = slot.as_mut_ptr();
        // SAFETY: every field is written before the reference is formed (the estimator and the
        // recovery in place, through their own `init_at`; both validated above, so neither
        // fails). A field added to the struct must be added here: a test builds the guard
        // over two byte patterns and compares the two.
        unsafe {
            let svsf = Svsf::<W, SENSOR_GROUPS>::init_at(
                &mut *addr_of_mut!((*p).svsf).cast(),
                params,
                &cfg.svsf,
            )?;
            // The paper's rule reads the chattering: it is computed whatever the setting says.
            if cfg.detector.kind == DetectorKind::Paper {
                svsf.enable_chattering();
            }
            // (The actuator test's directions from the estimator's model. Built again, as
            // before the checks were made once in `Svsf::new`, it cost 0.3 KB more of set-up
            // code.)
            let actuator = addr_of_mut!((*p).actuator);
            actuator.write(ActuatorTest::new());
            (*actuator).prepare(svsf.model());
            // (Its model would be the estimator's, built from the same parameters and tick.)
            RecoveryCore::<H>::init_at(
                &mut *addr_of_mut!((*p).recovery).cast(),
                params,
                &cfg.recovery,
                cfg.recovery_mode,
            )?;
            addr_of_mut!((*p).cfg.detector).write(cfg.detector);
            addr_of_mut!((*p).cfg.fdi).write(cfg.fdi);
            addr_of_mut!((*p).cfg.recover).write(cfg.recover);
            addr_of_mut!((*p).cfg.drift_hold).write(ticks_of(DRIFT_HOLD_S, cfg.svsf.dt));
            addr_of_mut!((*p).ticks).write(0);
            addr_of_mut!((*p).stale).write(StaleMonitor::default());
            addr_of_mut!((*p).ratio).write([0.0; GROUPS]);
            addr_of_mut!((*p).cross).write(CrossCheck::new());
            addr_of_mut!((*p).heading).write(HeadingDrift::new());
            addr_of_mut!((*p).heading_drift).write(0.0);
            addr_of_mut!((*p).ins).write(InsStep::new());
            addr_of_mut!((*p).detector).write(Detector::new());
            addr_of_mut!((*p).isolated).write(Sensor::None);
            addr_of_mut!((*p).event_us).write([0; 2]);
            addr_of_mut!((*p).events).write(0);
            addr_of_mut!((*p).trust).write(Trust::new());
            addr_of_mut!((*p).last_imu).write([0.0; 6]);
            addr_of_mut!((*p).recovering).write(false);
            addr_of_mut!((*p).motor).write(0);
            addr_of_mut!((*p).settling).write(0);
            addr_of_mut!((*p).disturbed).write(false);
            addr_of_mut!((*p).chatter).write([0.0; 3]);
            addr_of_mut!((*p).chattering).write(0);
            addr_of_mut!((*p).rule).write(Rule::None);
            addr_of_mut!((*p).faults).write(0);
            addr_of_mut!((*p).corrected).write(0);
            addr_of_mut!((*p).report_flags).write(0);
            addr_of_mut!((*p).t_us).write(0);
            Ok(slot.assume_init_mut())
        }
    }

    /// Replace the detector's settings and the two switches while flying: nothing of the
    /// state is cleared (the estimator, the statistics, a latched isolation and the recovery
    /// go on). Checked first: on an error the guard is left as it was. The counts are in
    /// ticks of the guard's tick, as at set-up; the paper's rule switches the chattering
    /// estimator on.
    #[cfg_attr(all(target_os = "none", imuguard_size_setup), optimize(size))] // set-up, not the 1 kHz path
    pub fn set_detector(
        &mut self,
        detector: &DetectorConfig,
        fdi: bool,
        recover: bool,
    ) -> Result<(), Error> {
        detector.validate()?;
        if detector.kind == DetectorKind::Paper {
            self.svsf.enable_chattering();
        }
        self.cfg.detector = *detector;
        self.cfg.fdi = fdi;
        self.cfg.recover = recover;
        Ok(())
    }
}
