//! Drive a plant of your own with the neuroadaptive controller, without the built-in trial.
//!
//! `cargo run --release --example own_plant -- 10`
//!
//! The plant here is the paper's elastic arm with Coulomb friction on the motors, integrated
//! by its own semi-implicit Euler scheme at 10 substeps a period: a stand-in for another
//! simulator or a real arm. The controller only sees the measured state `(θ, θ̇, φ, φ̇)` once
//! per period and returns the torque, held until the next period (zero-order hold).

use cram_core::controller::Scheme;
use cram_core::experiment::{AnyController, ExperimentConfig};
use cram_core::integrator::Dynamics;
use cram_core::plant::{ElasticArm, ElasticState};
use nalgebra::Vector2;

/// A plant the core knows nothing about: its own state update, its own friction.
struct MyArm {
    model: ElasticArm<2>,
    /// Coulomb friction torque on each motor, N·m.
    friction: Vector2<f64>,
    state: ElasticState<2>,
}

impl MyArm {
    /// Advance `h` seconds with the torque `u` held, in `substeps` semi-implicit Euler steps.
    fn advance(&mut self, u: &Vector2<f64>, h: f64, substeps: usize) {
        let dt = h / substeps as f64;
        for _ in 0..substeps {
            // Smoothed Coulomb friction: full strength above about 0.01 rad/s.
            let friction = self.friction.component_mul(&self.state.phi_dot.map(|w| (w / 0.01).tanh()));
            let f = self.model.derivative(&self.state, &(u - friction));
            let x = &mut self.state;
            x.theta_dot += f.theta_dot * dt;
            x.phi_dot += f.phi_dot * dt;
            x.theta += x.theta_dot * dt;
            x.phi += x.phi_dot * dt;
        }
    }
}

fn main() {
    let trials: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(10);
    // Scheme E on the paper's catching task at h = 1 ms; the arm of the config is the
    // controller's model (tip kinematics for the metrics, the starting state).
    let config = ExperimentConfig::scheme(Scheme::E);
    let AnyController::Elastic(mut controller) = config.build_controller().expect("valid config") else {
        unreachable!("scheme E drives the elastic arm")
    };
    let h = controller.period();
    let mut plant =
        MyArm { model: ElasticArm::paper(), friction: Vector2::new(0.05, 0.02), state: controller.initial_state() };
    for trial in 1..=trials {
        controller.reset(); // a new trial: what is learned stays
        plant.state = controller.initial_state();
        for k in 0..controller.steps() {
            let t = k as f64 * h;
            // Measure, control, apply: the same control period the built-in trial runs.
            let u = controller.step(t, &plant.state, None).expect("the controller runs");
            plant.advance(&u, h, 10);
        }
        let m = controller.metrics();
        println!(
            "trial {trial:3}: rms tip error {:.3e} m, peak torque {:.3} N·m, cells {}, {}",
            m.rms_tip_error,
            m.peak_torque,
            m.stored_cells,
            m.status.label()
        );
    }
}
