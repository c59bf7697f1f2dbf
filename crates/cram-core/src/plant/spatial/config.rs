//! The plain-data description of a spatial serial chain ([`SpatialChainConfig`], as a URDF
//! gives it) and the rotation and inertia conversions between its columns and 3×3 matrices.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use serde::{Deserialize, Serialize};

use crate::plant::{LinkConfig, PlantError};
use crate::validate::{self, ValueError};

/// The rigid-body description of a spatial serial chain with `N` revolute joints: one column
/// per joint. Plain data; [`SpatialChain::new`](super::SpatialChain::new) validates it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SpatialChainConfig<const N: usize> {
    /// Position of each joint's frame in the previous joint's frame (the base frame for the
    /// first joint) at zero joint angle, m: URDF `<origin xyz>`.
    #[schemars(with = "Vec<f64>")]
    pub origin_xyz: SMatrix<f64, 3, N>,
    /// Orientation of each joint's frame in the previous one at zero joint angle, as fixed-axis
    /// roll, pitch, yaw, rad: URDF `<origin rpy>`.
    #[schemars(with = "Vec<f64>")]
    pub origin_rpy: SMatrix<f64, 3, N>,
    /// Axis of each joint in its own frame (normalised when built): URDF `<axis xyz>`.
    #[schemars(with = "Vec<f64>")]
    pub axes: SMatrix<f64, 3, N>,
    /// Mass of each link, kg.
    #[schemars(with = "Vec<f64>")]
    pub masses: SVector<f64, N>,
    /// Centre of mass of each link in its joint's frame, m.
    #[schemars(with = "Vec<f64>")]
    pub coms: SMatrix<f64, 3, N>,
    /// Inertia tensor of each link about its centre of mass, in its joint's frame, as
    /// `(ixx, ixy, ixz, iyy, iyz, izz)`, kg·m².
    #[schemars(with = "Vec<f64>")]
    pub inertias: SMatrix<f64, 6, N>,
    /// The tip (tool) point in the last joint's frame, m: where tip errors are measured.
    #[schemars(with = "Vec<f64>")]
    pub tip: Vector3<f64>,
    /// Gravitational acceleration in the base frame, m/s² (e.g. `(0, 0, −9.81)`).
    #[schemars(with = "Vec<f64>")]
    pub gravity: Vector3<f64>,
}

impl<const N: usize> Default for SpatialChainConfig<N> {
    /// The planar chain of [`LinkConfig::default`] (Table I of the paper) as a spatial chain.
    fn default() -> Self {
        Self::planar(&LinkConfig::default())
    }
}

impl<const N: usize> SpatialChainConfig<N> {
    /// The planar chain of uniform rods with tip masses as a spatial chain: links along x,
    /// joint axes along z, gravity along −y. Each rod and its tip mass become one rigid link.
    pub fn planar(p: &LinkConfig<N>) -> Self {
        let mut c = Self {
            origin_xyz: SMatrix::zeros(),
            origin_rpy: SMatrix::zeros(),
            axes: SMatrix::zeros(),
            masses: SVector::zeros(),
            coms: SMatrix::zeros(),
            inertias: SMatrix::zeros(),
            tip: Vector3::new(p.lengths[N - 1], 0.0, 0.0),
            gravity: Vector3::new(0.0, -p.gravity, 0.0),
        };
        for i in 0..N {
            let (m, mt, l) = (p.link_masses[i], p.tip_masses[i], p.lengths[i]);
            if i > 0 {
                c.origin_xyz[(0, i)] = p.lengths[i - 1];
            }
            c.axes[(2, i)] = 1.0;
            let total = m + mt;
            let x = (m * l / 2.0 + mt * l) / total;
            c.masses[i] = total;
            c.coms[(0, i)] = x;
            // A thin rod about its centre plus both point masses shifted to the common centre.
            let izz = m * l * l / 12.0 + m * (l / 2.0 - x).powi(2) + mt * (l - x).powi(2);
            c.inertias[(3, i)] = izz;
            c.inertias[(5, i)] = izz;
        }
        c
    }

    /// Reject non-physical values, naming the field.
    pub fn validate(&self) -> Result<(), PlantError> {
        validate::all_finite("origin_xyz", self.origin_xyz.as_slice())?;
        validate::all_finite("origin_rpy", self.origin_rpy.as_slice())?;
        validate::all_finite("axes", self.axes.as_slice())?;
        validate::all_non_negative("masses", &self.masses)?;
        validate::all_finite("coms", self.coms.as_slice())?;
        validate::all_finite("inertias", self.inertias.as_slice())?;
        validate::all_finite("tip", self.tip.as_slice())?;
        validate::all_finite("gravity", self.gravity.as_slice())?;
        for i in 0..N {
            let norm = self.axes.column(i).norm();
            if norm < 1e-9 {
                return Err(ValueError::NotPositive { field: "axes (norm of each axis)", value: norm }.into());
            }
            // A physical inertia tensor has non-negative principal moments that obey the
            // triangle inequality; allow rounding of what a file holds.
            let eig = inertia_matrix(&self.inertias.column(i).into_owned()).symmetric_eigenvalues();
            let scale = eig.amax().max(f64::MIN_POSITIVE);
            let tol = 1e-9 * scale;
            let (a, b, c) = (eig[0], eig[1], eig[2]);
            if eig.min() < -tol || a > b + c + tol || b > a + c + tol || c > a + b + tol {
                return Err(ValueError::Negative {
                    field: "inertias (principal moments, triangle inequality)",
                    value: eig.min().min(b + c - a).min(a + c - b).min(a + b - c),
                }
                .into());
            }
        }
        Ok(())
    }

    /// The same chain with `mass` kg more as a point mass at the tip.
    pub fn with_tip_mass(&self, mass: f64) -> Self {
        let mut c = *self;
        let i = N - 1;
        let (m0, c0) = (self.masses[i], self.coms.column(i).into_owned());
        let total = m0 + mass;
        if total <= 0.0 {
            return c;
        }
        let com = (c0 * m0 + self.tip * mass) / total;
        let shift = |m: f64, d: Vector3<f64>| (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * m;
        let inertia =
            inertia_matrix(&self.inertias.column(i).into_owned()) + shift(m0, c0 - com) + shift(mass, self.tip - com);
        c.masses[i] = total;
        c.coms.set_column(i, &com);
        c.inertias.set_column(i, &inertia_entries(&inertia));
        c
    }
}

/// `(ixx, ixy, ixz, iyy, iyz, izz)` as a symmetric matrix.
pub(super) fn inertia_matrix(v: &SVector<f64, 6>) -> Matrix3<f64> {
    Matrix3::new(v[0], v[1], v[2], v[1], v[3], v[4], v[2], v[4], v[5])
}

/// A symmetric matrix as `(ixx, ixy, ixz, iyy, iyz, izz)`.
pub(crate) fn inertia_entries(m: &Matrix3<f64>) -> SVector<f64, 6> {
    SVector::<f64, 6>::from_column_slice(&[m[(0, 0)], m[(0, 1)], m[(0, 2)], m[(1, 1)], m[(1, 2)], m[(2, 2)]])
}

/// The URDF roll-pitch-yaw rotation `Rz(yaw) Ry(pitch) Rx(roll)`.
pub fn rpy_matrix(rpy: &Vector3<f64>) -> Matrix3<f64> {
    let (sr, cr) = rpy[0].sin_cos();
    let (sp, cp) = rpy[1].sin_cos();
    let (sy, cy) = rpy[2].sin_cos();
    Matrix3::new(
        cy * cp,
        cy * sp * sr - sy * cr,
        cy * sp * cr + sy * sr,
        sy * cp,
        sy * sp * sr + cy * cr,
        sy * sp * cr - cy * sr,
        -sp,
        cp * sr,
        cp * cr,
    )
}
