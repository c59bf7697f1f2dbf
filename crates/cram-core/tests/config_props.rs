//! Property tests of config validation: arbitrary floats — NaN, ±inf, huge, zero,
//! negative — in any gain or parameter never panic; they build or fail with a named field, and
//! a config that builds runs a short trial without NaN in its metrics.

use cram_core::controller::{NeuroadaptiveConfig, Scheme};
use cram_core::experiment::{ArmConfig, ControllerConfig, ExperimentConfig};
use cram_core::plant::{ElasticArmConfig, LinkConfig};
use cram_core::trajectory::{CatchingTaskConfig, TrajectoryConfig};
use nalgebra::Vector2;
use proptest::prelude::*;

fn any_float() -> impl Strategy<Value = f64> {
    // Mostly plausible values, so that some configs build and run a trial.
    prop_oneof![
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(0.0),
        1 => Just(-0.0),
        1 => Just(1e308),
        1 => Just(-1e308),
        1 => Just(1e-308),
        2 => -1e3..1e3f64,
        40 => 0.05..5.0f64,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn arm_and_controller_configs_never_panic(
        mass in any_float(), stiffness in any_float(), damping in any_float(), inertia in any_float(),
        beta in any_float(), nu in any_float(), eps in any_float(), lambda in any_float(), sigma in any_float(),
        cell in any_float(),
    ) {
        let arm = ElasticArmConfig::<2> {
            links: LinkConfig { link_masses: Vector2::new(mass, 1.0), ..Default::default() },
            stiffness: Vector2::new(10.0, stiffness),
            damping: Vector2::new(damping, 0.0),
            motor_inertias: Vector2::new(inertia, 0.2),
            ..Default::default()
        };
        let mut c = NeuroadaptiveConfig::<2>::paper(Scheme::E);
        c.beta = beta;
        c.nu = nu;
        c.epsilon = eps;
        c.lambda = Vector2::new(lambda, 2.0);
        c.networks[1].sigma = sigma;
        c.networks[2].cell_rate = cell;
        let config = ExperimentConfig {
            arm: ArmConfig::Elastic(arm),
            controller: ControllerConfig::Neuroadaptive(c),
            ..Default::default()
        };
        match config.build() {
            Ok(mut learner) => {
                let m = learner.run_trial(None);
                prop_assert!(m.rms_tip_error.is_finite());
                prop_assert!(m.rms_torque.is_finite());
            }
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }

    #[test]
    fn trajectory_configs_never_panic(
        speed in any_float(), ramp in any_float(), stop_y in any_float(), hold in any_float(), x in any_float(),
    ) {
        let p = CatchingTaskConfig { speed, ramp_time: ramp, stop_y, hold_time: hold, start: [x, 0.0], ..Default::default() };
        if let Ok(t) = TrajectoryConfig::<2>::Catching(p).build() {
            use cram_core::trajectory::Trajectory;
            let d = t.sample(t.duration() * 0.5);
            prop_assert!(d.theta.iter().chain(d.theta_dot.iter()).chain(d.theta_ddot.iter()).all(|v| v.is_finite()));
        }
    }

    #[test]
    fn toml_with_arbitrary_numbers_never_panics(beta in any_float(), period in any_float()) {
        let text = format!("[controller]\nkind = \"neuroadaptive\"\nbeta = {beta:?}\n[trial]\nperiod = {period:?}\n")
            .replace("NaN", "nan");
        match ExperimentConfig::from_toml(&text) {
            Ok(c) => { let _ = c.validate(); }
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }
}
