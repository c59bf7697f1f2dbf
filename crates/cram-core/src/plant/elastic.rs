//! Spong's reduced model of the elastic-joint arm:
//!
//! `M(θ)θ̈ + f(θ, θ̇) + K(θ − φ) + D(θ̇ − φ̇) = 0` (58) and `Jφ̈ − K(θ − φ) − D(θ̇ − φ̇) = u` (59).

use nalgebra::{DMatrix, SMatrix, SVector};
use serde::{Deserialize, Serialize};

use super::chain::per_joint;
use super::serial::build_chain;
use super::{
    axpy, rk4_combine, sin_cos_shifted, ElasticState, LinkConfig, PlantError, SerialChain, SpatialChainConfig, TwoLink,
};
use crate::integrator::{rk4_hold, rk4_step, Dynamics};
use crate::validate;

/// Physical parameters of the elastic-joint arm. `Default` is Table I of the paper (extra links copy link 2) with
/// the joint damping of `docs/model.md` (damping ratio 0.0015 on both elastic modes at θ = 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ElasticArmConfig<const N: usize> {
    /// The links: masses, lengths and gravity of the planar rods (written beside the fields
    /// below, not as a table of their own).
    #[serde(flatten)]
    pub links: LinkConfig<N>,
    /// Motor inertias after gear reduction, the diagonal of J, kg·m².
    #[serde(default = "elastic_arm_params_defaults::motor_inertias::<N>")]
    #[schemars(with = "Vec<f64>")]
    pub motor_inertias: SVector<f64, N>,
    /// Joint stiffnesses, the diagonal of K, N·m/rad.
    #[serde(default = "elastic_arm_params_defaults::stiffness::<N>")]
    #[schemars(with = "Vec<f64>")]
    pub stiffness: SVector<f64, N>,
    /// Joint damping, the diagonal of D, N·m·s/rad.
    #[serde(default = "elastic_arm_params_defaults::damping::<N>")]
    #[schemars(with = "Vec<f64>")]
    pub damping: SVector<f64, N>,
    /// A spatial link model (joint axes, origins and full inertias in 3-D, as from a URDF) that
    /// replaces the planar rods: when set, `link_masses`, `tip_masses`, `lengths` and `gravity`
    /// are not used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spatial: Option<SpatialChainConfig<N>>,
}

crate::field_defaults!(elastic_arm_params_defaults, ElasticArmConfig { motor_inertias: SVector<f64, N>, stiffness: SVector<f64, N>, damping: SVector<f64, N> } {});

impl<const N: usize> Default for ElasticArmConfig<N> {
    fn default() -> Self {
        Self {
            links: LinkConfig::default(),
            motor_inertias: per_joint([0.4, 0.2]),
            stiffness: per_joint([10.0, 5.0]),
            damping: per_joint([0.00627658, 0.002175]),
            spatial: None,
        }
    }
}

impl<const N: usize> ElasticArmConfig<N> {
    /// Reject non-physical values, naming the field.
    pub fn validate(&self) -> Result<(), PlantError> {
        self.links.validate()?;
        validate::all_positive("motor_inertias", &self.motor_inertias)?;
        validate::all_positive("stiffness", &self.stiffness)?;
        validate::all_non_negative("damping", &self.damping)?;
        Ok(())
    }
}

/// One elastic vibration mode of the linearised arm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Mode {
    /// Undamped natural frequency, Hz.
    pub frequency_hz: f64,
    /// Damping ratio ζ.
    pub damping_ratio: f64,
}

/// The elastic-joint arm, built from validated parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ElasticArmConfig<N>", into = "ElasticArmConfig<N>")]
pub struct ElasticArm<const N: usize> {
    params: ElasticArmConfig<N>,
    chain: SerialChain<N>,
    inv_motor_inertia: SVector<f64, N>,
    /// The closed form of [`Dynamics::rk4`] for two links in the horizontal plane.
    two_link: Option<TwoLink>,
}

impl ElasticArm<2> {
    /// The paper's two-link arm (Table I).
    pub fn paper() -> Self {
        Self::new(ElasticArmConfig::default()).expect("Table I is valid")
    }
}

impl<const N: usize> ElasticArm<N> {
    /// Build an arm; fails with the offending parameter named.
    pub fn new(params: ElasticArmConfig<N>) -> Result<Self, PlantError> {
        params.validate()?;
        let chain = build_chain(&params.links, params.spatial.as_ref(), &SVector::zeros())?;
        Ok(Self {
            two_link: chain.two_link(&SVector::zeros()),
            chain,
            inv_motor_inertia: params.motor_inertias.map(|j| 1.0 / j),
            params,
        })
    }

    /// The parameters it was built from.
    pub fn params(&self) -> &ElasticArmConfig<N> {
        &self.params
    }

    /// The rigid-body part of the model.
    pub fn chain(&self) -> &SerialChain<N> {
        &self.chain
    }

    /// Spring and damper torque acting on the motors, `K(θ − φ) + D(θ̇ − φ̇)`.
    #[inline]
    pub fn joint_torque(&self, x: &ElasticState<N>) -> SVector<f64, N> {
        (x.theta - x.phi).component_mul(&self.params.stiffness)
            + (x.theta_dot - x.phi_dot).component_mul(&self.params.damping)
    }

    /// Link accelerations θ̈ from (58).
    #[inline]
    pub fn link_acceleration(&self, x: &ElasticState<N>) -> SVector<f64, N> {
        let (m, f) = self.chain.mass_and_bias(&x.theta, &x.theta_dot);
        solve_spd(m, -(f + self.joint_torque(x)))
    }

    /// Motor accelerations φ̈ from (59).
    #[inline]
    pub fn motor_acceleration(&self, x: &ElasticState<N>, u: &SVector<f64, N>) -> SVector<f64, N> {
        (u + self.joint_torque(x)).component_mul(&self.inv_motor_inertia)
    }

    /// One RK4 step of length `h` with torque `u` held, in place.
    #[inline]
    pub fn step(&self, x: &mut ElasticState<N>, u: &SVector<f64, N>, h: f64) {
        rk4_hold(self, x, u, h, 1);
    }

    /// [`rk4_step`] of (58)–(59) written out for two links in the horizontal plane, the hot loop:
    /// one `sin_cos` per step (later stages rotate it by their offset of θ2), one division per
    /// stage, and the spring deflection `θ − φ` carried through the stages instead of θ and φ.
    #[inline(always)]
    fn rk4_two_link(&self, tl: &TwoLink, x: &mut ElasticState<N>, u: &SVector<f64, N>, h: f64) {
        let (k, d, inv_j) = (&self.params.stiffness, &self.params.damping, &self.inv_motor_inertia);
        // A stage's derivative from θ̇ = w, φ̇ = v, θ − φ = e: (θ̈, φ̈, θ̇ − φ̇).
        let stage = |trig: (f64, f64), w: [f64; 2], v: [f64; 2], e: [f64; 2]| {
            let r = [w[0] - v[0], w[1] - v[1]];
            let spring = [k[0] * e[0] + d[0] * r[0], k[1] * e[1] + d[1] * r[1]];
            let link = tl.acceleration(trig, w, [-spring[0], -spring[1]]);
            let motor = [(u[0] + spring[0]) * inv_j[0], (u[1] + spring[1]) * inv_j[1]];
            (link, motor, r)
        };
        let (t2, half) = (x.theta[1], 0.5 * h);
        let w1 = [x.theta_dot[0], x.theta_dot[1]];
        let v1 = [x.phi_dot[0], x.phi_dot[1]];
        let e = [x.theta[0] - x.phi[0], x.theta[1] - x.phi[1]];
        let trig = t2.sin_cos();
        let (a1, m1, r1) = stage(trig, w1, v1, e);
        let (w2, v2) = (axpy(w1, half, a1), axpy(v1, half, m1));
        let (a2, m2, r2) = stage(sin_cos_shifted(t2, trig, half * w1[1]), w2, v2, axpy(e, half, r1));
        let (w3, v3) = (axpy(w1, half, a2), axpy(v1, half, m2));
        let (a3, m3, r3) = stage(sin_cos_shifted(t2, trig, half * w2[1]), w3, v3, axpy(e, half, r2));
        let (w4, v4) = (axpy(w1, h, a3), axpy(v1, h, m3));
        let (a4, m4, _) = stage(sin_cos_shifted(t2, trig, h * w3[1]), w4, v4, axpy(e, h, r3));
        rk4_combine(&mut x.theta, h, [w1, w2, w3, w4]);
        rk4_combine(&mut x.theta_dot, h, [a1, a2, a3, a4]);
        rk4_combine(&mut x.phi, h, [v1, v2, v3, v4]);
        rk4_combine(&mut x.phi_dot, h, [m1, m2, m3, m4]);
    }

    /// Total energy: kinetic (links and motors), spring and gravity.
    pub fn energy(&self, x: &ElasticState<N>) -> f64 {
        let spring = x.theta - x.phi;
        self.chain.kinetic_energy(&x.theta, &x.theta_dot)
            + 0.5 * x.phi_dot.dot(&x.phi_dot.component_mul(&self.params.motor_inertias))
            + 0.5 * spring.dot(&spring.component_mul(&self.params.stiffness))
            + self.chain.potential_energy(&x.theta)
    }

    /// Motor angles that hold the links still at `theta` against gravity: `φ = θ + K⁻¹ g(θ)`.
    pub fn equilibrium(&self, theta: &SVector<f64, N>) -> ElasticState<N> {
        let phi = theta + self.chain.gravity_torque(theta).component_div(&self.params.stiffness);
        ElasticState { theta: *theta, theta_dot: SVector::zeros(), phi, phi_dot: SVector::zeros() }
    }

    /// Elastic modes of the arm linearised about rest at `theta`, sorted by frequency.
    /// The rigid-body (zero-frequency) modes of the unconstrained chain are left out.
    pub fn modes(&self, theta: &SVector<f64, N>) -> Result<Vec<Mode>, PlantError> {
        let m = self.chain.mass_matrix(theta);
        if !m.iter().all(|v| v.is_finite()) {
            // The eigen-solver would never converge on NaN (e.g. θ1 + θ2 overflowing).
            return Err(PlantError::Modes("the mass matrix is not finite at this configuration"));
        }
        let m_inv = m.try_inverse().ok_or(PlantError::Modes("singular mass matrix"))?;
        let k = SMatrix::<f64, N, N>::from_diagonal(&self.params.stiffness);
        let d = SMatrix::<f64, N, N>::from_diagonal(&self.params.damping);
        let j_inv = SMatrix::<f64, N, N>::from_diagonal(&self.inv_motor_inertia);
        let kg = self.chain.gravity_stiffness(theta);
        let n = N;
        let mut a = DMatrix::<f64>::zeros(4 * n, 4 * n);
        let blocks: [(usize, usize, SMatrix<f64, N, N>); 10] = [
            (0, 1, SMatrix::identity()),
            (1, 0, -m_inv * (k + kg)),
            (1, 1, -m_inv * d),
            (1, 2, m_inv * k),
            (1, 3, m_inv * d),
            (2, 3, SMatrix::identity()),
            (3, 0, j_inv * k),
            (3, 1, j_inv * d),
            (3, 2, -j_inv * k),
            (3, 3, -j_inv * d),
        ];
        for (r, c, b) in blocks {
            a.view_mut((r * n, c * n), (n, n)).copy_from(&b);
        }
        if !a.iter().all(|v| v.is_finite()) {
            return Err(PlantError::Modes("the linearisation is not finite at this configuration"));
        }
        let scale = a.amax().max(1.0);
        let eig = a.complex_eigenvalues();
        let mut modes: Vec<Mode> = eig
            .iter()
            .filter(|l| l.im > 0.0 && l.norm() > 1e-7 * scale)
            .map(|l| Mode { frequency_hz: l.norm() / (2.0 * std::f64::consts::PI), damping_ratio: -l.re / l.norm() })
            .collect();
        if modes.iter().any(|m| !m.frequency_hz.is_finite()) {
            return Err(PlantError::Modes("non-finite eigenvalue"));
        }
        modes.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
        Ok(modes)
    }
}

impl<const N: usize> Dynamics for ElasticArm<N> {
    type State = ElasticState<N>;
    type Input = SVector<f64, N>;

    #[inline]
    fn derivative(&self, x: &ElasticState<N>, u: &SVector<f64, N>) -> ElasticState<N> {
        let (m, f) = self.chain.mass_and_bias(&x.theta, &x.theta_dot);
        let spring = self.joint_torque(x);
        ElasticState {
            theta: x.theta_dot,
            theta_dot: solve_spd(m, -(f + spring)),
            phi: x.phi_dot,
            phi_dot: (u + spring).component_mul(&self.inv_motor_inertia),
        }
    }

    #[inline]
    fn rk4(&self, x: &mut ElasticState<N>, u: &SVector<f64, N>, h: f64) {
        match &self.two_link {
            Some(tl) => self.rk4_two_link(tl, x, u, h),
            None => rk4_step(self, x, u, h),
        }
    }
}

/// Solve `m · y = b` for a symmetric positive-definite `m`; NaN if `m` is not (so that a
/// broken state shows up as divergence, never as a panic).
#[inline]
pub(crate) fn solve_spd<const N: usize>(m: SMatrix<f64, N, N>, b: SVector<f64, N>) -> SVector<f64, N> {
    if N == 2 {
        // Closed form: the paper's arm, and the hot loop.
        // One division on RK4's critical path instead of two.
        let inv_det = 1.0 / (m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)]);
        let mut y = SVector::<f64, N>::zeros();
        y[0] = (m[(1, 1)] * b[0] - m[(0, 1)] * b[1]) * inv_det;
        y[1] = (m[(0, 0)] * b[1] - m[(1, 0)] * b[0]) * inv_det;
        return y;
    }
    match m.cholesky() {
        Some(c) => c.solve(&b),
        None => SVector::repeat(f64::NAN),
    }
}

impl<const N: usize> TryFrom<ElasticArmConfig<N>> for ElasticArm<N> {
    type Error = PlantError;
    fn try_from(params: ElasticArmConfig<N>) -> Result<Self, PlantError> {
        Self::new(params)
    }
}

impl<const N: usize> From<ElasticArm<N>> for ElasticArmConfig<N> {
    fn from(arm: ElasticArm<N>) -> Self {
        arm.params
    }
}
