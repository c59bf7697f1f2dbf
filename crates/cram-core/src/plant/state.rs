//! Plant states as plain structs of static-size vectors, with the vector-space operations RK4
//! needs. The flat order used at the boundaries is the field order.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use super::PlantError;
use crate::integrator::StateSpace;

macro_rules! plant_state {
    ($(#[$doc:meta])* $name:ident { $($(#[$fdoc:meta])* $field:ident),+ }) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
        pub struct $name<const N: usize> {
            $($(#[$fdoc])* pub $field: SVector<f64, N>,)+
        }

        impl<const N: usize> $name<N> {
            /// Number of scalars in the flat representation.
            pub const LEN: usize = N * [$(stringify!($field)),+].len();

            /// Write the state into `out` in field order.
            pub fn write_flat(&self, out: &mut [f64]) -> Result<(), PlantError> {
                if out.len() != Self::LEN {
                    return Err(PlantError::Length { field: "state", expected: Self::LEN, actual: out.len() });
                }
                let mut chunks = out.chunks_exact_mut(N);
                $(chunks.next().expect("length checked").copy_from_slice(self.$field.as_slice());)+
                Ok(())
            }

            /// Read a state from a flat slice in field order.
            pub fn from_flat(flat: &[f64]) -> Result<Self, PlantError> {
                if flat.len() != Self::LEN {
                    return Err(PlantError::Length { field: "state", expected: Self::LEN, actual: flat.len() });
                }
                let mut chunks = flat.chunks_exact(N);
                Ok(Self { $($field: SVector::from_column_slice(chunks.next().expect("length checked")),)+ })
            }

            /// The state as a flat vector (allocates; for the API boundary, not the loop).
            pub fn to_vec(&self) -> Vec<f64> {
                let mut v = vec![0.0; Self::LEN];
                self.write_flat(&mut v).expect("length matches");
                v
            }

            /// Every component is finite.
            pub fn is_finite(&self) -> bool {
                true $(&& self.$field.iter().all(|x| x.is_finite()))+
            }
        }

        impl<const N: usize> StateSpace for $name<N> {
            #[inline(always)]
            fn add_scaled(&self, a: f64, other: &Self) -> Self {
                Self { $($field: self.$field + other.$field * a,)+ }
            }
        }
    };
}

plant_state! {
    /// State of the elastic-joint arm, `x = (θ, θ̇, φ, φ̇)` (the paper's `x1 … x4`).
    ElasticState {
        /// Link angles θ (x1), rad, each relative to the previous link.
        theta,
        /// Link rates θ̇ (x2), rad/s.
        theta_dot,
        /// Motor angles after gear reduction φ (x3), rad.
        phi,
        /// Motor rates φ̇ (x4), rad/s.
        phi_dot
    }
}

plant_state! {
    /// State of the rigid arm, `x = (θ, θ̇)`.
    RigidState {
        /// Joint angles θ, rad.
        theta,
        /// Joint rates θ̇, rad/s.
        theta_dot
    }
}

impl<const N: usize> ElasticState<N> {
    /// At rest at `theta`, motors aligned with the links (no spring load).
    pub fn at_rest(theta: SVector<f64, N>) -> Self {
        Self { theta, theta_dot: SVector::zeros(), phi: theta, phi_dot: SVector::zeros() }
    }
}

impl<const N: usize> RigidState<N> {
    /// At rest at `theta`.
    pub fn at_rest(theta: SVector<f64, N>) -> Self {
        Self { theta, theta_dot: SVector::zeros() }
    }
}
