//! `RigidArm`: the rigid arm of 1 to 7 links.

use super::*;

/// The planar arm with rigid joints (the paper's Section 2), of 1 to 7 links (two by default).
///
/// State `(θ, θ̇)`: N joint angles, then N rates, rad and rad/s; the equations are
/// `(M(θ) + J) θ̈ + f(θ, θ̇) = u`. Every parameter defaults to the paper's arm (extra links
/// copy link 2); each is one number per link, and the number of links is the length of the
/// arrays given (or `joints`).
///
/// Args:
///     link_masses: Rod masses, kg.
///     tip_masses: Point masses at each link's end, kg.
///     lengths: Link lengths, m.
///     motor_inertias: Motor inertias after the gear, kg·m² (they add to `M`).
///     gravity: Gravity along −y, m/s².
///     kind: `"rigid"` or absent, so that `RigidArm(**arm.params())` works.
///     joints: The number of links, 1 to 7, when no array gives it.
///
/// Raises:
///     ConfigError: A parameter out of range, naming it; more than 7 joints.
///     ValueError: Arrays of different lengths, naming the field and the joint count.
#[pyclass(name = "RigidArm", module = "cram._cram", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyRigidArm {
    pub inner: RigidArms,
}

fn rigid_n<const N: usize>(args: [Option<&Bound<'_, PyAny>>; 4], gravity: f64) -> PyResult<RigidArms>
where
    RigidArms: From<RigidArm<N>>,
{
    let d = RigidArmConfig::<N>::default();
    let [link_masses, tip_masses, lengths, motor_inertias] = args;
    let params = RigidArmConfig {
        links: links_n([link_masses, tip_masses, lengths], gravity)?,
        motor_inertias: param("motor_inertias", motor_inertias, d.motor_inertias)?,
        spatial: None,
    };
    Ok(RigidArm::new(params).or_py()?.into())
}

arm_methods!(PyRigidArm, RigidArms, {
    #[new]
    #[pyo3(signature = (link_masses=None, tip_masses=None, lengths=None, motor_inertias=None, gravity=0.0, kind=None, joints=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        link_masses: Option<&Bound<'_, PyAny>>,
        tip_masses: Option<&Bound<'_, PyAny>>,
        lengths: Option<&Bound<'_, PyAny>>,
        motor_inertias: Option<&Bound<'_, PyAny>>,
        gravity: f64,
        kind: Option<&str>,
        joints: Option<usize>,
    ) -> PyResult<Self> {
        check_kind_arg(kind, "rigid")?;
        let args = [link_masses, tip_masses, lengths, motor_inertias];
        let names = ["link_masses", "tip_masses", "lengths", "motor_inertias"];
        let given: Vec<_> = names.iter().copied().zip(args).collect();
        let n = joints_of_args(joints, &given)?;
        let inner = with_joints!(n, N => rigid_n::<N>(args, gravity))?;
        Ok(Self { inner })
    }

    /// The paper's arm (Table I) with stiff joints; the motor inertias add to `M`.
    ///
    /// Returns:
    ///     The arm.
    #[staticmethod]
    fn paper() -> Self {
        Self { inner: RigidArm::paper().into() }
    }

    /// The arm of a parameter dict.
    ///
    /// Args:
    ///     params: A dict as `params()` returns it (its `kind`, if there, must be `"rigid"`);
    ///         the number of joints is the length of its per-joint arrays (2 if none is given).
    ///
    /// Returns:
    ///     The arm.
    ///
    /// Raises:
    ///     ConfigError: An unknown or invalid field, naming it; per-joint arrays of different
    ///         lengths, or more than 7 joints.
    #[staticmethod]
    fn from_params(params: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(Self { inner: rigid_from_dict(params)? })
    }
});
