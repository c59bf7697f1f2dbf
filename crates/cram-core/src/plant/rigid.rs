//! The rigid arm of Section 2: the same links with stiff joints, `(M(θ) + J)θ̈ + f(θ, θ̇) = u` (1).

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

use super::chain::per_joint;
use super::elastic::solve_spd;
use super::serial::build_chain;
use super::{
    axpy, rk4_combine, sin_cos_shifted, LinkConfig, PlantError, RigidState, SerialChain, SpatialChainConfig, TwoLink,
};
use crate::integrator::{rk4_hold, rk4_step, Dynamics};
use crate::validate;

/// Physical parameters of the rigid arm. `Default` is Table I with stiff joints.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RigidArmConfig<const N: usize> {
    /// The links: masses, lengths and gravity of the planar rods (written beside the fields
    /// below, not as a table of their own).
    #[serde(flatten)]
    pub links: LinkConfig<N>,
    /// Motor inertias after gear reduction, added to the diagonal of M, kg·m².
    #[serde(default = "rigid_arm_params_defaults::motor_inertias::<N>")]
    #[schemars(with = "Vec<f64>")]
    pub motor_inertias: SVector<f64, N>,
    /// A spatial link model (joint axes, origins and full inertias in 3-D, as from a URDF) that
    /// replaces the planar rods: when set, `link_masses`, `tip_masses`, `lengths` and `gravity`
    /// are not used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spatial: Option<SpatialChainConfig<N>>,
}

crate::field_defaults!(rigid_arm_params_defaults, RigidArmConfig { motor_inertias: SVector<f64, N> } {});

impl<const N: usize> Default for RigidArmConfig<N> {
    fn default() -> Self {
        Self { links: LinkConfig::default(), motor_inertias: per_joint([0.4, 0.2]), spatial: None }
    }
}

impl<const N: usize> RigidArmConfig<N> {
    /// Reject non-physical values, naming the field.
    pub fn validate(&self) -> Result<(), PlantError> {
        self.links.validate()?;
        validate::all_non_negative("motor_inertias", &self.motor_inertias)?;
        Ok(())
    }
}

/// The rigid arm, built from validated parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RigidArmConfig<N>", into = "RigidArmConfig<N>")]
pub struct RigidArm<const N: usize> {
    params: RigidArmConfig<N>,
    chain: SerialChain<N>,
    motor_inertia: SMatrix<f64, N, N>,
    /// The closed form of [`Dynamics::rk4`] for two links in the horizontal plane.
    two_link: Option<TwoLink>,
}

impl RigidArm<2> {
    /// The paper's two-link arm (Table I) with stiff joints.
    pub fn paper() -> Self {
        Self::new(RigidArmConfig::default()).expect("Table I is valid")
    }
}

impl<const N: usize> RigidArm<N> {
    /// Build an arm; fails with the offending parameter named.
    pub fn new(params: RigidArmConfig<N>) -> Result<Self, PlantError> {
        params.validate()?;
        let chain = build_chain(&params.links, params.spatial.as_ref(), &params.motor_inertias)?;
        Ok(Self {
            two_link: chain.two_link(&params.motor_inertias),
            chain,
            motor_inertia: SMatrix::from_diagonal(&params.motor_inertias),
            params,
        })
    }

    /// The parameters it was built from.
    pub fn params(&self) -> &RigidArmConfig<N> {
        &self.params
    }

    /// The rigid-body part of the model.
    pub fn chain(&self) -> &SerialChain<N> {
        &self.chain
    }

    /// Mass matrix including the motor inertias, `M(θ) + J`.
    pub fn mass_matrix(&self, theta: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        self.chain.mass_matrix(theta) + self.motor_inertia
    }

    /// One RK4 step of length `h` with torque `u` held, in place.
    #[inline]
    pub fn step(&self, x: &mut RigidState<N>, u: &SVector<f64, N>, h: f64) {
        rk4_hold(self, x, u, h, 1);
    }

    /// [`rk4_step`] of (1) written out for two links in the horizontal plane, the hot loop: one
    /// `sin_cos` per step (later stages rotate it by their offset of θ2), one division per stage.
    #[inline(always)]
    fn rk4_two_link(&self, tl: &TwoLink, x: &mut RigidState<N>, u: &SVector<f64, N>, h: f64) {
        let u = [u[0], u[1]];
        let (t2, half) = (x.theta[1], 0.5 * h);
        let w1 = [x.theta_dot[0], x.theta_dot[1]];
        let trig = t2.sin_cos();
        let a1 = tl.acceleration(trig, w1, u);
        let w2 = axpy(w1, half, a1);
        let a2 = tl.acceleration(sin_cos_shifted(t2, trig, half * w1[1]), w2, u);
        let w3 = axpy(w1, half, a2);
        let a3 = tl.acceleration(sin_cos_shifted(t2, trig, half * w2[1]), w3, u);
        let w4 = axpy(w1, h, a3);
        let a4 = tl.acceleration(sin_cos_shifted(t2, trig, h * w3[1]), w4, u);
        rk4_combine(&mut x.theta, h, [w1, w2, w3, w4]);
        rk4_combine(&mut x.theta_dot, h, [a1, a2, a3, a4]);
    }

    /// Total energy: kinetic (links and motors) and gravity.
    pub fn energy(&self, x: &RigidState<N>) -> f64 {
        0.5 * x.theta_dot.dot(&(self.mass_matrix(&x.theta) * x.theta_dot)) + self.chain.potential_energy(&x.theta)
    }
}

impl<const N: usize> Dynamics for RigidArm<N> {
    type State = RigidState<N>;
    type Input = SVector<f64, N>;

    #[inline]
    fn derivative(&self, x: &RigidState<N>, u: &SVector<f64, N>) -> RigidState<N> {
        let (m, f) = self.chain.mass_and_bias(&x.theta, &x.theta_dot);
        RigidState { theta: x.theta_dot, theta_dot: solve_spd(m + self.motor_inertia, u - f) }
    }

    #[inline]
    fn rk4(&self, x: &mut RigidState<N>, u: &SVector<f64, N>, h: f64) {
        match &self.two_link {
            Some(tl) => self.rk4_two_link(tl, x, u, h),
            None => rk4_step(self, x, u, h),
        }
    }
}

impl<const N: usize> TryFrom<RigidArmConfig<N>> for RigidArm<N> {
    type Error = PlantError;
    fn try_from(params: RigidArmConfig<N>) -> Result<Self, PlantError> {
        Self::new(params)
    }
}

impl<const N: usize> From<RigidArm<N>> for RigidArmConfig<N> {
    fn from(arm: RigidArm<N>) -> Self {
        arm.params
    }
}
