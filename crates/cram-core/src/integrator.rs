//! Fixed-step classical Runge–Kutta (RK4) with the input held constant over the step
//! (zero-order hold), as a real-time control loop applies a torque.

/// A state that RK4 can combine: `Copy`, with `self + a·other`.
pub trait StateSpace: Copy {
    /// `self + a · other`.
    fn add_scaled(&self, a: f64, other: &Self) -> Self;
}

/// Continuous-time dynamics `ẋ = f(x, u)`.
pub trait Dynamics {
    /// State vector.
    type State: StateSpace;
    /// Input held constant over a step.
    type Input;
    /// `f(x, u)`.
    fn derivative(&self, state: &Self::State, input: &Self::Input) -> Self::State;

    /// One classical RK4 step of length `h`, in place: [`rk4_step`], unless the system has a
    /// faster formulation of it (agreeing to rounding, not bitwise).
    #[inline]
    fn rk4(&self, state: &mut Self::State, input: &Self::Input, h: f64)
    where
        Self: Sized,
    {
        rk4_step(self, state, input, h);
    }
}

/// One classical RK4 step of length `h`, in place. Allocates nothing.
#[inline]
pub fn rk4_step<D: Dynamics>(system: &D, state: &mut D::State, input: &D::Input, h: f64) {
    let x = *state;
    let k1 = system.derivative(&x, input);
    let k2 = system.derivative(&x.add_scaled(0.5 * h, &k1), input);
    let k3 = system.derivative(&x.add_scaled(0.5 * h, &k2), input);
    let k4 = system.derivative(&x.add_scaled(h, &k3), input);
    let sixth = h / 6.0;
    *state = x.add_scaled(sixth, &k1).add_scaled(2.0 * sixth, &k2).add_scaled(2.0 * sixth, &k3).add_scaled(sixth, &k4);
}

/// Advance `state` over one control period `h` in `substeps` equal RK4 steps ([`Dynamics::rk4`]),
/// the input held.
#[inline]
pub fn rk4_hold<D: Dynamics>(system: &D, state: &mut D::State, input: &D::Input, h: f64, substeps: usize) {
    let n = substeps.max(1);
    let dt = h / n as f64;
    for _ in 0..n {
        system.rk4(state, input, dt);
    }
}
