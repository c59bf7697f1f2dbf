//! `ElasticArm`: the elastic-joint arm of 1 to 7 links.

use super::*;

/// The planar elastic-joint arm of 1 to 7 links (two by default): Spong's model, each joint a
/// spring between motor and link.
///
/// State `(θ, θ̇, φ, φ̇)`: N link angles and N rates, then N motor angles (after the gear) and
/// N rates, rad and rad/s. Every parameter defaults to the paper's arm (Table I; extra links
/// copy link 2); each is one number per link, and the number of links is the length of the
/// arrays given (or `joints`).
///
/// Args:
///     link_masses: Rod masses, kg.
///     tip_masses: Point masses at each link's end, kg.
///     lengths: Link lengths, m.
///     motor_inertias: Motor inertias after the gear, kg·m².
///     stiffness: Joint stiffnesses, N·m/rad.
///     damping: Joint damping, N·m·s/rad.
///     gravity: Gravity along −y, m/s² (0: the horizontal plane, as in the paper).
///     kind: `"elastic"` or absent, so that `ElasticArm(**arm.params())` works.
///     joints: The number of links, 1 to 7, when no array gives it.
///
/// Raises:
///     ConfigError: A parameter out of range (a mass or length ≤ 0, …), naming it; more than 7
///         joints.
///     ValueError: Arrays of different lengths, naming the field and the joint count.
#[pyclass(name = "ElasticArm", module = "cram._cram", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyElasticArm {
    pub inner: ElasticArms,
}

fn elastic_n<const N: usize>(args: [Option<&Bound<'_, PyAny>>; 6], gravity: f64) -> PyResult<ElasticArms>
where
    ElasticArms: From<ElasticArm<N>>,
{
    let d = ElasticArmConfig::<N>::default();
    let [link_masses, tip_masses, lengths, motor_inertias, stiffness, damping] = args;
    let params = ElasticArmConfig {
        links: links_n([link_masses, tip_masses, lengths], gravity)?,
        motor_inertias: param("motor_inertias", motor_inertias, d.motor_inertias)?,
        stiffness: param("stiffness", stiffness, d.stiffness)?,
        damping: param("damping", damping, d.damping)?,
        spatial: None,
    };
    Ok(ElasticArm::new(params).or_py()?.into())
}

fn modes_n<'py, const N: usize>(
    py: Python<'py>,
    arm: &ElasticArm<N>,
    theta: &Bound<'py, PyAny>,
) -> ArrayPair<'py, f64, f64> {
    let modes = arm.modes(&joint_vector::<N>("theta", theta)?).or_py()?;
    let f: Vec<f64> = modes.iter().map(|m| m.frequency_hz).collect();
    let z: Vec<f64> = modes.iter().map(|m| m.damping_ratio).collect();
    Ok((array1(py, &f), array1(py, &z)))
}

arm_methods!(PyElasticArm, ElasticArms, {
    #[new]
    #[pyo3(signature = (link_masses=None, tip_masses=None, lengths=None, motor_inertias=None, stiffness=None, damping=None, gravity=0.0, kind=None, joints=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        link_masses: Option<&Bound<'_, PyAny>>,
        tip_masses: Option<&Bound<'_, PyAny>>,
        lengths: Option<&Bound<'_, PyAny>>,
        motor_inertias: Option<&Bound<'_, PyAny>>,
        stiffness: Option<&Bound<'_, PyAny>>,
        damping: Option<&Bound<'_, PyAny>>,
        gravity: f64,
        kind: Option<&str>,
        joints: Option<usize>,
    ) -> PyResult<Self> {
        check_kind_arg(kind, "elastic")?;
        let args = [link_masses, tip_masses, lengths, motor_inertias, stiffness, damping];
        let names = ["link_masses", "tip_masses", "lengths", "motor_inertias", "stiffness", "damping"];
        let given: Vec<_> = names.iter().copied().zip(args).collect();
        let n = joints_of_args(joints, &given)?;
        let inner = with_joints!(n, N => elastic_n::<N>(args, gravity))?;
        Ok(Self { inner })
    }

    /// The paper's arm (Table I), with the joint damping that gives both elastic modes a damping
    /// ratio of 0.0015.
    ///
    /// Returns:
    ///     The arm.
    #[staticmethod]
    fn paper() -> Self {
        Self { inner: ElasticArm::paper().into() }
    }

    /// The arm of a parameter dict.
    ///
    /// Args:
    ///     params: A dict as `params()` returns it (its `kind`, if there, must be `"elastic"`);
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
        Ok(Self { inner: elastic_from_dict(params)? })
    }

    /// The elastic modes of the arm linearised about rest at `theta`.
    ///
    /// Args:
    ///     theta: The joint angles, one per joint, rad, at rest.
    ///
    /// Returns:
    ///     `(frequencies, damping_ratios)`: two arrays, Hz and dimensionless, one entry per elastic
    ///     mode (rigid-body modes left out).
    ///
    /// Raises:
    ///     ValueError: A wrong shape or a non-finite number.
    ///     ConfigError: A configuration where the linearisation is not finite.
    fn modes<'py>(&self, py: Python<'py>, theta: &Bound<'py, PyAny>) -> ArrayPair<'py, f64, f64> {
        each_size!(&self.inner, ElasticArms, arm => modes_n(py, arm, theta))
    }
});
