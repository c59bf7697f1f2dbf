//! A serial chain from a URDF file (parsed by the `urdf-rs` crate): the revolute and
//! continuous joints from a base link to a tip link become the chain's joints; the links in
//! between that fixed joints attach are merged into the moving link before them, with their
//! inertias; links hanging off the chain (a gripper's fingers, tool frames) are merged into the
//! chain link they hang from, their joints locked at zero; links rigidly attached to the base do
//! not move and are dropped. Any other joint type on the chain is refused, naming the joint.

use std::collections::HashMap;

use nalgebra::{Matrix3, Rotation3, SMatrix, SVector, Vector3};

use super::spatial::{inertia_entries, rpy_matrix};
use super::SpatialChainConfig;

/// Why a URDF could not be turned into a serial chain.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UrdfError {
    /// The file could not be read or parsed.
    #[error("cannot parse the URDF: {0}")]
    Parse(String),
    /// A link named by the caller is not in the file.
    #[error("the URDF has no link `{0}`")]
    UnknownLink(String),
    /// The base is not unique: no link, or several, are nobody's child.
    #[error("the URDF has {0} root links; name the base link")]
    Roots(usize),
    /// The tip does not descend from the base.
    #[error("link `{tip}` is not below link `{base}`")]
    NoPath {
        /// The base link.
        base: String,
        /// The tip link.
        tip: String,
    },
    /// A joint on the chain is of a type a serial chain of revolute joints cannot hold.
    #[error(
        "joint `{joint}` between base and tip is {kind}; only revolute, continuous and fixed joints are supported"
    )]
    Unsupported {
        /// The joint's name.
        joint: String,
        /// Its type.
        kind: String,
    },
    /// No revolute or continuous joint between base and tip.
    #[error("no revolute or continuous joint between `{base}` and `{tip}`")]
    NoJoints {
        /// The base link.
        base: String,
        /// The tip link.
        tip: String,
    },
    /// The chain has another number of joints than the arm built from it.
    #[error("the chain has {got} joints, expected {expected}")]
    Joints {
        /// Joints asked for.
        expected: usize,
        /// Joints in the chain.
        got: usize,
    },
    /// A number in the file is not finite or out of range.
    #[error("link `{link}`: {what}")]
    Value {
        /// The link (or joint).
        link: String,
        /// What is wrong.
        what: String,
    },
}

/// One moving joint of the chain, with the link it carries (fixed attachments merged).
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfJoint {
    /// The joint's name in the file.
    pub name: String,
    /// Its frame's position in the previous joint's (or the base's) frame, m.
    pub origin_xyz: [f64; 3],
    /// Its frame's roll, pitch, yaw in the previous frame, rad.
    pub origin_rpy: [f64; 3],
    /// The joint axis in its own frame.
    pub axis: [f64; 3],
    /// Mass of the link it carries (merged), kg.
    pub mass: f64,
    /// Centre of mass in the joint frame, m.
    pub com: [f64; 3],
    /// Inertia about the centre of mass in the joint frame, `(ixx, ixy, ixz, iyy, iyz, izz)`.
    pub inertia: [f64; 6],
    /// Effort limit (`<limit effort>`), N·m; infinite where the file gives none.
    pub effort: f64,
    /// Velocity limit (`<limit velocity>`), rad/s; infinite where the file gives none.
    pub velocity: f64,
    /// Position limits `(lower, upper)`, rad; infinite for a continuous joint.
    pub range: (f64, f64),
    /// Viscous damping of `<dynamics damping>`, N·m·s/rad (0 if absent).
    pub damping: f64,
}

/// The serial chain a URDF describes between two links.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfChain {
    /// The robot's name in the file.
    pub robot: String,
    /// The base link.
    pub base: String,
    /// The tip link.
    pub tip: String,
    /// The moving joints from base to tip.
    pub joints: Vec<UrdfJoint>,
    /// The tip link's origin in the last joint's frame, m.
    pub tip_point: [f64; 3],
}

/// A rigid body being merged: mass, centre of mass and inertia about it, in one frame.
#[derive(Debug, Clone, Copy)]
struct Body {
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
}

impl Body {
    const EMPTY: Body = Body {
        mass: 0.0,
        com: Vector3::new(0.0, 0.0, 0.0),
        inertia: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    fn add(&mut self, other: &Body) {
        let total = self.mass + other.mass;
        if total <= 0.0 {
            self.inertia += other.inertia;
            return;
        }
        let com = (self.com * self.mass + other.com * other.mass) / total;
        let shift = |m: f64, d: Vector3<f64>| (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * m;
        self.inertia += other.inertia + shift(self.mass, self.com - com) + shift(other.mass, other.com - com);
        self.mass = total;
        self.com = com;
    }
}

/// A rigid transform: rotation and translation.
#[derive(Debug, Clone, Copy)]
struct Frame {
    rot: Matrix3<f64>,
    pos: Vector3<f64>,
}

impl Frame {
    const IDENTITY: Frame =
        Frame { rot: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), pos: Vector3::new(0.0, 0.0, 0.0) };

    fn of(pose: &urdf_rs::Pose) -> Frame {
        Frame { rot: rpy_matrix(&Vector3::from(pose.rpy.0)), pos: Vector3::from(pose.xyz.0) }
    }

    fn then(&self, next: &Frame) -> Frame {
        Frame { rot: self.rot * next.rot, pos: self.pos + self.rot * next.pos }
    }
}

fn link_body(link: &urdf_rs::Link, frame: &Frame) -> Result<Body, UrdfError> {
    let i = &link.inertial;
    let m = i.mass.value;
    let t = &i.inertia;
    let values = [m, t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz];
    if values.iter().any(|v| !v.is_finite()) || m < 0.0 {
        return Err(UrdfError::Value {
            link: link.name.clone(),
            what: format!("non-finite or negative inertial values {values:?}"),
        });
    }
    let local = Frame::of(&i.origin);
    let at = frame.then(&local);
    let tensor = Matrix3::new(t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz);
    Ok(Body { mass: m, com: at.pos, inertia: at.rot * tensor * at.rot.transpose() })
}

/// Roll, pitch, yaw of a rotation (the inverse of [`rpy_matrix`]).
fn rpy_of(rot: &Matrix3<f64>) -> [f64; 3] {
    let (r, p, y) = Rotation3::from_matrix_unchecked(*rot).euler_angles();
    [r, p, y]
}

impl UrdfChain {
    /// Parse URDF text and take the chain from `base` (default: the root link) to `tip`
    /// (default: follow the chain from the base while exactly one child joint of a link is
    /// revolute or continuous or leads to one, then on through a single line of fixed links).
    pub fn from_str(text: &str, base: Option<&str>, tip: Option<&str>) -> Result<Self, UrdfError> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| UrdfError::Parse(e.to_string()))?;
        Self::from_robot(&robot, base, tip)
    }

    /// [`from_str`](Self::from_str) on a file.
    pub fn from_file(path: &std::path::Path, base: Option<&str>, tip: Option<&str>) -> Result<Self, UrdfError> {
        let text = std::fs::read_to_string(path).map_err(|e| UrdfError::Parse(format!("{}: {e}", path.display())))?;
        Self::from_str(&text, base, tip)
    }

    fn from_robot(robot: &urdf_rs::Robot, base: Option<&str>, tip: Option<&str>) -> Result<Self, UrdfError> {
        let links: HashMap<&str, &urdf_rs::Link> = robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
        let parent_joint: HashMap<&str, &urdf_rs::Joint> =
            robot.joints.iter().map(|j| (j.child.link.as_str(), j)).collect();
        let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
        for j in &robot.joints {
            children.entry(j.parent.link.as_str()).or_default().push(j);
        }
        let known = |name: &str| {
            if links.contains_key(name) {
                Ok(())
            } else {
                Err(UrdfError::UnknownLink(name.to_string()))
            }
        };
        let base = match base {
            Some(b) => {
                known(b)?;
                b.to_string()
            }
            None => {
                let roots: Vec<&str> =
                    robot.links.iter().map(|l| l.name.as_str()).filter(|n| !parent_joint.contains_key(n)).collect();
                if roots.len() != 1 {
                    return Err(UrdfError::Roots(roots.len()));
                }
                roots[0].to_string()
            }
        };
        let tip = match tip {
            Some(t) => {
                known(t)?;
                t.to_string()
            }
            None => {
                // Whether a revolute or continuous joint lies below `link`.
                fn moves(link: &str, children: &HashMap<&str, Vec<&urdf_rs::Joint>>, depth: usize) -> bool {
                    use urdf_rs::JointType as K;
                    depth < 1000
                        && children.get(link).is_some_and(|js| {
                            js.iter().any(|j| {
                                matches!(j.joint_type, K::Revolute | K::Continuous)
                                    || moves(&j.child.link, children, depth + 1)
                            })
                        })
                }
                let mut at = base.as_str();
                loop {
                    let below: Vec<&&urdf_rs::Joint> = children
                        .get(at)
                        .map(|js| {
                            js.iter()
                                .filter(|j| {
                                    matches!(
                                        j.joint_type,
                                        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous
                                    ) || moves(&j.child.link, &children, 0)
                                })
                                .collect()
                        })
                        .unwrap_or_default();
                    match (below.as_slice(), children.get(at).map(Vec::as_slice)) {
                        ([only], _) => at = only.child.link.as_str(),
                        // Past the last moving joint, on through a single line of fixed links.
                        ([], Some([only])) => at = only.child.link.as_str(),
                        _ => break,
                    }
                }
                at.to_string()
            }
        };
        // The joints from the tip up to the base.
        let mut path = Vec::new();
        let mut at = tip.as_str();
        while at != base {
            let Some(j) = parent_joint.get(at) else {
                return Err(UrdfError::NoPath { base: base.clone(), tip: tip.clone() });
            };
            path.push(*j);
            at = j.parent.link.as_str();
        }
        path.reverse();
        let on_path: std::collections::HashSet<&str> = path.iter().map(|j| j.name.as_str()).collect();

        let mut joints: Vec<UrdfJoint> = Vec::new();
        let mut bodies: Vec<Body> = Vec::new();
        // The current link's frame in the frame of the last moving joint (or of the base).
        let mut frame = Frame::IDENTITY;
        let mut link = base.as_str();
        let attach = |link: &str, frame: &Frame, bodies: &mut Vec<Body>| -> Result<(), UrdfError> {
            // The link itself, and everything hanging off it that is not on the chain.
            let mut stack = vec![(link.to_string(), *frame)];
            while let Some((name, f)) = stack.pop() {
                let l = links.get(name.as_str()).ok_or_else(|| UrdfError::UnknownLink(name.clone()))?;
                let body = link_body(l, &f)?;
                if let Some(b) = bodies.last_mut() {
                    b.add(&body);
                }
                for j in children.get(name.as_str()).map(Vec::as_slice).unwrap_or(&[]) {
                    if !on_path.contains(j.name.as_str()) {
                        stack.push((j.child.link.clone(), f.then(&Frame::of(&j.origin))));
                    }
                }
            }
            Ok(())
        };
        attach(link, &frame, &mut bodies)?;
        for j in &path {
            use urdf_rs::JointType as K;
            let step = Frame::of(&j.origin);
            match j.joint_type {
                K::Fixed => frame = frame.then(&step),
                K::Revolute | K::Continuous => {
                    let origin = frame.then(&step);
                    let axis = Vector3::from(j.axis.xyz.0);
                    if axis.norm().partial_cmp(&1e-9) != Some(std::cmp::Ordering::Greater)
                        || !origin.pos.iter().chain(origin.rot.iter()).all(|v| v.is_finite())
                    {
                        return Err(UrdfError::Value {
                            link: j.name.clone(),
                            what: format!("bad axis {axis:?} or origin"),
                        });
                    }
                    let continuous = j.joint_type == K::Continuous;
                    let lim = &j.limit;
                    let finite_or_inf = |v: f64| if v > 0.0 && v.is_finite() { v } else { f64::INFINITY };
                    joints.push(UrdfJoint {
                        name: j.name.clone(),
                        origin_xyz: origin.pos.into(),
                        // The file's own angles where no fixed joint was merged before this
                        // one (no round trip through a matrix, exact near pitch = ±π/2).
                        origin_rpy: if frame.rot == Matrix3::identity() { j.origin.rpy.0 } else { rpy_of(&origin.rot) },
                        axis: axis.normalize().into(),
                        mass: 0.0,
                        com: [0.0; 3],
                        inertia: [0.0; 6],
                        effort: finite_or_inf(lim.effort),
                        velocity: finite_or_inf(lim.velocity),
                        range: if continuous || lim.lower.partial_cmp(&lim.upper) != Some(std::cmp::Ordering::Less) {
                            (f64::NEG_INFINITY, f64::INFINITY)
                        } else {
                            (lim.lower, lim.upper)
                        },
                        damping: j.dynamics.as_ref().map_or(0.0, |d| d.damping),
                    });
                    bodies.push(Body::EMPTY);
                    frame = Frame::IDENTITY;
                }
                ref other => {
                    return Err(UrdfError::Unsupported {
                        joint: j.name.clone(),
                        kind: format!("{other:?}").to_lowercase(),
                    })
                }
            }
            link = j.child.link.as_str();
            attach(link, &frame, &mut bodies)?;
        }
        if joints.is_empty() {
            return Err(UrdfError::NoJoints { base, tip });
        }
        for (j, b) in joints.iter_mut().zip(&bodies) {
            j.mass = b.mass;
            j.com = b.com.into();
            j.inertia = inertia_entries(&b.inertia).into();
        }
        Ok(Self { robot: robot.name.clone(), base, tip, joints, tip_point: frame.pos.into() })
    }

    /// The chain as the rigid-body description of an `N`-joint arm, with `gravity` in the base
    /// frame.
    pub fn config<const N: usize>(&self, gravity: Vector3<f64>) -> Result<SpatialChainConfig<N>, UrdfError> {
        if self.joints.len() != N {
            return Err(UrdfError::Joints { expected: N, got: self.joints.len() });
        }
        let col3 = |f: fn(&UrdfJoint) -> [f64; 3]| SMatrix::<f64, 3, N>::from_fn(|r, c| f(&self.joints[c])[r]);
        Ok(SpatialChainConfig {
            origin_xyz: col3(|j| j.origin_xyz),
            origin_rpy: col3(|j| j.origin_rpy),
            axes: col3(|j| j.axis),
            masses: SVector::from_fn(|i, _| self.joints[i].mass),
            coms: col3(|j| j.com),
            inertias: SMatrix::<f64, 6, N>::from_fn(|r, c| self.joints[c].inertia[r]),
            tip: Vector3::from(self.tip_point),
            gravity,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{LinkConfig, PlanarChain, SpatialChain};

    /// The paper's two-link arm as a URDF: rods along x with their tip masses as separate
    /// links on fixed joints, joint axes along z.
    fn paper_urdf() -> String {
        let rod = |name: &str, m: f64, l: f64| {
            format!(
                r#"<link name="{name}"><inertial><origin xyz="{x} 0 0"/><mass value="{m}"/>
                <inertia ixx="0" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/></inertial></link>"#,
                x = l / 2.0,
                i = m * l * l / 12.0
            )
        };
        let point = |name: &str, m: f64| {
            format!(
                r#"<link name="{name}"><inertial><mass value="{m}"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>"#
            )
        };
        format!(
            r#"<robot name="paper"><link name="base"/>{}{}{}{}
            <link name="tool"/>
            <joint name="shoulder" type="continuous"><parent link="base"/><child link="link1"/><axis xyz="0 0 1"/></joint>
            <joint name="tip1" type="fixed"><parent link="link1"/><child link="mass1"/><origin xyz="1 0 0"/></joint>
            <joint name="elbow" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="1 0 0"/><axis xyz="0 0 1"/>
              <limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
            <joint name="tip2" type="fixed"><parent link="link2"/><child link="mass2"/><origin xyz="1 0 0"/></joint>
            <joint name="tool" type="fixed"><parent link="mass2"/><child link="tool"/></joint>
            </robot>"#,
            rod("link1", 1.0, 1.0),
            point("mass1", 2.0),
            rod("link2", 1.0, 1.0),
            point("mass2", 1.0)
        )
    }

    #[test]
    fn the_paper_arm_as_urdf_is_the_built_in_arm() {
        let chain = UrdfChain::from_str(&paper_urdf(), None, Some("tool")).unwrap();
        assert_eq!(chain.joints.iter().map(|j| j.name.as_str()).collect::<Vec<_>>(), ["shoulder", "elbow"]);
        assert_eq!(chain.joints[1].effort, 50.0);
        assert_eq!(chain.joints[0].effort, f64::INFINITY);
        assert_eq!(chain.joints[1].range, (-3.0, 3.0));
        let spatial = SpatialChain::new(&chain.config::<2>(Vector3::zeros()).unwrap()).unwrap();
        let planar = PlanarChain::new(&LinkConfig::<2>::default()).unwrap();
        for k in 0..50 {
            let t = k as f64 * 0.37;
            let q = SVector::<f64, 2>::new(2.0 * t.sin(), 1.5 * (0.7 * t).cos());
            let qd = SVector::<f64, 2>::new(t.cos(), -(1.3 * t).sin());
            let (m0, f0) = planar.mass_and_bias(&q, &qd);
            let (m1, f1) = spatial.mass_and_bias(&q, &qd);
            assert!((m0 - m1).amax() <= 4.0 * f64::EPSILON * m0.amax(), "{m0} vs {m1}");
            assert!((f0 - f1).amax() <= 8.0 * f64::EPSILON * m0.amax() * qd.norm_squared());
            assert!((planar.tip(&q) - spatial.tip(&q).xy()).amax() <= 4.0 * f64::EPSILON);
        }
    }

    #[test]
    fn default_tip_stops_where_the_chain_branches_and_side_links_are_merged() {
        let chain = UrdfChain::from_str(&paper_urdf(), None, None).unwrap();
        // Only the elbow leads on from link1 to a moving joint; past it the single line of
        // fixed links ends at the tool.
        assert_eq!(chain.tip, "tool");
        assert_eq!(chain.joints.len(), 2);
        assert_eq!(chain.tip_point, [1.0, 0.0, 0.0]);
        assert!((chain.joints[1].mass - 2.0).abs() < 1e-15);
        // A base-to-tip chain that stops at link1 locks the elbow: everything beyond is merged.
        let short = UrdfChain::from_str(&paper_urdf(), None, Some("link1")).unwrap();
        assert_eq!(short.joints.len(), 1);
        assert!((short.joints[0].mass - 5.0).abs() < 1e-15);
        let full = UrdfChain::from_str(&paper_urdf(), None, Some("tool")).unwrap();
        assert!((full.joints[0].mass - 3.0).abs() < 1e-15 && (full.joints[1].mass - 2.0).abs() < 1e-15);
        assert_eq!(full.tip_point, [1.0, 0.0, 0.0]);
    }

    #[test]
    fn unsupported_joints_and_bad_names_are_refused_by_name() {
        let text = paper_urdf().replace(r#"name="elbow" type="revolute""#, r#"name="elbow" type="prismatic""#);
        let err = UrdfChain::from_str(&text, None, Some("tool")).unwrap_err();
        assert!(err.to_string().contains("`elbow`") && err.to_string().contains("prismatic"), "{err}");
        let err = UrdfChain::from_str(&paper_urdf(), None, Some("nowhere")).unwrap_err();
        assert_eq!(err, UrdfError::UnknownLink("nowhere".into()));
        let err = UrdfChain::from_str(&paper_urdf(), Some("link2"), Some("link1")).unwrap_err();
        assert!(matches!(err, UrdfError::NoPath { .. }), "{err}");
        let err =
            UrdfChain::from_str(&paper_urdf(), None, Some("tool")).unwrap().config::<3>(Vector3::zeros()).unwrap_err();
        assert_eq!(err, UrdfError::Joints { expected: 3, got: 2 });
        assert!(matches!(UrdfChain::from_str("<robot", None, None), Err(UrdfError::Parse(_))));
    }
}
