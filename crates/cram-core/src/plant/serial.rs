//! The link model of an arm: the paper's planar chain of rods in closed form, or a spatial chain
//! of revolute joints by the recursive algorithms. One type, so the arms, the controllers and the
//! trial loop serve both; the match per call is negligible beside the dynamics.

use nalgebra::{SMatrix, SVector, Vector3};

use super::{LinkConfig, PlanarChain, PlantError, SpatialChain, SpatialChainConfig, TwoLink};

/// The rigid-body model of a serial chain with `N` revolute joints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SerialChain<const N: usize> {
    /// Planar rods with tip masses, in the horizontal or vertical plane (closed form).
    Planar(PlanarChain<N>),
    /// Joint axes and link inertias in 3-D (CRBA, RNEA).
    Spatial(SpatialChain<N>),
}

macro_rules! forward {
    ($self:ident, $c:ident => $e:expr) => {
        match $self {
            SerialChain::Planar($c) => $e,
            SerialChain::Spatial($c) => $e,
        }
    };
}

impl<const N: usize> SerialChain<N> {
    /// The planar chain of `p`.
    pub fn new(p: &LinkConfig<N>) -> Result<Self, PlantError> {
        PlanarChain::new(p).map(Self::Planar)
    }

    /// The spatial chain of `config`.
    pub fn spatial(config: &SpatialChainConfig<N>) -> Result<Self, PlantError> {
        SpatialChain::new(config).map(Self::Spatial)
    }

    /// Whether the tip moves in a plane (2 coordinates) or in space (3).
    pub fn tip_dims(&self) -> usize {
        match self {
            Self::Planar(_) => 2,
            Self::Spatial(_) => 3,
        }
    }

    /// Mass matrix `M(θ)`.
    pub fn mass_matrix(&self, theta: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        forward!(self, c => c.mass_matrix(theta))
    }

    /// `Ṁ(θ, θ̇)`.
    pub fn mass_matrix_dot(&self, theta: &SVector<f64, N>, theta_dot: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        forward!(self, c => c.mass_matrix_dot(theta, theta_dot))
    }

    /// Mass matrix and bias forces `f(θ, θ̇)` so that `M θ̈ + f = τ`.
    #[inline(always)]
    pub fn mass_and_bias(
        &self,
        theta: &SVector<f64, N>,
        theta_dot: &SVector<f64, N>,
    ) -> (SMatrix<f64, N, N>, SVector<f64, N>) {
        forward!(self, c => c.mass_and_bias(theta, theta_dot))
    }

    /// Gravity torques alone.
    pub fn gravity_torque(&self, theta: &SVector<f64, N>) -> SVector<f64, N> {
        forward!(self, c => c.gravity_torque(theta))
    }

    /// `∂(gravity torque)/∂θ`.
    pub fn gravity_stiffness(&self, theta: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        forward!(self, c => c.gravity_stiffness(theta))
    }

    /// Kinetic energy `½ θ̇ᵀ M θ̇`.
    pub fn kinetic_energy(&self, theta: &SVector<f64, N>, theta_dot: &SVector<f64, N>) -> f64 {
        forward!(self, c => c.kinetic_energy(theta, theta_dot))
    }

    /// Gravitational potential energy.
    pub fn potential_energy(&self, theta: &SVector<f64, N>) -> f64 {
        forward!(self, c => c.potential_energy(theta))
    }

    /// Tip position; `z = 0` for a planar chain.
    #[inline]
    pub fn tip(&self, theta: &SVector<f64, N>) -> Vector3<f64> {
        match self {
            Self::Planar(c) => c.tip(theta).push(0.0),
            Self::Spatial(c) => c.tip(theta),
        }
    }

    /// Tip Jacobian `∂(tip)/∂θ`; a zero third row for a planar chain.
    pub fn jacobian(&self, theta: &SVector<f64, N>) -> SMatrix<f64, 3, N> {
        match self {
            Self::Planar(c) => {
                let j = c.jacobian(theta);
                SMatrix::from_fn(|r, k| if r < 2 { j[(r, k)] } else { 0.0 })
            }
            Self::Spatial(c) => c.jacobian(theta),
        }
    }

    /// Tip position and velocity `J(θ)θ̇` together.
    #[inline]
    pub fn tip_and_velocity(
        &self,
        theta: &SVector<f64, N>,
        theta_dot: &SVector<f64, N>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        match self {
            Self::Planar(c) => {
                let (p, v) = c.tip_and_velocity(theta, theta_dot);
                (p.push(0.0), v.push(0.0))
            }
            Self::Spatial(c) => c.tip_and_velocity(theta, theta_dot),
        }
    }

    /// A fingerprint of the tip kinematics (what tabulated desired tip samples depend on),
    /// computed without allocating.
    pub fn kinematic_key(&self) -> u64 {
        // FNV-1a over the bits of every value the tip position depends on.
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |v: f64| {
            for b in v.to_bits().to_le_bytes() {
                h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
            }
        };
        match self {
            Self::Planar(c) => {
                eat(2.0);
                c.lengths().iter().for_each(|&v| eat(v));
            }
            Self::Spatial(c) => {
                eat(3.0);
                let k = c.config();
                for v in k.origin_xyz.iter().chain(&k.origin_rpy).chain(&k.axes).chain(&k.tip) {
                    eat(*v);
                }
            }
        }
        h
    }

    /// The planar chain, if it is one.
    pub fn planar(&self) -> Option<&PlanarChain<N>> {
        match self {
            Self::Planar(c) => Some(c),
            Self::Spatial(_) => None,
        }
    }

    /// The spatial chain, if it is one.
    pub fn as_spatial(&self) -> Option<&SpatialChain<N>> {
        match self {
            Self::Planar(_) => None,
            Self::Spatial(c) => Some(c),
        }
    }

    /// The closed form of the RK4 hot loop, where it applies.
    pub(crate) fn two_link(&self, motor_inertias: &SVector<f64, N>) -> Option<TwoLink> {
        self.planar().and_then(|c| c.two_link(motor_inertias))
    }
}

/// The chain of an arm: the spatial one when given, else the planar rods of `links`. A spatial
/// chain must have a positive-definite `M(0) + diag(extra)` (every joint moves some inertia).
pub(crate) fn build_chain<const N: usize>(
    links: &LinkConfig<N>,
    spatial: Option<&SpatialChainConfig<N>>,
    extra: &SVector<f64, N>,
) -> Result<SerialChain<N>, PlantError> {
    let Some(config) = spatial else { return SerialChain::new(links) };
    let chain = SerialChain::spatial(config)?;
    let m = chain.mass_matrix(&SVector::zeros()) + SMatrix::from_diagonal(extra);
    if m.cholesky().is_none() {
        let value = m.diagonal().min();
        return Err(crate::validate::ValueError::NotPositive {
            field: "spatial (the mass matrix at zero angles must be positive definite; smallest diagonal entry)",
            value,
        }
        .into());
    }
    Ok(chain)
}
