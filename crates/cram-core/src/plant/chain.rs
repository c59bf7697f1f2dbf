//! Rigid-body dynamics of a planar serial chain of uniform rods with a point mass at each
//! link's tip, in relative joint angles (`θ_i` measured from link `i−1`).
//!
//! With absolute link angles `q = Tθ` (`T` lower-triangular ones) the kinetic energy is
//! `½ Σ β_ij cos(q_i − q_j) q̇_i q̇_j`, with
//! - `β_ii = m_i l_i²/3 + mt_i l_i² + l_i² Σ_{k>i}(m_k + mt_k)`,
//! - `β_ij = l_i (m_j l_j/2 + mt_j l_j + l_j Σ_{k>j}(m_k + mt_k))` for `i < j`,
//!
//! so `M(θ) = Tᵀ M_q T` and the bias forces are `Tᵀ(c + g)` with
//! `c_i = Σ_j β_ij sin(q_i − q_j) q̇_j²` and `g_i = g cos(q_i) a_i`.

use nalgebra::{SMatrix, SVector, Vector2};
use serde::{Deserialize, Serialize};

use super::PlantError;
use crate::validate;

/// Physical parameters of the links: the part shared by the rigid and the elastic arm, whose
/// configs hold it flattened (its fields are written beside theirs, in TOML and in files; the
/// arm's config rejects unknown fields, so this struct ignores the arm's own).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct LinkConfig<const N: usize> {
    /// Mass of each uniform rod, kg.
    #[serde(default = "link_params_defaults::link_masses::<N>")]
    #[schemars(with = "Vec<f64>")]
    pub link_masses: SVector<f64, N>,
    /// Point mass at the end of each link, kg.
    #[serde(default = "link_params_defaults::tip_masses::<N>")]
    #[schemars(with = "Vec<f64>")]
    pub tip_masses: SVector<f64, N>,
    /// Length of each link, m.
    #[serde(default = "link_params_defaults::lengths::<N>")]
    #[schemars(with = "Vec<f64>")]
    pub lengths: SVector<f64, N>,
    /// Gravitational acceleration along −y, m/s²; 0 for the paper's horizontal plane.
    #[serde(default = "link_params_defaults::gravity")]
    pub gravity: f64,
}

crate::field_defaults!(link_params_defaults, LinkConfig { link_masses: SVector<f64, N>, tip_masses: SVector<f64, N>, lengths: SVector<f64, N> } { gravity: f64 });

/// `[link 1, link 2]` extended to `N` joints by repeating the last entry.
pub(crate) fn per_joint<const N: usize>(values: [f64; 2]) -> SVector<f64, N> {
    SVector::from_fn(|i, _| values[i.min(1)])
}

impl<const N: usize> Default for LinkConfig<N> {
    /// Table I of the paper; for more than two links each extra link copies link 2.
    fn default() -> Self {
        Self {
            link_masses: per_joint([1.0, 1.0]),
            tip_masses: per_joint([2.0, 1.0]),
            lengths: per_joint([1.0, 1.0]),
            gravity: 0.0,
        }
    }
}

impl<const N: usize> LinkConfig<N> {
    /// Reject non-physical values, naming the field.
    pub fn validate(&self) -> Result<(), PlantError> {
        validate::all_positive("link_masses", &self.link_masses)?;
        validate::all_non_negative("tip_masses", &self.tip_masses)?;
        validate::all_positive("lengths", &self.lengths)?;
        validate::finite("gravity", self.gravity)?;
        Ok(())
    }
}

/// Precomputed inertia coefficients of a planar chain of rods; built once, used every step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarChain<const N: usize> {
    /// `β_ij` of the module doc (symmetric).
    beta: SMatrix<f64, N, N>,
    /// `a_i = m_i l_i/2 + mt_i l_i + l_i Σ_{k>i}(m_k + mt_k)`, first moment about joint i.
    moment: SVector<f64, N>,
    lengths: SVector<f64, N>,
    gravity: f64,
}

impl<const N: usize> PlanarChain<N> {
    /// Build the coefficients from validated parameters.
    pub fn new(p: &LinkConfig<N>) -> Result<Self, PlantError> {
        p.validate()?;
        let mut outboard = SVector::<f64, N>::zeros();
        let mut acc = 0.0;
        for i in (0..N).rev() {
            outboard[i] = acc;
            acc += p.link_masses[i] + p.tip_masses[i];
        }
        let mut moment = SVector::<f64, N>::zeros();
        for i in 0..N {
            let l = p.lengths[i];
            moment[i] = p.link_masses[i] * l / 2.0 + p.tip_masses[i] * l + l * outboard[i];
        }
        let mut beta = SMatrix::<f64, N, N>::zeros();
        for i in 0..N {
            let l = p.lengths[i];
            beta[(i, i)] = p.link_masses[i] * l * l / 3.0 + (p.tip_masses[i] + outboard[i]) * l * l;
            for j in (i + 1)..N {
                beta[(i, j)] = l * moment[j];
                beta[(j, i)] = beta[(i, j)];
            }
        }
        Ok(Self { beta, moment, lengths: p.lengths, gravity: p.gravity })
    }

    /// Absolute link angles `q = Tθ`.
    #[inline]
    pub fn absolute(theta: &SVector<f64, N>) -> SVector<f64, N> {
        let mut q = *theta;
        for i in 1..N {
            q[i] += q[i - 1];
        }
        q
    }

    /// `Tᵀ v`: suffix sums, mapping absolute-angle forces to relative joint torques.
    #[inline]
    fn to_joint(mut v: SVector<f64, N>) -> SVector<f64, N> {
        for i in (0..N.saturating_sub(1)).rev() {
            v[i] += v[i + 1];
        }
        v
    }

    /// `Tᵀ A T` for a matrix in absolute angles.
    #[inline]
    fn congruence(a: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
        // (A T)_{:,j} = Σ_{k>=j} A_{:,k}; then Tᵀ(·) sums rows the same way.
        let mut at = *a;
        for j in (0..N.saturating_sub(1)).rev() {
            let next = at.column(j + 1).into_owned();
            let mut col = at.column_mut(j);
            col += next;
        }
        for i in (0..N.saturating_sub(1)).rev() {
            let next = at.row(i + 1).into_owned();
            let mut row = at.row_mut(i);
            row += next;
        }
        at
    }

    /// Mass matrix `M(θ)` in relative joint angles.
    pub fn mass_matrix(&self, theta: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        let q = Self::absolute(theta);
        let mut mq = self.beta;
        for i in 0..N {
            for j in (i + 1)..N {
                let v = self.beta[(i, j)] * (q[i] - q[j]).cos();
                mq[(i, j)] = v;
                mq[(j, i)] = v;
            }
        }
        Self::congruence(&mq)
    }

    /// Time derivative `Ṁ(θ, θ̇)` of the mass matrix.
    pub fn mass_matrix_dot(&self, theta: &SVector<f64, N>, theta_dot: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        let q = Self::absolute(theta);
        let qd = Self::absolute(theta_dot);
        let mut mq = SMatrix::<f64, N, N>::zeros();
        for i in 0..N {
            for j in (i + 1)..N {
                let v = -self.beta[(i, j)] * (q[i] - q[j]).sin() * (qd[i] - qd[j]);
                mq[(i, j)] = v;
                mq[(j, i)] = v;
            }
        }
        Self::congruence(&mq)
    }

    /// Mass matrix and bias forces (Coriolis, centrifugal, gravity) `f(θ, θ̇)` so that
    /// `M θ̈ + f = τ`, sharing the trigonometry.
    #[inline(always)]
    pub fn mass_and_bias(
        &self,
        theta: &SVector<f64, N>,
        theta_dot: &SVector<f64, N>,
    ) -> (SMatrix<f64, N, N>, SVector<f64, N>) {
        if N == 2 && self.gravity == 0.0 {
            return self.mass_and_bias_two_link(theta, theta_dot);
        }
        let q = Self::absolute(theta);
        let qd = Self::absolute(theta_dot);
        let mut mq = self.beta;
        let mut c = SVector::<f64, N>::zeros();
        for i in 0..N {
            for j in (i + 1)..N {
                let (s, co) = (q[i] - q[j]).sin_cos();
                let b = self.beta[(i, j)];
                mq[(i, j)] = b * co;
                mq[(j, i)] = b * co;
                // sin(q_i − q_j) is odd in (i, j).
                c[i] += b * s * qd[j] * qd[j];
                c[j] -= b * s * qd[i] * qd[i];
            }
        }
        if self.gravity != 0.0 {
            for i in 0..N {
                c[i] += self.gravity * q[i].cos() * self.moment[i];
            }
        }
        (Self::congruence(&mq), Self::to_joint(c))
    }

    /// [`mass_and_bias`](Self::mass_and_bias) in closed form for two links in the horizontal
    /// plane (the hot path of the paper's arm): with `c2, s2` of θ2,
    /// `M = [[β11 + β22 + 2β12 c2, β22 + β12 c2], [β22 + β12 c2, β22]]` and
    /// `f = β12 s2 (−(2θ̇1θ̇2 + θ̇2²), θ̇1²)`.
    #[inline(always)]
    fn mass_and_bias_two_link(
        &self,
        theta: &SVector<f64, N>,
        theta_dot: &SVector<f64, N>,
    ) -> (SMatrix<f64, N, N>, SVector<f64, N>) {
        let (b11, b12, b22) = (self.beta[(0, 0)], self.beta[(0, 1)], self.beta[(1, 1)]);
        let (s2, c2) = theta[1].sin_cos();
        let (w1, w2) = (theta_dot[0], theta_dot[1]);
        let off = b22 + b12 * c2;
        let mut m = SMatrix::<f64, N, N>::zeros();
        m[(0, 0)] = b11 + b22 + 2.0 * b12 * c2;
        m[(0, 1)] = off;
        m[(1, 0)] = off;
        m[(1, 1)] = b22;
        let h = b12 * s2;
        let mut f = SVector::<f64, N>::zeros();
        f[0] = -h * (2.0 * w1 * w2 + w2 * w2);
        f[1] = h * w1 * w1;
        (m, f)
    }

    /// The closed form of the RK4 hot loop, when it applies: two links in the horizontal plane.
    /// `motor_inertias` is added to the diagonal of `M` (the rigid arm's (1); zero for (58)).
    pub(crate) fn two_link(&self, motor_inertias: &SVector<f64, N>) -> Option<TwoLink> {
        if N != 2 || self.gravity != 0.0 {
            return None;
        }
        let (b11, b12, b22) = (self.beta[(0, 0)], self.beta[(0, 1)], self.beta[(1, 1)]);
        let (j1, j2) = (motor_inertias[0], motor_inertias[1]);
        Some(TwoLink {
            b12,
            m11: b11 + b22 + j1,
            off: b22,
            m22: b22 + j2,
            // m11·m22 − off², rearranged so as not to cancel.
            det0: (b11 + j1) * (b22 + j2) + b22 * j2,
            det1: 2.0 * j2,
        })
    }

    /// Gravity torques `∂V/∂θ` alone.
    pub fn gravity_torque(&self, theta: &SVector<f64, N>) -> SVector<f64, N> {
        let q = Self::absolute(theta);
        Self::to_joint(SVector::from_fn(|i, _| self.gravity * q[i].cos() * self.moment[i]))
    }

    /// `∂(gravity torque)/∂θ`, the gravity stiffness used by the linearisation.
    pub fn gravity_stiffness(&self, theta: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        let q = Self::absolute(theta);
        let d =
            SMatrix::<f64, N, N>::from_diagonal(&SVector::from_fn(|i, _| -self.gravity * q[i].sin() * self.moment[i]));
        Self::congruence(&d)
    }

    /// Kinetic energy `½ θ̇ᵀ M θ̇`.
    pub fn kinetic_energy(&self, theta: &SVector<f64, N>, theta_dot: &SVector<f64, N>) -> f64 {
        0.5 * theta_dot.dot(&(self.mass_matrix(theta) * theta_dot))
    }

    /// Gravitational potential energy (zero at the base height).
    pub fn potential_energy(&self, theta: &SVector<f64, N>) -> f64 {
        let q = Self::absolute(theta);
        // V = g Σ_i a_i sin(q_i): each link's first moment about its joint, plus outboard mass.
        self.gravity * (0..N).map(|i| self.moment[i] * q[i].sin()).sum::<f64>()
    }

    /// Tip position `(x, y)`.
    pub fn tip(&self, theta: &SVector<f64, N>) -> Vector2<f64> {
        let q = Self::absolute(theta);
        (0..N).fold(Vector2::zeros(), |p, i| p + self.lengths[i] * Vector2::new(q[i].cos(), q[i].sin()))
    }

    /// Tip Jacobian `∂(x, y)/∂θ`.
    pub fn jacobian(&self, theta: &SVector<f64, N>) -> SMatrix<f64, 2, N> {
        let q = Self::absolute(theta);
        let mut jac = SMatrix::<f64, 2, N>::zeros();
        // Column j collects every link at or beyond joint j.
        let mut acc = Vector2::zeros();
        for i in (0..N).rev() {
            acc += self.lengths[i] * Vector2::new(-q[i].sin(), q[i].cos());
            jac.set_column(i, &acc);
        }
        jac
    }

    /// The tip position and the tip velocity `J(θ) θ̇` together, sharing the trigonometry:
    /// bitwise `(tip(θ), jacobian(θ) * θ̇)`, with one `sin_cos` per link instead of two.
    #[inline]
    pub fn tip_and_velocity(
        &self,
        theta: &SVector<f64, N>,
        theta_dot: &SVector<f64, N>,
    ) -> (Vector2<f64>, Vector2<f64>) {
        let q = Self::absolute(theta);
        let trig: SVector<(f64, f64), N> = q.map(f64::sin_cos);
        let tip = (0..N).fold(Vector2::zeros(), |p, i| p + self.lengths[i] * Vector2::new(trig[i].1, trig[i].0));
        let mut jac = SMatrix::<f64, 2, N>::zeros();
        let mut acc = Vector2::zeros();
        for i in (0..N).rev() {
            acc += self.lengths[i] * Vector2::new(-trig[i].0, trig[i].1);
            jac.set_column(i, &acc);
        }
        (tip, jac * theta_dot)
    }

    /// Link lengths.
    pub fn lengths(&self) -> &SVector<f64, N> {
        &self.lengths
    }
}

/// [`PlanarChain::mass_and_bias`] and the solve for θ̈ fused, for two links in the horizontal plane:
/// `M = [[m11 + 2β12 c2, off + β12 c2], [off + β12 c2, m22]]`, `det M = det0 + β12 c2 (det1 − β12 c2)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TwoLink {
    b12: f64,
    m11: f64,
    off: f64,
    m22: f64,
    det0: f64,
    det1: f64,
}

impl TwoLink {
    /// θ̈ from `M(θ)θ̈ + f(θ, θ̇) = τ`, given `(sin θ2, cos θ2)`; one division.
    #[inline(always)]
    pub(crate) fn acceleration(&self, (s2, c2): (f64, f64), w: [f64; 2], tau: [f64; 2]) -> [f64; 2] {
        let g = self.b12 * s2;
        // τ − f, with f = β12 s2 (−(2θ̇1θ̇2 + θ̇2²), θ̇1²).
        let r1 = tau[0] + g * (w[1] * (2.0 * w[0] + w[1]));
        let r2 = tau[1] - g * (w[0] * w[0]);
        let mc = self.b12 * c2;
        let (m11, off) = (self.m11 + 2.0 * mc, self.off + mc);
        let inv_det = 1.0 / (self.det0 + mc * (self.det1 - mc));
        [(self.m22 * r1 - off * r2) * inv_det, (m11 * r2 - off * r1) * inv_det]
    }
}

/// `x + a·y` for two components (the stage states of the two-link RK4).
#[inline(always)]
pub(crate) fn axpy(x: [f64; 2], a: f64, y: [f64; 2]) -> [f64; 2] {
    [x[0] + a * y[0], x[1] + a * y[1]]
}

/// The classical RK4 update of two components, `x += h/6 · (k1 + k4 + 2(k2 + k3))`.
#[inline(always)]
pub(crate) fn rk4_combine<const N: usize>(x: &mut SVector<f64, N>, h: f64, [k1, k2, k3, k4]: [[f64; 2]; 4]) {
    let sixth = h / 6.0;
    for i in 0..2 {
        x[i] += sixth * (k1[i] + k4[i] + 2.0 * (k2[i] + k3[i]));
    }
}

/// Largest offset [`sin_cos_shifted`] takes by series; the truncation error is then below 3e-18.
const SHIFT_SERIES_BOUND: f64 = 0.125;

/// `(θ + δ).sin_cos()` from `(sin θ, cos θ)` by angle addition, for the small offsets of θ2 in the
/// later RK4 stages: a series for `sin δ` and `cos δ − 1` (to δ⁹, δ¹⁰), else `sin_cos` itself
/// (large or non-finite δ).
#[inline(always)]
pub(crate) fn sin_cos_shifted(theta: f64, (s, c): (f64, f64), delta: f64) -> (f64, f64) {
    if delta.abs() <= SHIFT_SERIES_BOUND {
        let z = delta * delta;
        let sin_d = delta + delta * z * (-1.0 / 6.0 + z * (1.0 / 120.0 + z * (-1.0 / 5040.0 + z * (1.0 / 362880.0))));
        let cos_d_m1 =
            z * (-0.5 + z * (1.0 / 24.0 + z * (-1.0 / 720.0 + z * (1.0 / 40320.0 + z * (-1.0 / 3628800.0)))));
        (s + (s * cos_d_m1 + c * sin_d), c + (c * cos_d_m1 - s * sin_d))
    } else {
        (theta + delta).sin_cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shifted_sin_cos_is_within_an_ulp_or_two() {
        // Across the series' whole range and beyond (where it is `sin_cos` itself).
        for k in 0..4000 {
            let theta = -7.0 + k as f64 * 0.0035;
            let delta = SHIFT_SERIES_BOUND * 1.1 * ((k as f64 * 0.7).sin());
            let (s, c) = sin_cos_shifted(theta, theta.sin_cos(), delta);
            let (s0, c0) = (theta + delta).sin_cos();
            // The argument θ + δ itself is rounded: allow that and 2 ulps of 1.
            let tol = 4.5e-16 + (theta + delta).abs() * f64::EPSILON;
            assert!((s - s0).abs() <= tol && (c - c0).abs() <= tol, "θ {theta}, δ {delta}: {s} {c} vs {s0} {c0}");
        }
        assert!(sin_cos_shifted(1.0, 1.0f64.sin_cos(), f64::NAN).0.is_nan());
        assert!(sin_cos_shifted(f64::INFINITY, f64::INFINITY.sin_cos(), 0.0).1.is_nan());
    }
}
