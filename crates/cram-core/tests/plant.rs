//! The plant of `docs/model.md`: energy conservation, modes, RK4 order, mass matrix, determinism.

use cram_core::integrator::{rk4_step, Dynamics};
use cram_core::plant::{ElasticArm, ElasticArmConfig, ElasticState, LinkConfig, PlantError, RigidArm, RigidState};
use nalgebra::{Matrix2, Vector2};

/// The paper's links under gravity `g` along −y.
fn links_with_gravity(g: f64) -> LinkConfig<2> {
    LinkConfig { gravity: g, ..Default::default() }
}

fn undamped() -> ElasticArm<2> {
    ElasticArm::new(ElasticArmConfig { damping: Vector2::zeros(), ..Default::default() }).unwrap()
}

fn excited() -> ElasticState<2> {
    ElasticState {
        theta: Vector2::new(-0.9, 1.8),
        theta_dot: Vector2::new(0.3, -0.5),
        phi: Vector2::new(-0.8, 1.7),
        phi_dot: Vector2::new(-0.2, 0.4),
    }
}

#[test]
fn energy_is_conserved_without_damping_or_torque() {
    let arm = undamped();
    let mut x = excited();
    let e0 = arm.energy(&x);
    let mut worst: f64 = 0.0;
    for _ in 0..100_000 {
        arm.step(&mut x, &Vector2::zeros(), 1e-3);
        worst = worst.max(((arm.energy(&x) - e0) / e0).abs());
    }
    // An exact model and RK4 give about 2e-11; a wrong Coriolis term gives far more.
    assert!(worst < 1e-9, "relative energy drift {worst:e}");
}

#[test]
fn energy_is_conserved_with_gravity() {
    let arm = ElasticArm::new(ElasticArmConfig {
        damping: Vector2::zeros(),
        links: links_with_gravity(9.81),
        ..Default::default()
    })
    .unwrap();
    let mut x = excited();
    let e0 = arm.energy(&x);
    for _ in 0..20_000 {
        arm.step(&mut x, &Vector2::zeros(), 1e-3);
    }
    let drift = ((arm.energy(&x) - e0) / e0.abs()).abs();
    assert!(drift < 1e-8, "relative energy drift with gravity {drift:e}");
}

#[test]
fn damping_dissipates_energy() {
    let arm = ElasticArm::paper();
    let mut x = excited();
    let e0 = arm.energy(&x);
    for _ in 0..10_000 {
        arm.step(&mut x, &Vector2::zeros(), 1e-3);
    }
    assert!(arm.energy(&x) < e0);
}

#[test]
fn rigid_arm_conserves_energy() {
    let arm = RigidArm::paper();
    let mut x = RigidState { theta: Vector2::new(0.3, 1.0), theta_dot: Vector2::new(1.0, -2.0) };
    let e0 = arm.energy(&x);
    for _ in 0..20_000 {
        arm.step(&mut x, &Vector2::zeros(), 1e-3);
    }
    assert!(((arm.energy(&x) - e0) / e0).abs() < 1e-9);
}

#[test]
fn paper_modes_at_zero() {
    let modes = ElasticArm::paper().modes(&Vector2::zeros()).unwrap();
    assert_eq!(modes.len(), 2, "{modes:?}");
    for (m, f) in modes.iter().zip([0.8106, 1.0082]) {
        assert!((m.frequency_hz / f - 1.0).abs() < 0.005, "{modes:?}");
        assert!((m.damping_ratio / 0.0015 - 1.0).abs() < 0.02, "{modes:?}");
    }
}

#[test]
fn mass_matrix_matches_spec_and_is_spd() {
    let arm = ElasticArm::paper();
    let m0 = arm.chain().mass_matrix(&Vector2::zeros());
    let expect = Matrix2::new(8.0 + 2.0 / 3.0, 2.0 + 5.0 / 6.0, 2.0 + 5.0 / 6.0, 4.0 / 3.0);
    assert!((m0 - expect).amax() < 1e-12, "{m0}");
    let mut seed = 12345u64;
    for _ in 0..1000 {
        let mut r = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 20.0
        };
        let th = Vector2::new(r(), r());
        let m = arm.chain().mass_matrix(&th);
        assert!((m - m.transpose()).amax() < 1e-12);
        assert!(m.cholesky().is_some(), "not positive definite at {th}");
    }
}

#[test]
fn mass_matrix_dot_is_the_time_derivative() {
    let arm = ElasticArm::paper();
    let th = Vector2::new(0.4, 1.1);
    let thd = Vector2::new(-0.7, 0.9);
    let dt = 1e-6;
    let numeric = (arm.chain().mass_matrix(&(th + thd * dt)) - arm.chain().mass_matrix(&(th - thd * dt))) / (2.0 * dt);
    assert!((numeric - arm.chain().mass_matrix_dot(&th, &thd)).amax() < 1e-8);
}

#[test]
fn jacobian_is_derivative_of_tip() {
    let arm = ElasticArm::paper();
    let th = Vector2::new(-0.9273, 1.8546);
    assert!((arm.chain().tip(&th).xy() - Vector2::new(1.2, 0.0)).amax() < 1e-4);
    let jac = arm.chain().jacobian(&th);
    for j in 0..2 {
        let mut dth = Vector2::zeros();
        dth[j] = 1e-6;
        let col = (arm.chain().tip(&(th + dth)) - arm.chain().tip(&(th - dth))) / 2e-6;
        assert!((col - jac.column(j)).amax() < 1e-8);
    }
}

#[test]
fn rk4_is_fourth_order() {
    let arm = ElasticArm::paper();
    let u = Vector2::new(0.5, -0.2);
    let run = |h: f64| {
        let mut x = excited();
        let steps = (2.0 / h).round() as usize;
        for _ in 0..steps {
            arm.step(&mut x, &u, h);
        }
        x
    };
    let reference = run(1e-4);
    let err = |h| {
        let x = run(h);
        let mut d = [0.0; 8];
        let mut r = [0.0; 8];
        x.write_flat(&mut d).unwrap();
        reference.write_flat(&mut r).unwrap();
        d.iter().zip(r).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
    };
    let (e1, e2) = (err(0.04), err(0.02));
    let ratio = e1 / e2;
    assert!((13.0..19.0).contains(&ratio), "error ratio {ratio} ({e1:e} / {e2:e})");
}

/// Assert that the arm's step stays close to the generic `rk4_step` over 200 steps from `x`, each
/// component relative to `max(|generic|, 1)`: one step from the same state (along the generic
/// trajectory) within 1e-14, and the two trajectories within `drift`.
fn assert_agrees_with_generic<D: Dynamics, const W: usize>(
    arm: &D,
    step: impl Fn(&mut D::State),
    flat: impl Fn(&D::State) -> [f64; W],
    x: D::State,
    (h, drift): (f64, f64),
    u: &D::Input,
) {
    let dev = |a: &D::State, b: &D::State| {
        flat(a).iter().zip(flat(b)).map(|(a, b)| (a - b).abs() / b.abs().max(1.0)).fold(0.0, f64::max)
    };
    let (mut generic, mut fast) = (x, x);
    let (mut local, mut trajectory): (f64, f64) = (0.0, 0.0);
    for _ in 0..200 {
        let mut one = generic;
        step(&mut one);
        step(&mut fast);
        rk4_step(arm, &mut generic, u, h);
        assert!(flat(&generic).iter().all(|v| v.is_finite()), "the generic step diverged");
        local = local.max(dev(&one, &generic));
        trajectory = trajectory.max(dev(&fast, &generic));
    }
    assert!(local < 1e-14, "h {h}, from {:?}: one step off by {local:e}", flat(&x));
    assert!(trajectory < drift, "h {h}, from {:?}: trajectory off by {trajectory:e}", flat(&x));
}

/// Link rates from slow to fast enough (h·θ̇2 > 0.125) that some stages leave the angle-addition
/// series for `sin_cos`, and step lengths from a substep to ten control periods; with how far the
/// trajectories may drift apart in 200 steps (at 150 rad/s, or over 2 s, the dynamics amplify the
/// ulp-level differences of each step to ~1e-13, as they would any reordering of the arithmetic).
const RATES: [((f64, f64), f64, f64); 6] = [
    ((0.3, -0.5), 1e-3, 1e-14),
    ((3.0, -8.0), 1e-3, 1e-14),
    ((-20.0, 40.0), 1e-3, 1e-14),
    ((5.0, 150.0), 1e-3, 1e-11),
    ((1.0, 9.0), 1e-2, 1e-11),
    ((-2.0, 4.0), 2.5e-4, 1e-14),
];

#[test]
fn step_agrees_with_the_generic_rk4() {
    // The two-link step is RK4 written out (one sin_cos per step, the later stages by angle
    // addition): `rk4_step` to rounding, not bitwise. A wrong term is off by far more than 1e-14.
    let arm = ElasticArm::paper();
    let u = Vector2::new(0.1, 0.2);
    for ((w1, w2), h, drift) in RATES {
        let x =
            ElasticState { theta_dot: Vector2::new(w1, w2), phi_dot: Vector2::new(-0.8 * w1, 0.9 * w2), ..excited() };
        let flat = |x: &ElasticState<2>| {
            let mut v = [0.0; 8];
            x.write_flat(&mut v).unwrap();
            v
        };
        assert_agrees_with_generic(&arm, |x| arm.step(x, &u, h), flat, x, (h, drift), &u);
    }
}

#[test]
fn rigid_step_agrees_with_the_generic_rk4() {
    let arm = RigidArm::paper();
    let u = Vector2::new(0.3, -0.2);
    for ((w1, w2), h, drift) in RATES {
        let x = RigidState { theta: Vector2::new(0.3, 1.0), theta_dot: Vector2::new(w1, w2) };
        let flat = |x: &RigidState<2>| {
            let mut v = [0.0; 4];
            x.write_flat(&mut v).unwrap();
            v
        };
        assert_agrees_with_generic(&arm, |x| arm.step(x, &u, h), flat, x, (h, drift), &u);
    }
}

#[test]
fn step_keeps_non_finite_states_non_finite() {
    let arm = ElasticArm::paper();
    let rigid = RigidArm::paper();
    for bad in [f64::NAN, f64::INFINITY, 1e300] {
        for i in 0..8 {
            let mut v = excited().to_vec();
            v[i] = bad;
            let mut x = ElasticState::from_flat(&v).unwrap();
            let mut y = x;
            arm.step(&mut x, &Vector2::zeros(), 1e-3);
            rk4_step(&arm, &mut y, &Vector2::zeros(), 1e-3);
            assert_eq!(x.is_finite(), y.is_finite(), "component {i} = {bad}: {x:?} vs {y:?}");
            if !bad.is_finite() {
                assert!(!x.is_finite(), "component {i} = {bad}: {x:?}");
            }
            if i < 4 {
                let mut r = RigidState::from_flat(&v[..4]).unwrap();
                let mut s = r;
                rigid.step(&mut r, &Vector2::zeros(), 1e-3);
                rk4_step(&rigid, &mut s, &Vector2::zeros(), 1e-3);
                assert_eq!(r.is_finite(), s.is_finite(), "rigid component {i} = {bad}: {r:?} vs {s:?}");
            }
        }
    }
}

#[test]
fn step_without_the_closed_form_is_the_generic_rk4() {
    // With gravity the arm takes the generic path, bitwise.
    let arm = ElasticArm::new(ElasticArmConfig { links: links_with_gravity(9.81), ..Default::default() }).unwrap();
    let u = Vector2::new(0.1, 0.2);
    let (mut a, mut b) = (excited(), excited());
    for _ in 0..100 {
        arm.step(&mut a, &u, 1e-3);
        rk4_step(&arm, &mut b, &u, 1e-3);
    }
    assert_eq!(a, b);
}

#[test]
fn derivative_satisfies_equations_of_motion() {
    let arm = ElasticArm::paper();
    let x = excited();
    let u = Vector2::new(0.3, -0.1);
    let dx = arm.derivative(&x, &u);
    let (m, f) = arm.chain().mass_and_bias(&x.theta, &x.theta_dot);
    let k = arm.params().stiffness;
    let d = arm.params().damping;
    let spring = (x.theta - x.phi).component_mul(&k) + (x.theta_dot - x.phi_dot).component_mul(&d);
    assert!((m * dx.theta_dot + f + spring).amax() < 1e-12);
    let j = arm.params().motor_inertias;
    assert!((dx.phi_dot.component_mul(&j) - spring - u).amax() < 1e-12);
}

#[test]
fn invalid_parameters_are_named() {
    let bad = ElasticArmConfig { stiffness: Vector2::new(10.0, -1.0), ..Default::default() };
    let err = ElasticArm::new(bad).unwrap_err();
    assert!(matches!(err, PlantError::Parameter(_)));
    assert!(err.to_string().contains("stiffness"), "{err}");
    let nan = ElasticArmConfig {
        links: LinkConfig { lengths: Vector2::new(f64::NAN, 1.0), ..Default::default() },
        ..Default::default()
    };
    assert!(ElasticArm::new(nan).unwrap_err().to_string().contains("lengths"));
}

#[test]
fn flat_state_round_trips() {
    let x = excited();
    let v = x.to_vec();
    assert_eq!(v.len(), 8);
    assert_eq!(v[2], x.theta_dot[0]);
    assert_eq!(ElasticState::<2>::from_flat(&v).unwrap(), x);
    assert!(ElasticState::<2>::from_flat(&v[..7]).is_err());
}

#[test]
fn three_link_chain_conserves_energy() {
    use cram_core::plant::ElasticArmConfig;
    use nalgebra::Vector3;
    let p = ElasticArmConfig::<3> {
        links: LinkConfig {
            link_masses: Vector3::new(1.0, 0.8, 0.5),
            tip_masses: Vector3::new(0.5, 0.3, 0.2),
            lengths: Vector3::new(0.7, 0.6, 0.4),
            gravity: 0.0,
        },
        motor_inertias: Vector3::new(0.3, 0.2, 0.1),
        stiffness: Vector3::new(20.0, 10.0, 5.0),
        damping: Vector3::zeros(),
        spatial: None,
    };
    let arm = ElasticArm::new(p).unwrap();
    let mut x = ElasticState {
        theta: Vector3::new(0.1, 0.5, -0.4),
        theta_dot: Vector3::new(0.5, -0.3, 0.8),
        phi: Vector3::new(0.0, 0.6, -0.3),
        phi_dot: Vector3::zeros(),
    };
    let e0 = arm.energy(&x);
    for _ in 0..20_000 {
        arm.step(&mut x, &Vector3::zeros(), 1e-3);
    }
    assert!(((arm.energy(&x) - e0) / e0).abs() < 1e-9);
    assert_eq!(arm.modes(&Vector3::zeros()).unwrap().len(), 3);
}

#[test]
fn two_link_closed_form_matches_the_general_chain() {
    // The N = 2 fast path (no gravity) against the general path (gravity on, then removed).
    let flat = ElasticArm::paper();
    let g = 9.81;
    let heavy = ElasticArm::new(ElasticArmConfig { links: links_with_gravity(g), ..Default::default() }).unwrap();
    for (th, thd) in [((0.3, 1.2), (0.5, -0.7)), ((-2.0, -0.4), (1.5, 2.5)), ((0.0, 0.0), (0.0, 0.0))] {
        let (th, thd) = (Vector2::new(th.0, th.1), Vector2::new(thd.0, thd.1));
        let (m1, f1) = flat.chain().mass_and_bias(&th, &thd);
        let (m2, f2) = heavy.chain().mass_and_bias(&th, &thd);
        let f2 = f2 - heavy.chain().gravity_torque(&th);
        assert!((m1 - m2).amax() < 1e-13, "{m1} {m2}");
        assert!((f1 - f2).amax() < 1e-12, "{f1} {f2}");
        assert!((m1 - flat.chain().mass_matrix(&th)).amax() < 1e-13);
    }
}

#[test]
fn tip_and_velocity_equal_tip_and_jacobian_bitwise() {
    let chain = *ElasticArm::paper().chain();
    for k in 0..2000 {
        let t = k as f64 * 0.0137;
        let theta = Vector2::new(3.0 * t.sin() - 0.4, 2.5 * (1.3 * t).cos() + 1e-3 * t);
        let theta_dot = Vector2::new(2.0 * t.cos(), -0.7 * (0.4 * t).sin());
        let (tip, v) = chain.tip_and_velocity(&theta, &theta_dot);
        let (tip0, v0) = (chain.tip(&theta), chain.jacobian(&theta) * theta_dot);
        // x and y bitwise; z of a planar chain is zero (its sign is not meaningful).
        for (a, b) in tip.xy().iter().chain(v.xy().iter()).zip(tip0.xy().iter().chain(v0.xy().iter())) {
            assert_eq!(a.to_bits(), b.to_bits(), "theta {theta:?}");
        }
        assert!(tip.z == 0.0 && v.z == 0.0 && tip0.z == 0.0 && v0.z == 0.0);
    }
}
