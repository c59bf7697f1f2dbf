//! Desired joint trajectories `(θ_d, θ̇_d, θ̈_d)(t)`: what the controllers track and what
//! indexes the CRAM networks (`v` of `docs/network.md`).
//!
//! - [`CatchingTask`]: the paper's catching task (Section 5, Fig. 5), reconstructed in
//!   `docs/experiment.md`; two joints.
//! - [`PointToPoint`]: a joint-space rest-to-rest move and hold, any number of joints.
//! - [`SampledTrajectory`]: a user-supplied trajectory sampled at a fixed period, any number of joints.
//! - [`Periodic`]: a periodic excitation (a finite Fourier series per joint, faded in from
//!   rest), any number of joints.
//! - [`TrajectoryConfig`]: the serialisable choice among them for config files, and
//!   [`AnyTrajectory`], its built form, which dispatches by `match` (no `dyn` in the loop).
//!
//! Every [`Trajectory::sample`] is allocation-free and defined for every real `t`.

mod catching;
mod periodic;
mod point_to_point;
mod poly;
mod sampled;

pub use catching::{CatchingTask, CatchingTaskConfig};
pub use periodic::{Periodic, PeriodicConfig, MAX_HARMONICS};
pub use point_to_point::{Blend, PointToPoint, PointToPointConfig};
pub use sampled::{SampledTrajectory, SampledTrajectoryConfig};

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use crate::validate::ValueError;

/// Desired joint trajectory sample at time t.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Desired<const N: usize> {
    /// Desired joint angles θ_d, rad (θ_i relative to link i−1, as in the plant).
    pub theta: SVector<f64, N>,
    /// Desired joint rates θ̇_d, rad/s.
    pub theta_dot: SVector<f64, N>,
    /// Desired joint accelerations θ̈_d, rad/s².
    pub theta_ddot: SVector<f64, N>,
}

impl<const N: usize> Desired<N> {
    /// At rest at `theta`: zero rate and acceleration.
    pub fn at_rest(theta: SVector<f64, N>) -> Self {
        Self { theta, theta_dot: SVector::zeros(), theta_ddot: SVector::zeros() }
    }

    /// Every component is finite.
    pub fn is_finite(&self) -> bool {
        self.theta.iter().chain(self.theta_dot.iter()).chain(self.theta_ddot.iter()).all(|x| x.is_finite())
    }
}

/// A desired joint trajectory over `N` joints.
pub trait Trajectory<const N: usize> {
    /// Length of the trajectory, s.
    fn duration(&self) -> f64;

    /// (θ_d, θ̇_d, θ̈_d) at time t (any real t; outside [0, duration] it holds the end values
    /// with zero rates). Must not allocate. Must be smooth in t (used by central differences
    /// in t). [`SampledTrajectory`] is the exception: it holds its first and last samples as given.
    fn sample(&self, t: f64) -> Desired<N>;

    /// Start of the final hold phase where the desired motion is at rest (for the
    /// residual-vibration metric), if any.
    fn hold_start(&self) -> Option<f64> {
        None
    }

    /// When the stop is commanded (the catch of the catching task), if the trajectory has one:
    /// a payload configured to arrive "at the stop" arrives then.
    fn stop_command(&self) -> Option<f64> {
        None
    }
}

impl<const N: usize, T: Trajectory<N> + ?Sized> Trajectory<N> for &T {
    fn duration(&self) -> f64 {
        (**self).duration()
    }
    fn sample(&self, t: f64) -> Desired<N> {
        (**self).sample(t)
    }
    fn hold_start(&self) -> Option<f64> {
        (**self).hold_start()
    }
    fn stop_command(&self) -> Option<f64> {
        (**self).stop_command()
    }
}

impl<const N: usize, T: Trajectory<N> + ?Sized> Trajectory<N> for Box<T> {
    fn duration(&self) -> f64 {
        (**self).duration()
    }
    fn sample(&self, t: f64) -> Desired<N> {
        (**self).sample(t)
    }
    fn hold_start(&self) -> Option<f64> {
        (**self).hold_start()
    }
    fn stop_command(&self) -> Option<f64> {
        (**self).stop_command()
    }
}

/// Why a trajectory could not be built; every variant names the offending field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrajectoryError {
    /// A scalar parameter is out of range (not finite, not positive, negative).
    #[error("invalid trajectory parameter: {0}")]
    Value(#[from] ValueError),
    /// The catching task's straight tip path leaves the open annulus `(|l1 − l2|, l1 + l2)` the
    /// two-link arm reaches without a singular Jacobian.
    #[error(
        "`{field}`: the tip path reaches radius {radius} m at y = {y} m, outside the arm's \
         non-singular workspace ({min}, {max}) m"
    )]
    Unreachable {
        /// The parameter to change.
        field: &'static str,
        /// Height on the path where the radius is worst, m.
        y: f64,
        /// Distance of that point from the base, m.
        radius: f64,
        /// Inner workspace radius `|l1 − l2|`, m.
        min: f64,
        /// Outer workspace radius `l1 + l2`, m.
        max: f64,
    },
    /// The catching task's stop would be commanded before the speed ramp ends.
    #[error("`stop_y` = {stop_y} m must lie beyond the end of the speed ramp at y = {ramp_end_y} m")]
    StopInRamp {
        /// The requested stop height, m.
        stop_y: f64,
        /// Tip height at the end of the ramp, `start.y + speed·ramp_time/2`, m.
        ramp_end_y: f64,
    },
    /// A trajectory of a fixed number of joints on an arm of another.
    #[error("the {kind} trajectory drives {needs} joints, but the arm has {joints}: give a joint-space trajectory (point_to_point, periodic, sampled)")]
    Joints {
        /// The trajectory's kind.
        kind: &'static str,
        /// Joints it drives.
        needs: usize,
        /// Joints of the arm.
        joints: usize,
    },
    /// An array has the wrong length.
    #[error("`{field}` must have length {expected}, got {actual}")]
    Length {
        /// The array.
        field: &'static str,
        /// Length required (that of `theta`).
        expected: usize,
        /// Length given.
        actual: usize,
    },
    /// A flat row-major array's length is not a whole number of rows of `N` joints.
    #[error("`{field}` has {len} values, not a multiple of the {joints} joints")]
    NotRows {
        /// The array.
        field: &'static str,
        /// Number of values given.
        len: usize,
        /// Number of joints `N`.
        joints: usize,
    },
    /// A sampled trajectory has too few samples to interpolate.
    #[error("`{field}` needs at least {min} samples, got {actual}")]
    TooFewSamples {
        /// The array.
        field: &'static str,
        /// Minimum number of samples.
        min: usize,
        /// Number given.
        actual: usize,
    },
    /// A sample value is NaN or infinite.
    #[error("`{field}`[{sample}][{joint}] must be finite, got {value}")]
    NotFiniteSample {
        /// The array.
        field: &'static str,
        /// Sample (row) index.
        sample: usize,
        /// Joint (column) index.
        joint: usize,
        /// The value.
        value: f64,
    },
    /// A value lies outside its allowed interval.
    #[error("`{field}` must lie in [{min}, {max}], got {value}")]
    OutOfRange {
        /// The parameter.
        field: &'static str,
        /// The value given.
        value: f64,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
}

/// A desired trajectory of `N` joints as written in a config file, tagged by `kind`:
///
/// ```toml
/// [trajectory]
/// kind = "catching"      # every other field optional: the paper's values
/// stop_y = 0.75
/// ```
///
/// `kind = "point_to_point"` takes a [`PointToPointConfig`]; `kind = "periodic"` a
/// [`PeriodicConfig`]; `kind = "sampled"` a [`SampledTrajectoryConfig`] with its arrays
/// written out (`theta = [[θ1, θ2], …]`, likewise `theta_dot`, `theta_ddot`), so a run's log
/// can record exactly what was tracked. Sampled trajectories normally come from the Python
/// boundary ([`SampledTrajectory::from_flat`]) rather than a hand-written file. The catching
/// task is a two-link task: for any other `N` it is refused when built.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TrajectoryConfig<const N: usize = 2> {
    /// The paper's catching task (`docs/experiment.md`); two joints only.
    Catching(CatchingTaskConfig),
    /// A joint-space rest-to-rest move and hold.
    PointToPoint(PointToPointConfig<N>),
    /// A user-supplied sampled trajectory, arrays inline.
    Sampled(SampledTrajectoryConfig<N>),
    /// A periodic excitation: a finite Fourier series per joint, faded in from rest.
    Periodic(PeriodicConfig<N>),
}

impl<const N: usize> Default for TrajectoryConfig<N> {
    /// The paper's catching task.
    fn default() -> Self {
        Self::Catching(CatchingTaskConfig::default())
    }
}

impl<const N: usize> TrajectoryConfig<N> {
    /// The `kind` key.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Catching(_) => "catching",
            Self::PointToPoint(_) => "point_to_point",
            Self::Sampled(_) => "sampled",
            Self::Periodic(_) => "periodic",
        }
    }

    /// Validate and build the trajectory.
    pub fn build(&self) -> Result<AnyTrajectory<N>, TrajectoryError> {
        Ok(match self {
            Self::Catching(p) => {
                if N != 2 {
                    return Err(TrajectoryError::Joints { kind: "catching", needs: 2, joints: N });
                }
                AnyTrajectory::Catching(TwoJoints(CatchingTask::new(*p)?))
            }
            Self::PointToPoint(p) => AnyTrajectory::PointToPoint(PointToPoint::new(*p)?),
            Self::Sampled(p) => AnyTrajectory::Sampled(SampledTrajectory::from_params(p.clone())?),
            Self::Periodic(p) => AnyTrajectory::Periodic(Periodic::new(p.clone())?),
        })
    }
}

/// A two-joint trajectory inside a trajectory of `N` joints: made only for `N = 2` (by
/// [`TrajectoryConfig::build`] or `From<CatchingTask>`), so its samples always fit.
#[derive(Debug, Clone, PartialEq)]
pub struct TwoJoints<T>(T);

impl<T> TwoJoints<T> {
    /// The two-joint trajectory.
    pub fn get(&self) -> &T {
        &self.0
    }
}

/// `d` as a sample of `N` joints (`N = 2` wherever this is called: see [`TwoJoints`]).
#[inline]
fn widen<const N: usize>(d: Desired<2>) -> Desired<N> {
    let fit = |v: SVector<f64, 2>| SVector::<f64, N>::from_fn(|i, _| if i < 2 { v[i] } else { 0.0 });
    Desired { theta: fit(d.theta), theta_dot: fit(d.theta_dot), theta_ddot: fit(d.theta_ddot) }
}

/// A built trajectory of `N` joints of any kind; implements [`Trajectory<N>`] by `match`, so
/// the control loop needs no dynamic dispatch.
#[derive(Debug, Clone, PartialEq)]
pub enum AnyTrajectory<const N: usize = 2> {
    /// The paper's catching task (two joints).
    Catching(TwoJoints<CatchingTask>),
    /// A joint-space rest-to-rest move and hold.
    PointToPoint(PointToPoint<N>),
    /// A user-supplied sampled trajectory.
    Sampled(SampledTrajectory<N>),
    /// A periodic excitation.
    Periodic(Periodic<N>),
}

impl<const N: usize> AnyTrajectory<N> {
    /// The config that rebuilds this trajectory.
    pub fn config(&self) -> TrajectoryConfig<N> {
        match self {
            Self::Catching(t) => TrajectoryConfig::Catching(*t.0.params()),
            Self::PointToPoint(t) => TrajectoryConfig::PointToPoint(*t.params()),
            Self::Sampled(t) => TrajectoryConfig::Sampled(t.params().clone()),
            Self::Periodic(t) => TrajectoryConfig::Periodic(t.params().clone()),
        }
    }
}

impl<const N: usize> Trajectory<N> for AnyTrajectory<N> {
    #[inline]
    fn duration(&self) -> f64 {
        match self {
            Self::Catching(t) => t.0.duration(),
            Self::PointToPoint(t) => t.duration(),
            Self::Sampled(t) => t.duration(),
            Self::Periodic(t) => t.duration(),
        }
    }

    #[inline]
    fn sample(&self, time: f64) -> Desired<N> {
        match self {
            Self::Catching(t) => widen(t.0.sample(time)),
            Self::PointToPoint(t) => t.sample(time),
            Self::Sampled(t) => t.sample(time),
            Self::Periodic(t) => t.sample(time),
        }
    }

    #[inline]
    fn hold_start(&self) -> Option<f64> {
        match self {
            Self::Catching(t) => t.0.hold_start(),
            Self::PointToPoint(t) => t.hold_start(),
            Self::Sampled(t) => t.hold_start(),
            Self::Periodic(t) => t.hold_start(),
        }
    }

    #[inline]
    fn stop_command(&self) -> Option<f64> {
        match self {
            Self::Catching(t) => t.0.stop_command(),
            Self::PointToPoint(t) => t.stop_command(),
            Self::Sampled(t) => t.stop_command(),
            Self::Periodic(t) => t.stop_command(),
        }
    }
}

impl From<CatchingTask> for AnyTrajectory<2> {
    fn from(t: CatchingTask) -> Self {
        Self::Catching(TwoJoints(t))
    }
}

impl<const N: usize> From<PointToPoint<N>> for AnyTrajectory<N> {
    fn from(t: PointToPoint<N>) -> Self {
        Self::PointToPoint(t)
    }
}

impl<const N: usize> From<SampledTrajectory<N>> for AnyTrajectory<N> {
    fn from(t: SampledTrajectory<N>) -> Self {
        Self::Sampled(t)
    }
}

impl<const N: usize> From<Periodic<N>> for AnyTrajectory<N> {
    fn from(t: Periodic<N>) -> Self {
        Self::Periodic(t)
    }
}
