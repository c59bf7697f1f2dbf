//! Rigid-body dynamics of a spatial serial chain of revolute joints (a robot arm as a URDF
//! describes it), by the standard recursive algorithms on static-size types:
//!
//! - the mass matrix `M(θ)` by the composite-rigid-body algorithm (CRBA),
//! - the bias forces `f(θ, θ̇)` (Coriolis, centrifugal, gravity) by the recursive Newton–Euler
//!   algorithm (RNEA) with zero joint acceleration,
//! - forward dynamics by a Cholesky solve of `M θ̈ = τ − f`.
//!
//! Frames follow URDF: joint `i`'s frame sits at `origin_xyz[i]`, rotated by the roll-pitch-yaw
//! `origin_rpy[i]`, in the frame of joint `i − 1` (the base for joint 0), and then turns by `θ_i`
//! about `axes[i]` (expressed in its own frame). Link `i` is rigidly attached to joint `i`'s
//! frame: its mass, centre of mass and inertia tensor (about the centre of mass) are expressed
//! there. The recursions work in each link's own frame with 3×3 rotations (child to parent)
//! and 3-vectors, so nothing is allocated.

mod config;

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

pub(crate) use config::inertia_entries;
use config::inertia_matrix;
pub use config::{rpy_matrix, SpatialChainConfig};

use super::PlantError;

/// Rotation by `angle` about the unit `axis` (Rodrigues).
#[inline]
fn axis_rotation(axis: &Vector3<f64>, (s, c): (f64, f64)) -> Matrix3<f64> {
    let k = axis.cross_matrix();
    Matrix3::identity() + k * s + k * k * (1.0 - c)
}

/// A built spatial chain: the fixed transforms and the inertias in the form the recursions use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpatialChain<const N: usize> {
    config: SpatialChainConfig<N>,
    /// Fixed rotation of each joint frame in its parent at zero angle.
    rot0: [Matrix3<f64>; N],
    /// Joint frame origin in the parent frame.
    pos: [Vector3<f64>; N],
    /// Unit joint axis in the joint frame.
    axis: [Vector3<f64>; N],
    mass: [f64; N],
    com: [Vector3<f64>; N],
    /// First moment `m c` about the joint frame's origin.
    first_moment: [Vector3<f64>; N],
    /// Inertia about the centre of mass.
    inertia_com: [Matrix3<f64>; N],
    /// Inertia about the joint frame's origin.
    inertia_origin: [Matrix3<f64>; N],
}

/// The joint rotations of one configuration: `rot[i]` maps link-`i` coordinates to link `i − 1`.
type Rotations<const N: usize> = [Matrix3<f64>; N];

impl<const N: usize> SpatialChain<N> {
    /// Build from a validated description.
    pub fn new(config: &SpatialChainConfig<N>) -> Result<Self, PlantError> {
        config.validate()?;
        let mut chain = Self {
            config: *config,
            rot0: [Matrix3::identity(); N],
            pos: [Vector3::zeros(); N],
            axis: [Vector3::zeros(); N],
            mass: [0.0; N],
            com: [Vector3::zeros(); N],
            first_moment: [Vector3::zeros(); N],
            inertia_com: [Matrix3::zeros(); N],
            inertia_origin: [Matrix3::zeros(); N],
        };
        for i in 0..N {
            chain.rot0[i] = rpy_matrix(&config.origin_rpy.column(i).into_owned());
            chain.pos[i] = config.origin_xyz.column(i).into_owned();
            chain.axis[i] = config.axes.column(i).normalize();
            let m = config.masses[i];
            let c = config.coms.column(i).into_owned();
            let ic = inertia_matrix(&config.inertias.column(i).into_owned());
            chain.mass[i] = m;
            chain.com[i] = c;
            chain.first_moment[i] = c * m;
            chain.inertia_com[i] = ic;
            chain.inertia_origin[i] = ic + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * m;
        }
        Ok(chain)
    }

    /// The description it was built from.
    pub fn config(&self) -> &SpatialChainConfig<N> {
        &self.config
    }

    /// Gravitational acceleration in the base frame, m/s².
    pub fn gravity(&self) -> &Vector3<f64> {
        &self.config.gravity
    }

    #[inline(always)]
    fn rotations(&self, theta: &SVector<f64, N>) -> Rotations<N> {
        let mut rot = self.rot0;
        for (i, r) in rot.iter_mut().enumerate() {
            *r *= axis_rotation(&self.axis[i], theta[i].sin_cos());
        }
        rot
    }

    /// RNEA on given rotations: joint torques for `(θ̇, θ̈)`, with gravity if `gravity`.
    #[inline(always)]
    fn rnea_with(
        &self,
        rot: &Rotations<N>,
        qd: &SVector<f64, N>,
        qdd: Option<&SVector<f64, N>>,
        gravity: bool,
    ) -> SVector<f64, N> {
        let mut force = [Vector3::zeros(); N];
        let mut moment = [Vector3::zeros(); N];
        // Angular velocity, angular acceleration and origin acceleration of the parent, in
        // the parent's frame; the base "accelerates upwards" to carry gravity.
        let mut w = Vector3::zeros();
        let mut wd = Vector3::zeros();
        let mut a = if gravity { -self.config.gravity } else { Vector3::zeros() };
        for i in 0..N {
            let p = &self.pos[i];
            let a_origin = a + wd.cross(p) + w.cross(&w.cross(p));
            let ct = rot[i].transpose();
            let w_in = ct * w;
            let spin = self.axis[i] * qd[i];
            let wi = w_in + spin;
            let mut wdi = ct * wd + w_in.cross(&spin);
            if let Some(qdd) = qdd {
                wdi += self.axis[i] * qdd[i];
            }
            let ai = ct * a_origin;
            let c = &self.com[i];
            let ac = ai + wdi.cross(c) + wi.cross(&wi.cross(c));
            let f = ac * self.mass[i];
            let ic = &self.inertia_com[i];
            force[i] = f;
            moment[i] = ic * wdi + wi.cross(&(ic * wi)) + c.cross(&f);
            (w, wd, a) = (wi, wdi, ai);
        }
        let mut tau = SVector::<f64, N>::zeros();
        for i in (0..N).rev() {
            if i + 1 < N {
                let f_child = rot[i + 1] * force[i + 1];
                let n_child = rot[i + 1] * moment[i + 1] + self.pos[i + 1].cross(&f_child);
                force[i] += f_child;
                moment[i] += n_child;
            }
            tau[i] = self.axis[i].dot(&moment[i]);
        }
        tau
    }

    /// CRBA on given rotations.
    #[inline(always)]
    fn crba_with(&self, rot: &Rotations<N>) -> SMatrix<f64, N, N> {
        // Composite mass, first moment and inertia about the origin of each subtree, in its
        // root link's frame.
        let mut mass = self.mass;
        let mut h = self.first_moment;
        let mut inertia = self.inertia_origin;
        for i in (1..N).rev() {
            let (c, p, m) = (&rot[i], &self.pos[i], mass[i]);
            let hp = c * h[i];
            let ip = c * inertia[i] * c.transpose();
            // Shift the reference point from the child's origin to the parent's (at −p).
            let shifted = ip
                + (Matrix3::identity() * p.norm_squared() - p * p.transpose()) * m
                + Matrix3::identity() * (2.0 * p.dot(&hp))
                - p * hp.transpose()
                - hp * p.transpose();
            mass[i - 1] += m;
            h[i - 1] += hp + p * m;
            inertia[i - 1] += shifted;
        }
        let mut out = SMatrix::<f64, N, N>::zeros();
        for i in 0..N {
            let ax = &self.axis[i];
            // The wrench (moment about the origin, force) that a unit acceleration of joint i
            // needs from the subtree at i, carried down to each ancestor.
            let mut n = inertia[i] * ax;
            let mut f = ax.cross(&h[i]);
            out[(i, i)] = ax.dot(&n);
            for j in (0..i).rev() {
                let c = &rot[j + 1];
                f = c * f;
                n = c * n + self.pos[j + 1].cross(&f);
                let v = self.axis[j].dot(&n);
                out[(i, j)] = v;
                out[(j, i)] = v;
            }
        }
        out
    }

    /// Inverse dynamics `τ = M(θ)θ̈ + f(θ, θ̇)` by RNEA (gravity included).
    pub fn inverse_dynamics(
        &self,
        theta: &SVector<f64, N>,
        theta_dot: &SVector<f64, N>,
        theta_ddot: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        self.rnea_with(&self.rotations(theta), theta_dot, Some(theta_ddot), true)
    }

    /// Mass matrix `M(θ)` by CRBA.
    pub fn mass_matrix(&self, theta: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        self.crba_with(&self.rotations(theta))
    }

    /// Mass matrix and bias forces `f(θ, θ̇)` (Coriolis, centrifugal and gravity, so that
    /// `M θ̈ + f = τ`), sharing the joint rotations.
    #[inline]
    pub fn mass_and_bias(
        &self,
        theta: &SVector<f64, N>,
        theta_dot: &SVector<f64, N>,
    ) -> (SMatrix<f64, N, N>, SVector<f64, N>) {
        let rot = self.rotations(theta);
        (self.crba_with(&rot), self.rnea_with(&rot, theta_dot, None, true))
    }

    /// Forward dynamics: `θ̈` from `M θ̈ + f = τ` by a Cholesky solve (NaN where `M` is not
    /// positive definite).
    pub fn forward_dynamics(
        &self,
        theta: &SVector<f64, N>,
        theta_dot: &SVector<f64, N>,
        tau: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        let (m, f) = self.mass_and_bias(theta, theta_dot);
        super::elastic::solve_spd(m, tau - f)
    }

    /// `Ṁ(θ, θ̇)` by a central difference along `θ̇` (relative error near 1e-10).
    pub fn mass_matrix_dot(&self, theta: &SVector<f64, N>, theta_dot: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        let speed = theta_dot.amax();
        if speed == 0.0 || !speed.is_finite() {
            return SMatrix::zeros() * speed;
        }
        let step = 5e-6 / speed;
        (self.mass_matrix(&(theta + theta_dot * step)) - self.mass_matrix(&(theta - theta_dot * step))) / (2.0 * step)
    }

    /// Gravity torques alone.
    pub fn gravity_torque(&self, theta: &SVector<f64, N>) -> SVector<f64, N> {
        self.rnea_with(&self.rotations(theta), &SVector::zeros(), None, true)
    }

    /// `∂(gravity torque)/∂θ` by central differences (for the linearisation).
    pub fn gravity_stiffness(&self, theta: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        let step = 1e-6;
        let mut out = SMatrix::<f64, N, N>::zeros();
        for j in 0..N {
            let mut plus = *theta;
            let mut minus = *theta;
            plus[j] += step;
            minus[j] -= step;
            out.set_column(j, &((self.gravity_torque(&plus) - self.gravity_torque(&minus)) / (2.0 * step)));
        }
        out
    }

    /// Each link frame's orientation and origin in the base frame.
    fn placements(&self, theta: &SVector<f64, N>) -> ([Matrix3<f64>; N], [Vector3<f64>; N]) {
        let rot = self.rotations(theta);
        let mut r = [Matrix3::identity(); N];
        let mut o = [Vector3::zeros(); N];
        let (mut rp, mut op) = (Matrix3::identity(), Vector3::zeros());
        for i in 0..N {
            o[i] = op + rp * self.pos[i];
            r[i] = rp * rot[i];
            (rp, op) = (r[i], o[i]);
        }
        (r, o)
    }

    /// Kinetic energy `½ θ̇ᵀ M θ̇`.
    pub fn kinetic_energy(&self, theta: &SVector<f64, N>, theta_dot: &SVector<f64, N>) -> f64 {
        0.5 * theta_dot.dot(&(self.mass_matrix(theta) * theta_dot))
    }

    /// Gravitational potential energy (zero with every centre of mass at the base origin).
    pub fn potential_energy(&self, theta: &SVector<f64, N>) -> f64 {
        let (r, o) = self.placements(theta);
        -(0..N).map(|i| self.mass[i] * self.config.gravity.dot(&(o[i] + r[i] * self.com[i]))).sum::<f64>()
    }

    /// Tip position in the base frame.
    pub fn tip(&self, theta: &SVector<f64, N>) -> Vector3<f64> {
        let (r, o) = self.placements(theta);
        o[N - 1] + r[N - 1] * self.config.tip
    }

    /// Tip Jacobian `∂(tip position)/∂θ` in the base frame.
    pub fn jacobian(&self, theta: &SVector<f64, N>) -> SMatrix<f64, 3, N> {
        let (r, o) = self.placements(theta);
        let tip = o[N - 1] + r[N - 1] * self.config.tip;
        SMatrix::from_fn(|row, j| (r[j] * self.axis[j]).cross(&(tip - o[j]))[row])
    }

    /// Tip position and velocity `J(θ)θ̇` together.
    pub fn tip_and_velocity(
        &self,
        theta: &SVector<f64, N>,
        theta_dot: &SVector<f64, N>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let (r, o) = self.placements(theta);
        let tip = o[N - 1] + r[N - 1] * self.config.tip;
        let mut v = Vector3::zeros();
        for j in 0..N {
            v += (r[j] * self.axis[j]).cross(&(tip - o[j])) * theta_dot[j];
        }
        (tip, v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{LinkConfig, PlanarChain};

    fn three_link() -> SpatialChainConfig<3> {
        // A small, deliberately asymmetric spatial arm.
        let mut c = SpatialChainConfig::<3>::planar(&LinkConfig::default());
        c.origin_rpy.set_column(1, &Vector3::new(std::f64::consts::FRAC_PI_2, 0.2, -0.3));
        c.origin_xyz.set_column(2, &Vector3::new(0.4, 0.1, -0.2));
        c.axes.set_column(2, &Vector3::new(0.3, -1.0, 0.5));
        c.coms.set_column(1, &Vector3::new(0.3, 0.05, -0.02));
        c.inertias.set_column(1, &SVector::<f64, 6>::from_column_slice(&[0.3, 0.01, -0.02, 0.25, 0.03, 0.2]));
        c.gravity = Vector3::new(0.3, -1.0, -9.81);
        c
    }

    fn state<const N: usize>(seed: f64) -> (SVector<f64, N>, SVector<f64, N>, SVector<f64, N>) {
        let f = |k: f64| SVector::<f64, N>::from_fn(|i, _| ((i as f64 + 1.0) * k * seed).sin() * 2.0);
        (f(1.3), f(0.7), f(2.1))
    }

    #[test]
    fn crba_is_the_rnea_response_to_unit_accelerations() {
        let chain = SpatialChain::new(&three_link()).unwrap();
        let (q, _, _) = state::<3>(0.9);
        let m = chain.mass_matrix(&q);
        let rot = chain.rotations(&q);
        for j in 0..3 {
            let col = chain.rnea_with(&rot, &SVector::zeros(), Some(&SVector::<f64, 3>::ith(j, 1.0)), false);
            assert!((col - m.column(j)).amax() < 1e-13, "column {j}: {col} vs {}", m.column(j));
        }
        assert!((m - m.transpose()).amax() == 0.0);
        assert!(m.cholesky().is_some());
    }

    #[test]
    fn bias_and_forward_dynamics_invert_inverse_dynamics() {
        let chain = SpatialChain::new(&three_link()).unwrap();
        let (q, qd, qdd) = state::<3>(0.4);
        let tau = chain.inverse_dynamics(&q, &qd, &qdd);
        let (m, f) = chain.mass_and_bias(&q, &qd);
        assert!((m * qdd + f - tau).amax() < 1e-12 * tau.amax());
        assert!((chain.forward_dynamics(&q, &qd, &tau) - qdd).amax() < 1e-12);
    }

    #[test]
    fn mass_matrix_dot_matches_a_coarser_difference_and_the_skew_property() {
        let chain = SpatialChain::new(&three_link()).unwrap();
        let (q, qd, _) = state::<3>(1.7);
        let md = chain.mass_matrix_dot(&q, &qd);
        // Ṁ − 2C is skew, so θ̇ᵀ Ṁ θ̇ = 2 θ̇ᵀ C θ̇ = 2 θ̇ᵀ(f_without_gravity).
        let rot = chain.rotations(&q);
        let coriolis = chain.rnea_with(&rot, &qd, None, false);
        let lhs = qd.dot(&(md * qd));
        assert!(
            (lhs - 2.0 * qd.dot(&coriolis)).abs() < 1e-8 * lhs.abs().max(1.0),
            "{lhs} vs {}",
            2.0 * qd.dot(&coriolis)
        );
    }

    #[test]
    fn planar_chain_matches_the_closed_form() {
        for gravity in [0.0, 9.81] {
            let links = LinkConfig::<3> { gravity, ..Default::default() };
            let planar = PlanarChain::new(&links).unwrap();
            let spatial = SpatialChain::new(&SpatialChainConfig::planar(&links)).unwrap();
            let (q, qd, _) = state::<3>(0.3);
            let (m0, f0) = planar.mass_and_bias(&q, &qd);
            let (m1, f1) = spatial.mass_and_bias(&q, &qd);
            assert!((m0 - m1).amax() < 1e-13 * m0.amax(), "{m0} vs {m1}");
            assert!((f0 - f1).amax() < 1e-13 * f0.amax().max(1.0), "{f0} vs {f1}");
            let tip = spatial.tip(&q);
            assert!((planar.tip(&q) - tip.xy()).amax() < 1e-14 && tip.z == 0.0);
            assert!((planar.jacobian(&q) - spatial.jacobian(&q).fixed_rows::<2>(0)).amax() < 1e-14);
            assert!(
                (planar.potential_energy(&q) - spatial.potential_energy(&q)).abs() < 1e-12,
                "{} vs {}",
                planar.potential_energy(&q),
                spatial.potential_energy(&q)
            );
            assert!((planar.mass_matrix_dot(&q, &qd) - spatial.mass_matrix_dot(&q, &qd)).amax() < 1e-8);
        }
    }

    #[test]
    fn gravity_is_the_gradient_of_the_potential() {
        let chain = SpatialChain::new(&three_link()).unwrap();
        let (q, _, _) = state::<3>(2.3);
        let g = chain.gravity_torque(&q);
        for j in 0..3 {
            let e = SVector::<f64, 3>::ith(j, 1e-6);
            let d = (chain.potential_energy(&(q + e)) - chain.potential_energy(&(q - e))) / 2e-6;
            assert!((d - g[j]).abs() < 1e-7 * g.amax(), "joint {j}: {d} vs {}", g[j]);
        }
    }

    #[test]
    fn tip_mass_moves_the_inertia_like_a_point_mass() {
        let c = three_link();
        let heavy = SpatialChain::new(&c.with_tip_mass(0.7)).unwrap();
        // The same point mass as a fourth link of zero size at the tip.
        let mut c4 = SpatialChainConfig::<4>::planar(&LinkConfig::default());
        for i in 0..3 {
            for (dst, src) in [
                (&mut c4.origin_xyz, &c.origin_xyz),
                (&mut c4.origin_rpy, &c.origin_rpy),
                (&mut c4.axes, &c.axes),
                (&mut c4.coms, &c.coms),
            ] {
                dst.set_column(i, &src.column(i));
            }
            c4.inertias.set_column(i, &c.inertias.column(i));
            c4.masses[i] = c.masses[i];
        }
        c4.origin_xyz.set_column(3, &c.tip);
        c4.origin_rpy.set_column(3, &Vector3::zeros());
        c4.masses[3] = 0.7;
        c4.coms.set_column(3, &Vector3::zeros());
        c4.inertias.set_column(3, &SVector::zeros());
        c4.gravity = c.gravity;
        let four = SpatialChain::new(&c4).unwrap();
        let (q, qd, _) = state::<3>(1.1);
        let q4 = SVector::<f64, 4>::from_fn(|i, _| if i < 3 { q[i] } else { 0.0 });
        let qd4 = SVector::<f64, 4>::from_fn(|i, _| if i < 3 { qd[i] } else { 0.0 });
        let (m, f) = heavy.mass_and_bias(&q, &qd);
        let (m4, f4) = four.mass_and_bias(&q4, &qd4);
        assert!((m - m4.fixed_view::<3, 3>(0, 0)).amax() < 1e-12);
        assert!((f - f4.fixed_rows::<3>(0)).amax() < 1e-12);
    }

    #[test]
    fn invalid_descriptions_are_refused_by_name() {
        let mut c = three_link();
        c.axes.set_column(0, &Vector3::zeros());
        assert!(SpatialChain::new(&c).unwrap_err().to_string().contains("axes"));
        let mut c = three_link();
        c.inertias[(0, 1)] = -1.0;
        assert!(SpatialChain::new(&c).unwrap_err().to_string().contains("inertias"));
        let mut c = three_link();
        c.masses[2] = f64::NAN;
        assert!(SpatialChain::new(&c).unwrap_err().to_string().contains("masses"));
    }
}
