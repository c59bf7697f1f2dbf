//! The per-step loop allocates nothing: a counting global allocator around whole trials of
//! every controller, after a warm-up trial has created the cells the trajectory needs.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use cram_core::controller::Scheme;
use cram_core::experiment::{AnyController, ControllerConfig, ExperimentConfig};
use cram_core::trial::{run_trial, EstimatorConfig, Quantization, SignalNoise};

struct Counting;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ARMED.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if ARMED.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_in<F: FnOnce()>(f: F) -> usize {
    COUNT.with(|c| c.set(0));
    ARMED.with(|a| a.set(true));
    f();
    ARMED.with(|a| a.set(false));
    COUNT.with(Cell::get)
}

/// Scheme F on hardware with every model on: limits, noise, quantisation, delay, payload.
fn on_real_hardware() -> ExperimentConfig {
    let mut config = ExperimentConfig::scheme(Scheme::F);
    let trial = &mut config.trial;
    trial.actuator.torque_limit = vec![80.0];
    trial.actuator.rate_limit = vec![2e4];
    trial.actuator.speed_limit = vec![40.0];
    trial.sensors.noise.theta = 1e-4;
    trial.sensors.noise.theta_dot = 1e-3;
    trial.sensors.quantization.phi = 1e-5;
    trial.sensors.delay = 2;
    trial.payload.mass = 0.5;
    config
}

/// `config` with estimator `estimator`, as realization 3 (perturbed initial states); with
/// `encoders`, from quantised, noisy, delayed angles alone.
fn estimated(mut config: ExperimentConfig, estimator: EstimatorConfig, encoders: bool) -> ExperimentConfig {
    config.name = format!("{}, {estimator:?}", config.name);
    if encoders {
        let sensors = &mut config.trial.sensors;
        sensors.noise = SignalNoise { theta: 1e-5, phi: 1e-5, ..Default::default() };
        sensors.quantization = Quantization { theta: 5e-5, phi: 5e-5 };
        sensors.delay = 1;
    }
    config.trial.estimator = estimator;
    config.trial.realization.index = 3;
    config
}

#[test]
fn a_whole_trial_allocates_nothing() {
    let configs = [
        ExperimentConfig::scheme(Scheme::A),
        ExperimentConfig::scheme(Scheme::E),
        on_real_hardware(),
        // F completes a trial on the kinematic estimators from exact angles, and on the model
        // observer from encoders; Levant's differentiator chatters F into divergence at 1 ms,
        // so it runs under the PD baseline (the per-period code is the same).
        estimated(ExperimentConfig::scheme(Scheme::F), EstimatorConfig::Kalman(Default::default()), false),
        estimated(ExperimentConfig::scheme(Scheme::F), EstimatorConfig::HighGain(Default::default()), false),
        estimated(on_real_hardware(), EstimatorConfig::Model(Default::default()), true),
        estimated(
            ExperimentConfig::with_controller("pd", ControllerConfig::MotorPd(Default::default())),
            EstimatorConfig::Levant(Default::default()),
            true,
        ),
        ExperimentConfig::with_controller("mb", ControllerConfig::ModelBased(Default::default())),
        ExperimentConfig::with_controller("pd", ControllerConfig::MotorPd(Default::default())),
    ];
    for config in configs {
        let mut learner = config.build().unwrap();
        learner.run_trial(None);
        let mut log = learner.new_log();
        let AnyController::Elastic(l) = &mut learner.controller else { panic!("elastic arm") };
        let mut status = None;
        let n = allocations_in(|| {
            status = Some(run_trial(&l.arm, &mut l.law, &l.trajectory, &l.config, Some(&mut log)).status)
        });
        assert_eq!(status.unwrap().label(), "completed");
        assert_eq!(n, 0, "{}: {n} allocations in a logged trial", config.name);
        assert_eq!(log.len, log.capacity());
    }
}

#[test]
fn the_counter_sees_allocations() {
    // Guards the guard: an allocation inside the armed region is counted.
    let n = allocations_in(|| drop(std::hint::black_box(vec![1u8; 64])));
    assert!(n >= 1);
}

#[test]
fn an_external_loop_allocates_nothing() {
    use cram_core::experiment::AnyController;
    use cram_core::trial::Arm;
    let mut controller = ExperimentConfig::scheme(Scheme::E).build_controller().unwrap();
    let AnyController::Elastic(c) = &mut controller else { panic!("elastic arm") };
    let arm = c.arm;
    let trial = |c: &mut cram_core::trial::Controller<2, _, _, _>| {
        c.reset();
        let mut x = c.initial_state();
        for k in 0..c.steps() {
            let u = c.step(k as f64 * c.period(), &x, None).unwrap();
            arm.advance(&mut x, &u, c.period(), 1);
        }
    };
    trial(c);
    let n = allocations_in(|| trial(c));
    assert_eq!(c.metrics().status.label(), "completed");
    assert_eq!(n, 0, "{n} allocations in an external trial");
}

#[test]
fn a_spatial_arm_trial_allocates_nothing() {
    use cram_core::controller::{ModelBased, Neuroadaptive, NeuroadaptiveConfig};
    use cram_core::plant::{ElasticArm, ElasticArmConfig, LinkConfig, SpatialChainConfig};
    use cram_core::trajectory::{PointToPoint, PointToPointConfig};
    use cram_core::trial::{Learner, TrialConfig};
    use nalgebra::SVector;

    // The paper's links as a spatial chain: the general CRBA / RNEA path, not the closed form.
    let spatial = SpatialChainConfig::<2>::planar(&LinkConfig::default());
    let arm = ElasticArm::new(ElasticArmConfig::<2> { spatial: Some(spatial), ..Default::default() }).unwrap();
    let start = SVector::<f64, 2>::new(-0.9, 1.8);
    let trajectory = PointToPoint::new(PointToPointConfig {
        start,
        goal: start.add_scalar(0.1),
        move_time: 1.0,
        hold_time: 0.2,
        blend: Default::default(),
    })
    .unwrap();
    let f = Neuroadaptive::new(NeuroadaptiveConfig::<2>::paper(Scheme::F)).unwrap();
    let mut learner = Learner::new(arm, f, trajectory, TrialConfig::default());
    learner.run_trial(None);
    let mut log = learner.new_log();
    let l = &mut learner.controller;
    let mut status = None;
    let n = allocations_in(|| {
        status = Some(run_trial(&l.arm, &mut l.law, &l.trajectory, &l.config, Some(&mut log)).status);
    });
    let status = status.unwrap();
    assert_eq!(status.label(), "completed", "{:?}", status.message());
    assert_eq!(n, 0, "scheme F on a spatial arm: {n} allocations in a logged trial");
    assert_eq!(log.tip_dims, 3);
    let mb = ModelBased::new(Default::default(), arm).unwrap();
    let mut learner = Learner::new(arm, mb, trajectory, TrialConfig::default());
    learner.run_trial(None);
    let l = &mut learner.controller;
    let mut status = None;
    let n = allocations_in(|| {
        status = Some(run_trial(&l.arm, &mut l.law, &l.trajectory, &l.config, None).status);
    });
    assert_eq!(status.unwrap().label(), "completed");
    assert_eq!(n, 0, "model-based on a spatial arm: {n} allocations in a trial");
}

/// An experiment of `N` joints on the paper's arm of `arm`'s kind (extra links copy link 2):
/// a slow point-to-point move, or a periodic excitation.
fn joint_space<const N: usize>(
    arm: cram_core::experiment::ArmConfig<N>,
    controller: ControllerConfig<N>,
    periodic: bool,
) -> ExperimentConfig<N> {
    use cram_core::trajectory::{PeriodicConfig, PointToPointConfig, TrajectoryConfig};
    use nalgebra::SVector;
    let start = SVector::<f64, N>::from_fn(|i, _| if N == 1 { -0.3 } else { -0.3 + 0.6 * i as f64 / (N - 1) as f64 });
    let trajectory = if periodic {
        TrajectoryConfig::Periodic(PeriodicConfig {
            center: start,
            base_period: 2.0,
            sine: vec![SVector::repeat(0.01)],
            cosine: vec![SVector::repeat(0.005)],
            ramp_time: 0.5,
            cycles: 0.5,
        })
    } else {
        TrajectoryConfig::PointToPoint(PointToPointConfig {
            start,
            goal: start.add_scalar(0.02),
            move_time: 2.0,
            hold_time: 0.1,
            blend: Default::default(),
        })
    };
    ExperimentConfig { name: format!("{N} joints"), arm, trajectory, controller, ..ExperimentConfig::default() }
}

fn allocations_of_a_trial<const N: usize>(config: ExperimentConfig<N>) {
    let mut learner = config.build().unwrap();
    learner.run_trial(None);
    let mut log = learner.new_log();
    let mut status = None;
    let n = match &mut learner.controller {
        AnyController::Elastic(l) => allocations_in(|| {
            status = Some(run_trial(&l.arm, &mut l.law, &l.trajectory, &l.config, Some(&mut log)).status)
        }),
        AnyController::Rigid(l) => allocations_in(|| {
            status = Some(run_trial(&l.arm, &mut l.law, &l.trajectory, &l.config, Some(&mut log)).status)
        }),
    };
    let status = status.unwrap();
    assert_eq!(status.label(), "completed", "{} {}: {:?}", config.name, config.controller.kind(), status.message());
    assert_eq!(n, 0, "{} {}: {n} allocations in a logged trial", config.name, config.controller.kind());
    assert_eq!(log.joints, N);
}

#[test]
fn trials_of_other_joint_counts_allocate_nothing() {
    use cram_core::controller::NeuroadaptiveConfig;
    use cram_core::experiment::ArmConfig;
    fn elastic<const N: usize>() -> ArmConfig<N> {
        ArmConfig::Elastic(Default::default())
    }
    fn rigid<const N: usize>() -> ArmConfig<N> {
        ArmConfig::Rigid(Default::default())
    }
    for periodic in [false, true] {
        let e = ControllerConfig::Neuroadaptive(NeuroadaptiveConfig::<3>::paper(Scheme::E));
        allocations_of_a_trial::<3>(joint_space(elastic(), e, periodic));
        allocations_of_a_trial::<3>(joint_space(elastic(), ControllerConfig::ModelBased(Default::default()), periodic));
        allocations_of_a_trial::<7>(joint_space(elastic(), ControllerConfig::MotorPd(Default::default()), periodic));
        allocations_of_a_trial::<1>(joint_space(
            elastic(),
            ControllerConfig::Neuroadaptive(NeuroadaptiveConfig::paper(Scheme::F)),
            periodic,
        ));
        allocations_of_a_trial::<7>(joint_space(
            rigid(),
            ControllerConfig::RigidNeuroadaptive(Default::default()),
            periodic,
        ));
        allocations_of_a_trial::<3>(joint_space(rigid(), ControllerConfig::JointPd(Default::default()), periodic));
    }
}
