//! Controllers: the neuroadaptive backstepping schemes A–E of Table II for the elastic-joint
//! arm (Section 3), the rigid-robot variants of Section 2, and the baselines that give them
//! meaning (PD on the motor angles, model-based backstepping).
//!
//! Every controller implements [`FeedbackLaw`]: it is called once per control period with the
//! measured state and the desired trajectory, and writes nothing but its own scratch space.

mod fit;
mod model_based;
mod neuroadaptive;
mod pd;
mod rigid;
mod scheme;

pub use fit::{
    inversion_torque, link_loop_rate, robust_link_cap, spring_mode_rate_squared, torque_limit_factor, Fit,
    TrajectoryExtent, FEEDBACK_TORQUE_MARGIN, REFERENCE_MODE_RATE, REFERENCE_RATE, REFERENCE_SPRING_RATE,
};
pub use model_based::{ModelBased, ModelBasedConfig};
#[cfg(test)]
pub(crate) use neuroadaptive::Previous as NeuroadaptivePrevious;
pub use neuroadaptive::{link_gain_factors, spring_factors, NetworkConfig, Neuroadaptive, NeuroadaptiveConfig};
pub use pd::{JointPd, JointPdConfig, MotorPd, MotorPdConfig};
pub use rigid::{RigidNeuroadaptive, RigidNeuroadaptiveConfig, RobustTerm};
pub use scheme::{Modifications, Scheme};

use nalgebra::SVector;

use crate::network::{Cram, NetworkError};
use crate::trajectory::{Desired, Trajectory};
use crate::validate::ValueError;

/// Why a controller could not be built or could not compute a torque.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControllerError {
    /// A gain or option is out of range; the message names it.
    #[error("invalid controller parameter: {0}")]
    Parameter(#[from] ValueError),
    /// A network could not be built or evaluated.
    #[error("network `{network}`: {source}")]
    Network { network: &'static str, source: NetworkError },
    /// The control period is not positive and finite.
    #[error("control period must be finite and > 0, got {0}")]
    Period(f64),
    /// The networks together may need more memory than the budget.
    #[error(transparent)]
    Budget(#[from] crate::budget::BudgetError),
}

/// Signals a controller exposes for logs and metrics: the norms of the backstepping errors
/// `z1, z2, z3` and of the on-line modelling errors `r1, r2, r3` (zeros where unused).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Signals {
    /// `‖z_i‖`, i = 1..3.
    pub z_norm: [f64; 3],
    /// `‖r_i‖`, i = 1..3.
    pub r_norm: [f64; 3],
}

/// A feedback law called once per control period.
///
/// # Driving a plant of your own
///
/// Any loop can call a controller: measure the state, ask for the torque, hold it for one
/// period while your plant (a model, another simulator, a real arm) moves, repeat. Call
/// [`begin_trial`](Self::begin_trial) before each trial, keep the period fixed, and pass the
/// desired sample of the trajectory at `t`. [`Controller`](crate::trial::Controller)
/// does this bookkeeping (and the trial's metrics) with the same control period the built-in
/// trial runs, so the results of the two agree bitwise on the same plant;
/// `examples/own_plant.rs` drives a plant of its own with it. With the trait alone:
///
/// ```
/// use cram_core::controller::{FeedbackLaw, Neuroadaptive, NeuroadaptiveConfig, Scheme};
/// use cram_core::integrator::rk4_hold;
/// use cram_core::plant::ElasticArm;
/// use cram_core::trajectory::{CatchingTask, Trajectory};
///
/// let plant = ElasticArm::paper(); // stands for yours: only its state is read
/// let task = CatchingTask::paper();
/// let mut controller = Neuroadaptive::new(NeuroadaptiveConfig::paper(Scheme::E)).unwrap();
/// let h = 1e-3;
/// controller.begin_trial();
/// let mut x = plant.equilibrium(&task.sample(0.0).theta);
/// for k in 0..1000 {
///     let t = k as f64 * h;
///     let u = controller.control(t, &x, &task.sample(t), &task, h).unwrap();
///     rk4_hold(&plant, &mut x, &u, h, 1); // your plant's step goes here
/// }
/// assert!(controller.stored_cells() > 0);
/// ```
pub trait FeedbackLaw<const N: usize> {
    /// The plant state it measures.
    type State;

    /// Forget what belongs to one trial (previous samples, evaluation sites); keep what is
    /// learned (weights, cells). Called before every trial.
    fn begin_trial(&mut self);

    /// The torque for the period starting at `t`, given the measured state `x`, the desired
    /// sample at `t` and the trajectory (model-based control differentiates it), with control
    /// period `h`. Allocates nothing.
    fn control<T: Trajectory<N>>(
        &mut self,
        t: f64,
        x: &Self::State,
        desired: &Desired<N>,
        trajectory: &T,
        h: f64,
    ) -> Result<SVector<f64, N>, ControllerError>;

    /// What the actuator made of the last command: the torque it applied (within its torque
    /// and rate limits) and its torque limit per joint (`f64::INFINITY` where none). The trial
    /// loop reports it after every period, so a controller can learn from the torque that
    /// reached the plant and keep its commands inside the limit; the default ignores it.
    fn actuated(&mut self, _applied: &SVector<f64, N>, _torque_limit: &SVector<f64, N>) {}

    /// Norms of the internal errors at the last call.
    fn signals(&self) -> Signals {
        Signals::default()
    }

    /// Cells stored over all networks (0 for a controller without networks).
    fn stored_cells(&self) -> usize {
        0
    }

    /// Euclidean norm of all stored weights (0 for a controller without networks).
    fn weight_norm(&self) -> f64 {
        0.0
    }

    /// The networks, read-only (none for a controller without networks).
    fn networks(&self) -> &[Cram] {
        &[]
    }
}

/// The control period every learning law integrates over must be finite and > 0.
#[inline]
pub(crate) fn check_period(h: f64) -> Result<(), ControllerError> {
    if h > 0.0 && h.is_finite() {
        Ok(())
    } else {
        Err(ControllerError::Period(h))
    }
}

/// The optimal control factor `s` of (33)/(84): 1 when `zᵀΓŵ > 0` (the network term opposes
/// the Lyapunov decrease, so it must be cancelled), `zᵀΓŵ/γ + 1` on the smooth ramp
/// `−γ < zᵀΓŵ ≤ 0`, and 0 below it (the term already helps).
#[inline]
pub fn optimal_factor(z_dot_output: f64, gamma: f64) -> f64 {
    if z_dot_output > 0.0 {
        1.0
    } else if z_dot_output > -gamma {
        z_dot_output / gamma + 1.0
    } else {
        0.0
    }
}

/// The robust term `‖r‖ z/(‖z‖ + ε)` of (46) and (85)–(87).
#[inline]
pub fn robust_term<const N: usize>(r_norm: f64, z: &SVector<f64, N>, epsilon: f64) -> SVector<f64, N> {
    z * (r_norm / (z.norm() + epsilon))
}
