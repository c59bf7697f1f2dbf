//! Config → built parts: every section checked, the budget kept, the arm and the controller
//! paired by kind.

use std::sync::atomic::{AtomicUsize, Ordering};

use super::config::{ArmConfig, ControllerConfig, ExperimentConfig};
use super::dispatch::{AnyController, AnyLearner, ElasticLaw, RigidLaw};
use super::{ExperimentError, MAX_REALIZATIONS, MAX_TRIAL_STEPS};
use crate::budget::{self, BudgetError};
use crate::controller::{JointPd, ModelBased, MotorPd, Neuroadaptive, RigidNeuroadaptive};
use crate::network::CramConfig;
use crate::plant::{ElasticArm, RigidArm};
use crate::trajectory::{AnyTrajectory, Trajectory};
use crate::trial::{Controller, PayloadTime, TrialLog, MAX_TABLE_STEPS};

/// Experiments built so far in this process (see [`builds`]).
static BUILDS: AtomicUsize = AtomicUsize::new(0);

/// How many experiments this process has built (learners and controllers, networks allocated):
/// lets a test check that a run builds its experiment once.
pub fn builds() -> usize {
    BUILDS.load(Ordering::Relaxed)
}

impl<const N: usize> ExperimentConfig<N> {
    /// Build the learner this experiment describes: its controller
    /// ([`build_controller`](Self::build_controller)), with the arm as the plant.
    pub fn build(&self) -> Result<AnyLearner<N>, ExperimentError> {
        Ok(AnyLearner::around(self.build_controller()?, Vec::new()))
    }

    /// Build the controller alone, bound to this experiment's trajectory and period, for a
    /// loop that drives its own plant; the arm serves as its model (tip kinematics, start).
    pub fn build_controller(&self) -> Result<AnyController<N>, ExperimentError> {
        let (trajectory, pair) = self.parts()?;
        BUILDS.fetch_add(1, Ordering::Relaxed);
        Ok(match pair {
            ArmAndController::Elastic(arm, c) => {
                AnyController::Elastic(Controller::new(arm, c, trajectory, self.trial.clone()))
            }
            ArmAndController::Rigid(arm, c) => {
                AnyController::Rigid(Controller::new(arm, c, trajectory, self.trial.clone()))
            }
        })
    }

    /// Check every section as [`build`](Self::build) does, allocating no network (the
    /// networks' configs are checked, not built).
    pub fn validate(&self) -> Result<(), ExperimentError> {
        self.checked_trajectory()?;
        match (&self.arm, &self.controller) {
            (ArmConfig::Elastic(params), ControllerConfig::Neuroadaptive(c)) => {
                ElasticArm::new(*params)?;
                Ok(c.check()?)
            }
            (ArmConfig::Rigid(params), ControllerConfig::RigidNeuroadaptive(c)) => {
                RigidArm::new(*params)?;
                Ok(c.check()?)
            }
            // The other controllers hold no network: building them is checking them.
            _ => self.parts().map(|_| ()),
        }
    }

    /// The trajectory, checked with the trial settings against it and the budget.
    fn checked_trajectory(&self) -> Result<AnyTrajectory<N>, ExperimentError> {
        // Names key result files and tables: a control character (NUL above all) would corrupt them.
        if let Some((i, c)) = self.name.char_indices().find(|(_, c)| c.is_control()) {
            return Err(ExperimentError::Name(format!(
                "must not contain control characters, got {:?} at byte {i} of {:?}",
                c, self.name
            )));
        }
        self.trial.validate(N)?;
        if !(1..=MAX_REALIZATIONS).contains(&self.realizations) {
            return Err(ExperimentError::Realizations(self.realizations));
        }
        let trajectory = self.trajectory.build()?;
        if self.trial.payload.mass > 0.0
            && self.trial.payload.at == PayloadTime::Stop
            && trajectory.stop_command().is_none()
        {
            return Err(ExperimentError::PayloadWithoutStop);
        }
        let steps = trajectory.duration() / self.trial.period;
        if steps.is_nan() || steps > MAX_TRIAL_STEPS as f64 {
            return Err(ExperimentError::TooLong { steps, max: MAX_TRIAL_STEPS });
        }
        if self.trial.period > trajectory.duration() {
            return Err(ExperimentError::PeriodTooLong { period: self.trial.period, duration: trajectory.duration() });
        }
        self.check_budget(steps.round().max(1.0) as usize)?;
        Ok(trajectory)
    }

    /// The trajectory, the arm and the controller, each built and checked.
    fn parts(&self) -> Result<(AnyTrajectory<N>, ArmAndController<N>), ExperimentError> {
        let trajectory = self.checked_trajectory()?;
        let pair = match &self.arm {
            ArmConfig::Elastic(params) => {
                let arm = ElasticArm::new(*params)?;
                let controller = match &self.controller {
                    ControllerConfig::Neuroadaptive(c) => {
                        // Scheme F's gains and cells follow the trajectory (`Fit`).
                        ElasticLaw::Neuroadaptive(Neuroadaptive::new(c.fitted_within(
                            &arm,
                            &trajectory,
                            self.trial.period,
                            &self.trial.actuator.torque_limit,
                        ))?)
                    }
                    ControllerConfig::ModelBased(c) => {
                        let model = match c.model {
                            Some(params) => ElasticArm::new(params).map_err(ExperimentError::Model)?,
                            None => arm,
                        };
                        ElasticLaw::ModelBased(ModelBased::new(*c, model)?)
                    }
                    ControllerConfig::MotorPd(c) => ElasticLaw::MotorPd(MotorPd::new(*c)?),
                    other => return Err(mismatch(other, "rigid", "elastic")),
                };
                ArmAndController::Elastic(arm, controller)
            }
            ArmConfig::Rigid(params) => {
                let arm = RigidArm::new(*params)?;
                let controller = match &self.controller {
                    ControllerConfig::RigidNeuroadaptive(c) => {
                        RigidLaw::Neuroadaptive(RigidNeuroadaptive::new(c.clone())?)
                    }
                    ControllerConfig::JointPd(c) => RigidLaw::JointPd(JointPd::new(*c)?),
                    other => return Err(mismatch(other, "elastic", "rigid")),
                };
                ArmAndController::Rigid(arm, controller)
            }
        };
        Ok((trajectory, pair))
    }
}

/// A built arm with a controller of its kind.
#[allow(clippy::large_enum_variant)] // transient (building)
enum ArmAndController<const N: usize> {
    Elastic(ElasticArm<N>, ElasticLaw<N>),
    Rigid(RigidArm<N>, RigidLaw<N>),
}

impl<const N: usize> ExperimentConfig<N> {
    /// The memory and work one learner of this experiment may need, all sizes together:
    /// its networks at their `max_cells`, the tabulated trajectory and a trial's log
    /// (`steps` control periods); and a trial's RK4 steps.
    fn check_budget(&self, steps: usize) -> Result<(), BudgetError> {
        let substeps = self.trial.substeps;
        budget::check_work(
            "trial.substeps",
            || format!("{steps} control periods × {substeps} substeps"),
            steps as f64 * substeps as f64,
        )?;
        let networks: Vec<CramConfig> = match &self.controller {
            ControllerConfig::Neuroadaptive(c) => {
                c.networks.iter().enumerate().map(|(i, p)| p.cram_config(N, (i + 2) * N)).collect()
            }
            ControllerConfig::RigidNeuroadaptive(c) => vec![c.network.cram_config(N, 2 * N)],
            _ => Vec::new(),
        };
        let nets = networks.iter().fold(0u128, |sum, c| sum.saturating_add(c.footprint()));
        let tip_dims = match &self.arm {
            ArmConfig::Elastic(p) if p.spatial.is_some() => 3,
            ArmConfig::Rigid(p) if p.spatial.is_some() => 3,
            _ => 2,
        };
        let log = TrialLog::bytes(N, tip_dims, steps);
        let table = budget::bytes(&[(steps.min(MAX_TABLE_STEPS), 8 * (3 * N + 4))]);
        budget::check_memory(
            "controller.networks",
            || format!("{} networks at their max_cells, a trial log of {steps} periods and its table", networks.len()),
            nets.saturating_add(log).saturating_add(table),
        )
    }
}

pub(super) fn mismatch<const N: usize>(
    c: &ControllerConfig<N>,
    needs: &'static str,
    arm: &'static str,
) -> ExperimentError {
    mismatch_kind(c.kind(), needs, arm)
}

pub(super) fn mismatch_kind(controller: &'static str, needs: &'static str, arm: &'static str) -> ExperimentError {
    ExperimentError::Mismatch { controller, needs, arm }
}
