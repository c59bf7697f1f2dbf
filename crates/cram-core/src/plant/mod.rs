//! The plants: Spong's reduced model of an n-link elastic-joint arm (Section 3 of the paper,
//! `docs/model.md`) and the rigid arm of Section 2, on either link model: the planar chain of
//! rods of the paper ([`PlanarChain`]) or a spatial chain of revolute joints as a URDF describes
//! it ([`SpatialChain`]).

mod chain;
mod elastic;
mod rigid;
mod serial;
mod spatial;
mod state;
#[cfg(feature = "urdf")]
mod urdf;

pub(crate) use chain::{axpy, per_joint, rk4_combine, sin_cos_shifted, TwoLink};
pub use chain::{LinkConfig, PlanarChain};
pub use elastic::{ElasticArm, ElasticArmConfig, Mode};
pub use rigid::{RigidArm, RigidArmConfig};
pub use serial::SerialChain;
pub use spatial::{rpy_matrix, SpatialChain, SpatialChainConfig};
pub use state::{ElasticState, RigidState};
#[cfg(feature = "urdf")]
pub use urdf::{UrdfChain, UrdfError, UrdfJoint};

use crate::validate::ValueError;

/// Why a plant could not be built or evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// A physical parameter is out of range; the message names it.
    #[error("invalid arm parameter: {0}")]
    Parameter(#[from] ValueError),
    /// A state or input slice has the wrong length.
    #[error("`{field}` must have length {expected}, got {actual}")]
    Length { field: &'static str, expected: usize, actual: usize },
    /// The linearisation's eigen-decomposition did not converge.
    #[error("modal analysis failed: {0}")]
    Modes(&'static str),
}
