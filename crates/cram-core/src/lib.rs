//! # cram-core
//!
//! Neuroadaptive control of elastic-joint robots with the CMAC-RBF Associative Memory
//! (CRAM), after Macnab & D'Eleuterio, *Neuroadaptive control of elastic-joint robots using
//! robust performance enhancement*. Pure Rust: no Python, no allocation in the control loop.
//!
//! The crate is split by concept:
//! - [`plant`]: Spong's reduced model of an n-link planar elastic-joint arm, and the rigid arm;
//! - [`integrator`]: fixed-step classical RK4 with zero-order-hold input;
//! - [`network`]: the CRAM network (sparse CMAC cells, spline × RBF basis, normalisation);
//! - [`trajectory`]: desired joint trajectories, including the paper's catching task;
//! - [`controller`]: neuroadaptive backstepping schemes A–E, rigid-robot variants, baselines;
//! - [`trial`]: the closed loop, per-trial metrics, logs and the multi-trial learner, and the
//!   control period shared with loops that drive their own plant;
//! - [`experiment`]: the composition root: experiment configs and presets, and the learner or
//!   stand-alone controller they build.
//!
//! Everything generic over the number of joints `N` is written with const generics so the
//! hot loop works on static-size `nalgebra` types; the paper's two-link arm is the default.

pub mod budget;
mod field_defaults;
pub mod integrator;
pub mod network;
pub mod plant;
pub mod serial;
pub mod trajectory;
pub mod validate;
pub mod value;

pub use plant::{ElasticArm, ElasticArmConfig, ElasticState, PlantError, RigidArm, RigidArmConfig, RigidState};
pub mod container;
pub mod controller;
pub mod experiment;
pub mod trial;
