//! `arm_methods!`: the Python methods `ElasticArm` and `RigidArm` share, each body one
//! generic call dispatched once on the arm's size.

macro_rules! arm_methods {
    ($ty:ident, $sized:ident, { $($extra:tt)* }) => {
        #[pymethods]
        impl $ty {
            $($extra)*

            /// The state derivative `ẋ = f(x, u)` of the arm's equations of motion.
            ///
            /// Args:
            ///     state: The arm's state: 8 numbers `(θ1, θ2, θ̇1, θ̇2, φ1, φ2, φ̇1, φ̇2)` for the elastic
            ///         arm, 4 numbers `(θ1, θ2, θ̇1, θ̇2)` for the rigid arm (rad, rad/s).
            ///     torque: The motor torques `(u1, u2)`, N·m.
            ///
            /// Returns:
            ///     The derivative, of the state's shape.
            ///
            /// Raises:
            ///     ValueError: A wrong shape or a non-finite number, naming the argument; a result that
            ///         is not finite.
            fn derivative<'py>(
                &self,
                py: Python<'py>,
                state: &Bound<'py, PyAny>,
                torque: &Bound<'py, PyAny>,
            ) -> PyResult<Bound<'py, PyArray1<f64>>> {
                each_size!(&self.inner, $sized, arm => derivative_n(py, arm, state, torque))
            }

            /// One step of the arm's RK4 integrator with the torque held over it (zero-order hold).
            ///
            /// Args:
            ///     state: The arm's state (8 numbers elastic, 4 rigid; links first, then motors).
            ///     torque: The motor torques `(u1, u2)`, N·m, held for the whole step.
            ///     h: The step length, s (> 0): the control period in a control loop.
            ///     substeps: RK4 steps within `h` (1 to 65536), for a stiff plant at a long period.
            ///
            /// Returns:
            ///     The state after `h`, of the state's shape.
            ///
            /// Raises:
            ///     ValueError: A wrong shape or a non-finite number, naming the argument; a result that
            ///         overflowed.
            ///     ConfigError: `substeps` out of range.
            #[pyo3(signature = (state, torque, h, substeps = 1))]
            fn step<'py>(
                &self,
                py: Python<'py>,
                state: &Bound<'py, PyAny>,
                torque: &Bound<'py, PyAny>,
                h: f64,
                substeps: i128,
            ) -> PyResult<Bound<'py, PyArray1<f64>>> {
                each_size!(&self.inner, $sized, arm => step_n(py, arm, state, torque, h, substeps))
            }

            /// Simulate from `state0` under a sequence of torques, each held for `h`.
            ///
            /// The whole run is in Rust with the GIL released; equal, bit for bit, to repeated `step`.
            ///
            /// Args:
            ///     state0: The starting state (8 numbers elastic, 4 rigid).
            ///     torques: The torques, shape (T, 2), N·m: row k is held over step k.
            ///     h: The step length, s (> 0).
            ///     substeps: RK4 steps within each `h` (1 to 65536).
            ///
            /// Returns:
            ///     The states, shape (T + 1, 8) or (T + 1, 4): `state0` first.
            ///
            /// Raises:
            ///     ValueError: A wrong shape or a non-finite number, naming the argument; a result that
            ///         overflowed.
            ///     ConfigError: `substeps` out of range.
            #[pyo3(signature = (state0, torques, h, substeps = 1))]
            fn simulate<'py>(
                &self,
                py: Python<'py>,
                state0: &Bound<'py, PyAny>,
                torques: &Bound<'py, PyAny>,
                h: f64,
                substeps: i128,
            ) -> PyResult<Bound<'py, PyArray2<f64>>> {
                each_size!(&self.inner, $sized, arm => simulate_n(py, arm, state0, torques, h, substeps, ["state0", "h"]))
            }

            /// The links' mass matrix `M(θ)`.
            ///
            /// Args:
            ///     theta: The joint angles `(θ1, θ2)`, rad (θ2 relative to link 1).
            ///
            /// Returns:
            ///     `M(θ)`, shape (2, 2), kg·m².
            ///
            /// Raises:
            ///     ValueError: A wrong shape or a non-finite number.
            fn mass_matrix<'py>(&self, py: Python<'py>, theta: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
                each_size!(&self.inner, $sized, arm => mass_matrix_n(py, arm, theta))
            }

            /// The tip position of the arm at joint angles `theta`.
            ///
            /// Args:
            ///     theta: The joint angles `(θ1, θ2)`, rad.
            ///
            /// Returns:
            ///     The tip `(x, y)`, m, in the base frame.
            ///
            /// Raises:
            ///     ValueError: A wrong shape or a non-finite number.
            fn tip<'py>(&self, py: Python<'py>, theta: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
                each_size!(&self.inner, $sized, arm => tip_n(py, arm, theta))
            }

            /// The tip Jacobian `∂(x, y)/∂θ` at joint angles `theta`.
            ///
            /// Args:
            ///     theta: The joint angles `(θ1, θ2)`, rad.
            ///
            /// Returns:
            ///     The Jacobian, shape (2, 2), m/rad: the tip velocity is `J @ θ̇`.
            ///
            /// Raises:
            ///     ValueError: A wrong shape or a non-finite number.
            fn jacobian<'py>(&self, py: Python<'py>, theta: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
                each_size!(&self.inner, $sized, arm => jacobian_n(py, arm, theta))
            }

            /// The arm's total energy in `state`: kinetic, spring (elastic arm) and gravity.
            ///
            /// Args:
            ///     state: The arm's state (8 numbers elastic, 4 rigid).
            ///
            /// Returns:
            ///     The energy, J.
            ///
            /// Raises:
            ///     ValueError: A wrong shape or a non-finite number.
            fn energy(&self, state: &Bound<'_, PyAny>) -> PyResult<f64> {
                each_size!(&self.inner, $sized, arm => energy_n(arm, state))
            }

            /// The arm's parameters, the `[arm]` section of an experiment config.
            ///
            /// Returns:
            ///     A dict with `kind` and every parameter; `ElasticArm(**arm.params())` (or `RigidArm`)
            ///     rebuilds the arm, and so does `from_params`.
            fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
                each_size!(&self.inner, $sized, arm => params_n(py, arm))
            }

            /// The number of joints.
            #[getter]
            fn joints(&self) -> usize {
                self.inner.joints()
            }

            fn __repr__(&self) -> String {
                each_size!(&self.inner, $sized, arm => repr_n(stringify!($ty).trim_start_matches("Py"), arm))
            }
        }
    };
}
