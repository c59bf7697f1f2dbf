//! What the trial loop needs of a plant, for the elastic and the rigid arm alike.

use nalgebra::SVector;

use super::Signal;
use crate::integrator::{rk4_hold, Dynamics};
use crate::plant::{ElasticArm, ElasticState, PlantError, RigidArm, RigidState, SerialChain};

/// A plant the trial loop can drive.
pub trait Arm<const N: usize>: Dynamics<Input = SVector<f64, N>, State: Copy> + Sized {
    /// The rigid-body part (kinematics for the tip).
    fn chain(&self) -> &SerialChain<N>;
    /// At rest at `theta`, with no spring load.
    fn at_rest(&self, theta: SVector<f64, N>) -> Self::State;
    /// Link angles and rates.
    fn links(state: &Self::State) -> (SVector<f64, N>, SVector<f64, N>);
    /// Motor angles and rates, where the arm has elastic joints.
    fn motors(state: &Self::State) -> Option<(SVector<f64, N>, SVector<f64, N>)>;
    /// Every component finite.
    fn is_finite(state: &Self::State) -> bool;
    /// The state as measured: each component passed through `measure(signal, value)`, in the
    /// order θ, θ̇ (then φ, φ̇ for an elastic arm), joint by joint within each signal.
    fn measured(state: &Self::State, measure: impl FnMut(Signal, f64) -> f64) -> Self::State;
    /// The same arm with `mass` kg more at the tip of its last link.
    fn with_payload(&self, mass: f64) -> Result<Self, PlantError>;
    /// Advance one control period `h` in `substeps` RK4 steps with `u` held.
    #[inline]
    fn advance(&self, state: &mut Self::State, u: &SVector<f64, N>, h: f64, substeps: usize) {
        rk4_hold(self, state, u, h, substeps);
    }
}

impl<const N: usize> Arm<N> for ElasticArm<N> {
    fn chain(&self) -> &SerialChain<N> {
        ElasticArm::chain(self)
    }
    fn at_rest(&self, theta: SVector<f64, N>) -> ElasticState<N> {
        self.equilibrium(&theta)
    }
    fn links(x: &ElasticState<N>) -> (SVector<f64, N>, SVector<f64, N>) {
        (x.theta, x.theta_dot)
    }
    fn motors(x: &ElasticState<N>) -> Option<(SVector<f64, N>, SVector<f64, N>)> {
        Some((x.phi, x.phi_dot))
    }
    fn is_finite(x: &ElasticState<N>) -> bool {
        x.is_finite()
    }
    fn measured(x: &ElasticState<N>, mut measure: impl FnMut(Signal, f64) -> f64) -> ElasticState<N> {
        let theta = x.theta.map(|v| measure(Signal::Theta, v));
        let theta_dot = x.theta_dot.map(|v| measure(Signal::ThetaDot, v));
        let phi = x.phi.map(|v| measure(Signal::Phi, v));
        let phi_dot = x.phi_dot.map(|v| measure(Signal::PhiDot, v));
        ElasticState { theta, theta_dot, phi, phi_dot }
    }
    fn with_payload(&self, mass: f64) -> Result<Self, PlantError> {
        let mut params = *self.params();
        match &mut params.spatial {
            Some(s) => *s = s.with_tip_mass(mass),
            None => params.links.tip_masses[N - 1] += mass,
        }
        ElasticArm::new(params)
    }
}

impl<const N: usize> Arm<N> for RigidArm<N> {
    fn chain(&self) -> &SerialChain<N> {
        RigidArm::chain(self)
    }
    fn at_rest(&self, theta: SVector<f64, N>) -> RigidState<N> {
        RigidState::at_rest(theta)
    }
    fn links(x: &RigidState<N>) -> (SVector<f64, N>, SVector<f64, N>) {
        (x.theta, x.theta_dot)
    }
    fn motors(_: &RigidState<N>) -> Option<(SVector<f64, N>, SVector<f64, N>)> {
        None
    }
    fn is_finite(x: &RigidState<N>) -> bool {
        x.is_finite()
    }
    fn measured(x: &RigidState<N>, mut measure: impl FnMut(Signal, f64) -> f64) -> RigidState<N> {
        let theta = x.theta.map(|v| measure(Signal::Theta, v));
        let theta_dot = x.theta_dot.map(|v| measure(Signal::ThetaDot, v));
        RigidState { theta, theta_dot }
    }
    fn with_payload(&self, mass: f64) -> Result<Self, PlantError> {
        let mut params = *self.params();
        match &mut params.spatial {
            Some(s) => *s = s.with_tip_mass(mass),
            None => params.links.tip_masses[N - 1] += mass,
        }
        RigidArm::new(params)
    }
}
