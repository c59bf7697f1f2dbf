//! Desired trajectories: the catching task's figures (`docs/experiment.md`), exact derivatives and C³
//! continuity, point-to-point moves, sampled trajectories, config files, no allocation.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use cram_core::trajectory::{
    AnyTrajectory, Blend, CatchingTask, CatchingTaskConfig, Desired, Periodic, PeriodicConfig, PointToPoint,
    PointToPointConfig, SampledTrajectory, SampledTrajectoryConfig, Trajectory, TrajectoryConfig, TrajectoryError,
};
use cram_core::validate::ValueError;
use nalgebra::{SVector, Vector2, Vector3};

// ---------------------------------------------------------------------------------------------
// Allocation counter (per thread, so parallel tests do not disturb each other).

struct Counting;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_in(f: impl FnOnce()) -> usize {
    let before = ALLOCS.with(|c| c.get());
    f();
    ALLOCS.with(|c| c.get()) - before
}

// ---------------------------------------------------------------------------------------------
// Helpers.

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

fn assert_vec_close<const N: usize>(a: &SVector<f64, N>, b: &SVector<f64, N>, tol: f64, what: &str) {
    let err = (a - b).amax();
    assert!(err <= tol, "{what}: {a:?} vs {b:?} (max error {err:e} > {tol:e})");
}

/// Central differences of θ_d and θ̇_d against θ̇_d and θ̈_d at `t`.
fn assert_consistent<const N: usize>(traj: &impl Trajectory<N>, t: f64, tol: f64) {
    let h = 1e-5;
    let (a, b, d) = (traj.sample(t - h), traj.sample(t + h), traj.sample(t));
    assert_vec_close(&((b.theta - a.theta) / (2.0 * h)), &d.theta_dot, tol, &format!("θ̇_d at t = {t}"));
    assert_vec_close(&((b.theta_dot - a.theta_dot) / (2.0 * h)), &d.theta_ddot, tol, &format!("θ̈_d at t = {t}"));
}

/// Peak |θ̇_d| and |θ̈_d| per joint over `[a, b]` on a 0.1 ms grid.
fn peaks(task: &CatchingTask, a: f64, b: f64) -> ([f64; 2], [f64; 2]) {
    let n = ((b - a) / 1e-4).round() as usize;
    let (mut rate, mut acc) = ([0.0f64; 2], [0.0f64; 2]);
    for k in 0..=n {
        let d = task.sample(a + (b - a) * k as f64 / n as f64);
        for i in 0..2 {
            rate[i] = rate[i].max(d.theta_dot[i].abs());
            acc[i] = acc[i].max(d.theta_ddot[i].abs());
        }
    }
    (rate, acc)
}

fn within(value: f64, expected: f64, rel: f64) -> bool {
    (value - expected).abs() <= rel * expected.abs()
}

// ---------------------------------------------------------------------------------------------
// Catching task.

#[test]
fn catching_paper_timing_and_start() {
    let task = CatchingTask::paper();
    let th0 = task.initial_theta();
    assert!(close(th0[0], -0.9273, 1e-4) && close(th0[1], 1.8546, 1e-4), "θ(0) = {th0:?}");
    assert!(close(task.stop_start(), 5.25, 1e-12), "t_s = {}", task.stop_start());
    assert!(close(task.hold_start().unwrap(), 5.55, 1e-12));
    assert!(close(task.duration(), 7.55, 1e-12));
    assert!(close(task.ramp_end(), 0.5, 0.0));
    let d0 = task.sample(0.0);
    assert_eq!(d0, Desired::at_rest(th0));
    assert_vec_close(&task.tip_path(0.0), &Vector2::new(1.2, 0.0), 1e-12, "tip at t = 0");
    assert_eq!(CatchingTask::default(), task);
}

/// The task's quoted "peak accelerations ≈ 0.47 and 0.91 rad/s²" are joint 1's peaks in the speed ramp
/// (0.473) and in the stop (0.914); joint 2 peaks at 0.713 (in the stop) and stays below
/// 0.03 rad/s² in the ramp.
#[test]
fn catching_peak_rates_and_accelerations() {
    let task = CatchingTask::paper();
    let (ts, th) = (task.stop_start(), task.hold_start().unwrap());
    let (ramp_rate, ramp_acc) = peaks(&task, 0.0, 0.5);
    let (_, cruise_acc) = peaks(&task, 0.5, ts);
    let (stop_rate, stop_acc) = peaks(&task, ts, th);
    let (rate, acc) = peaks(&task, -1.0, task.duration() + 1.0);

    assert!(within(ramp_acc[0], 0.4734, 0.05), "ramp peak θ̈1 = {}", ramp_acc[0]);
    assert!(ramp_acc[1] < 0.03, "ramp peak θ̈2 = {}", ramp_acc[1]);
    assert!(cruise_acc[0] < 0.02 && cruise_acc[1] < 0.03, "cruise θ̈ = {cruise_acc:?}");
    assert!(within(stop_acc[0], 0.9139, 0.05), "stop peak θ̈1 = {}", stop_acc[0]);
    assert!(within(stop_acc[1], 0.7130, 0.05), "stop peak θ̈2 = {}", stop_acc[1]);
    assert!(within(acc[0], 0.9139, 0.05) && within(acc[1], 0.7130, 0.05), "trial peak θ̈ = {acc:?}");

    assert!(within(rate[0], 0.1461, 0.05) && within(rate[1], 0.1127, 0.05), "trial peak θ̇ = {rate:?}");
    assert!(within(ramp_rate[0], 0.1278, 0.05), "θ̇1 at the end of the ramp = {}", ramp_rate[0]);
    assert!(stop_rate[0] <= rate[0] + 1e-12);
}

#[test]
fn catching_rest_and_hold() {
    let task = CatchingTask::paper();
    let rest = task.rest_theta();
    let tip = task.forward_kinematics(&rest);
    assert!(close(tip.x, 1.2, 1e-3) && close(tip.y, 0.7725, 1e-3), "rest tip = {tip:?}");
    let th = task.hold_start().unwrap();
    for t in [th, th + 0.5, task.duration(), task.duration() + 3.0, f64::INFINITY] {
        assert_eq!(task.sample(t), Desired::at_rest(rest), "t = {t}");
        assert_eq!(task.jerk(t), Vector2::zeros());
    }
    for t in [-1e-9, -5.0, f64::NEG_INFINITY] {
        assert_eq!(task.sample(t), Desired::at_rest(task.initial_theta()), "t = {t}");
    }
    assert_vec_close(&task.tip_path(100.0), &tip, 0.0, "tip after the end");
    assert!(task.sample(f64::NAN).is_finite());
}

#[test]
fn catching_cartesian_phase_is_the_planned_path() {
    let task = CatchingTask::paper();
    let ts = task.stop_start();
    let n = 2000;
    for k in 0..=n {
        let t = ts * k as f64 / n as f64;
        let p = task.tip_path(t);
        let v = task.tip_velocity(t);
        assert!(close(p.x, 1.2, 1e-12), "x({t}) = {}", p.x);
        assert!(v.x.abs() < 1e-12, "ẋ({t}) = {}", v.x);
        let (y, yd) = if t < 0.5 {
            let tau = t / 0.5;
            let s = 10.0 * tau.powi(3) - 15.0 * tau.powi(4) + 6.0 * tau.powi(5);
            (0.15 * 0.5 * (2.5 * tau.powi(4) - 3.0 * tau.powi(5) + tau.powi(6)), 0.15 * s)
        } else {
            (0.15 * (t - 0.25), 0.15)
        };
        assert!(close(p.y, y, 1e-12), "y({t}) = {} vs {y}", p.y);
        assert!(close(v.y, yd, 1e-12), "ẏ({t}) = {} vs {yd}", v.y);
        if t >= 0.5 {
            assert!(close(v.y, 0.15, 1e-12), "ẏ({t}) = {}", v.y);
        }
    }
    assert!(close(task.tip_path(ts).y, 0.75, 1e-12));
    // The stop leaves the line only slightly and keeps moving up.
    let p = task.tip_path(task.hold_start().unwrap());
    assert!(p.y > 0.77 && (p.x - 1.2).abs() < 1e-3, "{p:?}");
}

#[test]
fn catching_rates_are_exact_derivatives() {
    let task = CatchingTask::paper();
    let ts = task.stop_start();
    let th = task.hold_start().unwrap();
    let mut times: Vec<f64> = (0..=1510).map(|k| k as f64 * 0.005).collect();
    for b in [0.0, 0.5, ts, th] {
        times.extend([b - 3e-5, b - 1e-5, b, b + 1e-5, b + 3e-5]);
    }
    for &t in &times {
        assert_consistent(&task, t, 1e-6);
        // θ⃛_d against a central difference of θ̈_d (the snap jumps at the phase boundaries,
        // which costs O(h) there).
        let h = 1e-5;
        let fd = (task.sample(t + h).theta_ddot - task.sample(t - h).theta_ddot) / (2.0 * h);
        assert_vec_close(&fd, &task.jerk(t), 1e-3, &format!("θ⃛_d at t = {t}"));
    }
}

/// C³ at the start, the end of the ramp, the start of the stop and the start of the hold: the
/// left and right limits of θ, θ̇, θ̈ and θ⃛ agree.
#[test]
fn catching_is_c3_at_every_phase_boundary() {
    let task = CatchingTask::paper();
    let eps = 1e-10;
    for b in [0.0, 0.5, task.stop_start(), task.hold_start().unwrap()] {
        let (l, r) = (task.sample(b - eps), task.sample(b));
        assert_vec_close(&l.theta, &r.theta, 1e-8, &format!("θ at {b}"));
        assert_vec_close(&l.theta_dot, &r.theta_dot, 1e-8, &format!("θ̇ at {b}"));
        assert_vec_close(&l.theta_ddot, &r.theta_ddot, 1e-8, &format!("θ̈ at {b}"));
        assert_vec_close(&task.jerk(b - eps), &task.jerk(b), 1e-6, &format!("θ⃛ at {b}"));
    }
    // The stop is a real deceleration: the jerk is not trivially zero inside it.
    assert!(task.jerk(task.stop_start() + 0.01).amax() > 1.0);
}

#[test]
fn catching_lower_elbow_tracks_the_same_path() {
    let task = CatchingTask::new(CatchingTaskConfig { elbow_up: false, ..Default::default() }).unwrap();
    let th0 = task.initial_theta();
    assert!(close(th0[0], 0.9273, 1e-4) && close(th0[1], -1.8546, 1e-4), "θ(0) = {th0:?}");
    for k in 0..=100 {
        let t = task.stop_start() * k as f64 / 100.0;
        assert!(close(task.tip_path(t).x, 1.2, 1e-12));
        assert_vec_close(&task.tip_path(t), &CatchingTask::paper().tip_path(t), 1e-12, "tip");
        assert_consistent(&task, t, 1e-6);
    }
}

/// A path at x < 0 that crosses y = 0: the base angle must not wrap by 2π.
#[test]
fn catching_path_behind_the_base_does_not_wrap() {
    let p = CatchingTaskConfig { start: [-1.2, -0.3], stop_y: 0.5, ..Default::default() };
    let task = CatchingTask::new(p).unwrap();
    let n = 5000;
    let mut prev = task.sample(0.0).theta;
    for k in 1..=n {
        let t = task.duration() * k as f64 / n as f64;
        let d = task.sample(t);
        assert!((d.theta - prev).amax() < 0.01, "jump at t = {t}: {prev:?} → {:?}", d.theta);
        prev = d.theta;
        if t < task.stop_start() {
            assert!(close(task.tip_path(t).x, -1.2, 1e-12));
        }
        assert_consistent(&task, t, 1e-6);
    }
}

#[test]
fn catching_validation_names_the_field() {
    let bad = |p: CatchingTaskConfig| CatchingTask::new(p).unwrap_err();
    let d = CatchingTaskConfig::default();
    assert_eq!(
        bad(CatchingTaskConfig { speed: -0.1, ..d }),
        TrajectoryError::Value(ValueError::OutOfRange { field: "speed", value: -0.1, min: 1e-6, max: 1e3 })
    );
    assert_eq!(
        bad(CatchingTaskConfig { ramp_time: 0.0, ..d }),
        TrajectoryError::Value(ValueError::OutOfRange { field: "ramp_time", value: 0.0, min: 1e-3, max: 1e5 })
    );
    assert_eq!(
        bad(CatchingTaskConfig { stop_time: 0.0, ..d }),
        TrajectoryError::Value(ValueError::OutOfRange { field: "stop_time", value: 0.0, min: 1e-3, max: 1e5 })
    );
    assert_eq!(
        bad(CatchingTaskConfig { hold_time: -1.0, ..d }),
        TrajectoryError::Value(ValueError::OutOfRange { field: "hold_time", value: -1.0, min: 0.0, max: 1e5 })
    );
    assert!(matches!(
        bad(CatchingTaskConfig { start: [f64::NAN, 0.0], ..d }),
        TrajectoryError::Value(ValueError::NotFinite { field: "start", .. })
    ));
    assert!(matches!(
        bad(CatchingTaskConfig { lengths: [1.0, 0.0], ..d }),
        TrajectoryError::Value(ValueError::NotPositive { field: "lengths", .. })
    ));
    // The ramp covers speed·ramp_time/2 = 3.75 cm.
    match bad(CatchingTaskConfig { stop_y: 0.03, ..d }) {
        TrajectoryError::StopInRamp { stop_y, ramp_end_y } => {
            assert_eq!(stop_y, 0.03);
            assert!(close(ramp_end_y, 0.0375, 1e-15));
        }
        e => panic!("{e}"),
    }
    assert!(CatchingTask::new(CatchingTaskConfig { stop_y: 0.04, ..d }).is_ok());
    // √(1.2² + 1.6²) = 2.0: the end of the path touches the outer boundary.
    assert!(matches!(
        bad(CatchingTaskConfig { stop_y: 1.6, ..d }),
        TrajectoryError::Unreachable { field: "stop_y", max, .. } if max == 2.0
    ));
    assert!(CatchingTask::new(CatchingTaskConfig { stop_y: 1.55, ..d }).is_ok());
    assert!(matches!(
        bad(CatchingTaskConfig { start: [2.1, 0.0], ..d }),
        TrajectoryError::Unreachable { field: "start", .. }
    ));
    // Unequal links leave a hole of radius 0.5 around the base; the path at x = 0.3 crosses it.
    let e = bad(CatchingTaskConfig { start: [0.3, -0.5], lengths: [1.0, 0.5], ..d });
    assert!(matches!(e, TrajectoryError::Unreachable { field: "start", y, min, .. } if y == 0.0 && min == 0.5), "{e}");
    assert!(e.to_string().contains("start"), "{e}");
}

// ---------------------------------------------------------------------------------------------
// Point to point.

#[test]
fn point_to_point_septic_is_c3_rest_to_rest() {
    let p = PointToPointConfig {
        start: Vector3::new(0.1, -0.2, 0.3),
        goal: Vector3::new(0.6, 0.3, -0.7),
        move_time: 2.0,
        hold_time: 1.0,
        blend: Blend::Septic,
    };
    let traj = PointToPoint::new(p).unwrap();
    assert_eq!(traj.duration(), 3.0);
    assert_eq!(traj.hold_start(), Some(2.0));
    assert_eq!(traj.sample(-1.0), Desired::at_rest(p.start));
    assert_eq!(traj.sample(0.0), Desired::at_rest(p.start));
    assert_eq!(traj.sample(2.0), Desired::at_rest(p.goal));
    assert_eq!(traj.sample(10.0), Desired::at_rest(p.goal));
    let delta = p.goal - p.start;
    // Peak rate 35/16·Δ/T at mid-move, peak acceleration 7.5132·Δ/T².
    assert_vec_close(&traj.sample(1.0).theta_dot, &(delta * (35.0 / 16.0 / 2.0)), 1e-12, "mid rate");
    assert_vec_close(&traj.sample(1.0).theta, &((p.start + p.goal) / 2.0), 1e-12, "mid position");
    let acc = (0..=20000).map(|k| traj.sample(k as f64 * 1e-4).theta_ddot[2].abs()).fold(0.0, f64::max);
    assert!(close(acc, 7.513188 * 1.0 / 4.0, 1e-5), "peak θ̈3 = {acc}");
    for k in 0..=300 {
        assert_consistent(&traj, k as f64 * 0.01, 1e-6);
    }
    let eps = 1e-10;
    for b in [0.0, 2.0] {
        assert_vec_close(&traj.sample(b - eps).theta_ddot, &traj.sample(b + eps).theta_ddot, 1e-8, "θ̈");
        assert_vec_close(&traj.jerk(b - eps), &traj.jerk(b + eps), 1e-6, "septic jerk");
    }
}

#[test]
fn point_to_point_quintic_is_c2_with_a_jerk_step() {
    let p = PointToPointConfig { blend: Blend::Quintic, ..PointToPointConfig::<2>::default() };
    let traj = PointToPoint::new(p).unwrap();
    assert_eq!(traj.duration(), 5.0);
    // Off the ends, where the jerk steps and central differences lose an order.
    for k in 0..500 {
        assert_consistent(&traj, k as f64 * 0.01 + 0.005, 1e-6);
    }
    let eps = 1e-10;
    assert_vec_close(&traj.sample(-eps).theta_ddot, &traj.sample(eps).theta_ddot, 1e-8, "θ̈ at 0");
    // s'''(0) = 60: the jerk jumps by 60·Δ/T³ at the start.
    assert!(close(traj.jerk(eps)[0], 60.0 * 0.5 / 27.0, 1e-6), "{}", traj.jerk(eps)[0]);
}

#[test]
fn point_to_point_validation_names_the_field() {
    let d = PointToPointConfig::default();
    let err = |p| PointToPoint::<2>::new(p).unwrap_err();
    assert_eq!(
        err(PointToPointConfig { move_time: 0.0, ..d }),
        TrajectoryError::Value(ValueError::OutOfRange { field: "move_time", value: 0.0, min: 1e-3, max: 1e5 })
    );
    assert_eq!(
        err(PointToPointConfig { hold_time: -0.5, ..d }),
        TrajectoryError::Value(ValueError::OutOfRange { field: "hold_time", value: -0.5, min: 0.0, max: 1e5 })
    );
    assert!(matches!(
        err(PointToPointConfig { goal: Vector2::new(0.0, f64::INFINITY), ..d }),
        TrajectoryError::Value(ValueError::NotFinite { field: "goal", .. })
    ));
}

// ---------------------------------------------------------------------------------------------
// SampledTrajectory.

/// θ_d, θ̇_d, θ̈_d arrays.
type Samples = (Vec<Vector2<f64>>, Vec<Vector2<f64>>, Vec<Vector2<f64>>);

fn sine_samples(dt: f64, n: usize) -> Samples {
    let t = |k: usize| k as f64 * dt;
    (
        (0..n).map(|k| Vector2::new(t(k).sin(), 0.5 * t(k).cos())).collect(),
        (0..n).map(|k| Vector2::new(t(k).cos(), -0.5 * t(k).sin())).collect(),
        (0..n).map(|k| Vector2::new(-t(k).sin(), -0.5 * t(k).cos())).collect(),
    )
}

#[test]
fn sampled_interpolates_linearly_and_holds_the_ends_as_given() {
    let (th, thd, thdd) = sine_samples(0.01, 101);
    let traj = SampledTrajectory::new(0.01, th.clone(), thd.clone(), thdd.clone()).unwrap();
    assert_eq!(traj.len(), 101);
    assert!(close(traj.duration(), 1.0, 1e-12));
    assert_eq!(traj.hold_start(), None);
    for k in [0, 1, 37, 99, 100] {
        let d = traj.sample(k as f64 * 0.01);
        assert_vec_close(&d.theta, &th[k], 1e-12, "θ at a sample");
        assert_vec_close(&d.theta_dot, &thd[k], 1e-12, "θ̇ at a sample");
        assert_vec_close(&d.theta_ddot, &thdd[k], 1e-12, "θ̈ at a sample");
    }
    let mid = traj.sample(0.375);
    assert_vec_close(&mid.theta, &((th[37] + th[38]) / 2.0), 1e-12, "θ midway");
    assert_vec_close(&mid.theta_ddot, &((thdd[37] + thdd[38]) / 2.0), 1e-12, "θ̈ midway");
    let quarter = traj.sample(0.3725);
    assert_vec_close(&quarter.theta_dot, &(thd[37] * 0.75 + thd[38] * 0.25), 1e-12, "θ̇ a quarter in");
    // Beyond the ends: the end samples as given, rates not zeroed.
    assert_eq!(traj.sample(5.0), Desired { theta: th[100], theta_dot: thd[100], theta_ddot: thdd[100] });
    assert_eq!(traj.sample(-5.0), Desired { theta: th[0], theta_dot: thd[0], theta_ddot: thdd[0] });
    assert!(traj.sample(5.0).theta_dot[0].abs() > 0.5);
    // The interpolant of a consistent sine is consistent to O(dt).
    assert_consistent(&traj, 0.503, 0.01);
    let held = traj.with_hold_start(0.8).unwrap();
    assert_eq!(held.hold_start(), Some(0.8));
}

#[test]
fn sampled_from_flat_is_row_major() {
    let theta = [0.0, 10.0, 1.0, 11.0, 2.0, 12.0];
    let zeros = [0.0; 6];
    let traj = SampledTrajectory::<2>::from_flat(0.5, &theta, &zeros, &zeros).unwrap();
    assert_eq!(traj.len(), 3);
    assert_eq!(traj.sample_period(), 0.5);
    assert_eq!(traj.sample(0.5).theta, Vector2::new(1.0, 11.0));
    assert_eq!(traj.sample(0.75).theta, Vector2::new(1.5, 11.5));
    assert_eq!(
        SampledTrajectory::<2>::from_flat(0.5, &theta[..5], &zeros[..5], &zeros[..5]).unwrap_err(),
        TrajectoryError::NotRows { field: "theta", len: 5, joints: 2 }
    );
    assert_eq!(
        SampledTrajectory::<2>::from_flat(0.5, &theta, &zeros[..4], &zeros).unwrap_err(),
        TrajectoryError::Length { field: "theta_dot", expected: 3, actual: 2 }
    );
}

#[test]
fn sampled_validation_names_the_field() {
    let (th, thd, thdd) = sine_samples(0.01, 5);
    assert_eq!(
        SampledTrajectory::new(0.0, th.clone(), thd.clone(), thdd.clone()).unwrap_err(),
        TrajectoryError::Value(ValueError::NotPositive { field: "sample_period", value: 0.0 })
    );
    assert_eq!(
        SampledTrajectory::new(0.01, th[..1].to_vec(), thd[..1].to_vec(), thdd[..1].to_vec()).unwrap_err(),
        TrajectoryError::TooFewSamples { field: "theta", min: 2, actual: 1 }
    );
    assert_eq!(
        SampledTrajectory::new(0.01, th.clone(), thd.clone(), thdd[..4].to_vec()).unwrap_err(),
        TrajectoryError::Length { field: "theta_ddot", expected: 5, actual: 4 }
    );
    let mut bad = thd.clone();
    bad[3][1] = f64::NAN;
    match SampledTrajectory::new(0.01, th.clone(), bad, thdd.clone()).unwrap_err() {
        TrajectoryError::NotFiniteSample { field: "theta_dot", sample: 3, joint: 1, value } => assert!(value.is_nan()),
        e => panic!("{e}"),
    }
    let traj = SampledTrajectory::new(0.01, th, thd, thdd).unwrap();
    assert!(matches!(
        traj.with_hold_start(0.05).unwrap_err(),
        TrajectoryError::OutOfRange { field: "hold_start", value: 0.05, .. }
    ));
}

// ---------------------------------------------------------------------------------------------
// Config files.

#[test]
fn config_toml_defaults_and_overrides() {
    let cfg: TrajectoryConfig = toml::from_str("kind = \"catching\"").unwrap();
    assert_eq!(cfg, TrajectoryConfig::default());
    assert_eq!(cfg.build().unwrap(), AnyTrajectory::from(CatchingTask::paper()));

    let cfg: TrajectoryConfig = toml::from_str("kind = \"catching\"\nstop_y = 0.6\nhold_time = 1.0").unwrap();
    let traj = cfg.build().unwrap();
    assert!(close(traj.duration(), 0.25 + 4.0 + 0.3 + 1.0, 1e-12), "{}", traj.duration());

    assert!(toml::from_str::<TrajectoryConfig>("kind = \"catching\"\nstopy = 0.6").is_err());
    assert!(toml::from_str::<TrajectoryConfig>("kind = \"spiral\"").is_err());

    let cfg: TrajectoryConfig =
        toml::from_str("kind = \"point_to_point\"\nstart = [0.0, 0.0]\ngoal = [1.0, -1.0]\nmove_time = 2.0").unwrap();
    let expected = PointToPointConfig {
        start: Vector2::zeros(),
        goal: Vector2::new(1.0, -1.0),
        move_time: 2.0,
        hold_time: 2.0,
        blend: Blend::Septic,
    };
    assert_eq!(cfg, TrajectoryConfig::PointToPoint(expected));
    let cfg: TrajectoryConfig = toml::from_str(
        "kind = \"point_to_point\"\nstart = [0.0, 0.0]\ngoal = [1.0, -1.0]\nmove_time = 2.0\nblend = \"quintic\"",
    )
    .unwrap();
    assert_eq!(cfg, TrajectoryConfig::PointToPoint(PointToPointConfig { blend: Blend::Quintic, ..expected }));

    let bad: TrajectoryConfig = toml::from_str("kind = \"catching\"\nspeed = -1.0").unwrap();
    assert_eq!(
        bad.build().unwrap_err(),
        TrajectoryError::Value(ValueError::OutOfRange { field: "speed", value: -1.0, min: 1e-6, max: 1e3 })
    );
}

/// As a section of a larger config file, like the module doc's example.
#[test]
fn config_as_a_toml_section() {
    #[derive(serde::Deserialize)]
    struct File {
        trajectory: TrajectoryConfig,
    }
    let f: File = toml::from_str("[trajectory]\nkind = \"catching\"\nstop_y = 0.75\n").unwrap();
    assert_eq!(f.trajectory.build().unwrap(), AnyTrajectory::from(CatchingTask::paper()));
}

#[test]
fn config_round_trips_every_kind() {
    let (th, thd, thdd) = sine_samples(0.1, 4);
    let configs = [
        TrajectoryConfig::Catching(CatchingTaskConfig { stop_y: 0.5, ..Default::default() }),
        TrajectoryConfig::PointToPoint(PointToPointConfig::default()),
        TrajectoryConfig::Sampled(SampledTrajectoryConfig {
            sample_period: 0.1,
            theta: th,
            theta_dot: thd,
            theta_ddot: thdd,
            hold_start: Some(0.2),
        }),
        TrajectoryConfig::Periodic(PeriodicConfig {
            sine: vec![Vector2::new(0.25, -0.125), Vector2::new(0.0625, 0.5)],
            cosine: vec![Vector2::new(0.5, 0.0), Vector2::new(-0.25, 0.125)],
            ..Default::default()
        }),
    ];
    for cfg in configs {
        // TOML parses floats exactly; serde_json (without its `float_roundtrip` feature) may be
        // off in the last bit, so JSON is checked on short decimals only.
        let text = toml::to_string(&cfg).unwrap();
        let back: TrajectoryConfig = toml::from_str(&text).unwrap();
        assert_eq!(back, cfg, "{text}");
        if !matches!(cfg, TrajectoryConfig::Sampled(_)) {
            let json = serde_json::to_string(&cfg).unwrap();
            assert_eq!(serde_json::from_str::<TrajectoryConfig>(&json).unwrap(), cfg, "{json}");
        }
        let built = cfg.build().unwrap();
        assert_eq!(built.config(), cfg);
        // The enum dispatches to the same trajectory.
        let direct: Box<dyn Trajectory<2>> = match &cfg {
            TrajectoryConfig::Catching(p) => Box::new(CatchingTask::new(*p).unwrap()),
            TrajectoryConfig::PointToPoint(p) => Box::new(PointToPoint::new(*p).unwrap()),
            TrajectoryConfig::Sampled(p) => Box::new(SampledTrajectory::from_params(p.clone()).unwrap()),
            TrajectoryConfig::Periodic(p) => Box::new(Periodic::new(p.clone()).unwrap()),
        };
        assert_eq!(built.duration(), direct.duration());
        assert_eq!(built.hold_start(), direct.hold_start());
        for k in 0..50 {
            let t = k as f64 * 0.17 - 0.5;
            assert_eq!(built.sample(t), direct.sample(t));
        }
    }
    assert!(serde_json::to_string(&TrajectoryConfig::<2>::default()).unwrap().contains("\"kind\":\"catching\""));
}

// ---------------------------------------------------------------------------------------------
// The control loop's contract.

#[test]
fn sampling_does_not_allocate() {
    let (th, thd, thdd) = sine_samples(0.001, 1000);
    let trajectories: [AnyTrajectory; 3] = [
        CatchingTask::paper().into(),
        PointToPoint::new(PointToPointConfig::default()).unwrap().into(),
        SampledTrajectory::new(0.001, th, thd, thdd).unwrap().into(),
    ];
    for traj in &trajectories {
        let mut acc = 0.0;
        let n = allocations_in(|| {
            for k in 0..10_000 {
                let d = traj.sample(k as f64 * 1e-3 - 1.0);
                acc += d.theta[0] + d.theta_dot[1] + d.theta_ddot[0];
            }
        });
        assert!(acc.is_finite());
        assert_eq!(n, 0, "{traj:?} allocated");
    }
    fn send_sync<T: Send + Sync + 'static>() {}
    send_sync::<AnyTrajectory>();
    // The counter works.
    assert!(allocations_in(|| drop(std::hint::black_box(vec![1u8; 16]))) > 0);
}

#[test]
fn every_trajectory_is_finite_everywhere() {
    let traj = CatchingTask::paper();
    for k in -100..=900 {
        let t = k as f64 * 0.01;
        assert!(traj.sample(t).is_finite(), "t = {t}");
    }
}
