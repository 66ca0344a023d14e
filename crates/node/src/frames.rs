//! Frame ids of the node's outputs and the static transforms that place them (REP-105,
//! tf2), so that RViz and Foxglove 3D can draw the wrenches where they act.
//!
//! The frames (names under a prefix, by default the node's full name without its
//! leading `/`, so that two nodes never share a frame):
//! - `<prefix>/gear_set`: the model's gear-set frame G (`hypoid_model::geometry`):
//!   gear axis along z through the origin, pinion axis parallel to x through (0, a, 0),
//!   a the pinion offset (Table 1);
//! - `<prefix>/pinion_bearing`: origin on the pinion axis at O1, axes of the pinion's
//!   member frame S1 (Y1 the pinion axis): `pinion_bearing_force` is in it;
//! - `<prefix>/gear_bearing`: origin on the gear axis at the origin of G, axes of S2 (Y2
//!   the gear axis): `gear_bearing_force` is in it;
//! - `<prefix>/mesh`: origin at the mean contact point P, x along the drive flank normal
//!   n (the line of action: `mesh_force` and the transmission error are along it), y
//!   along the tooth trace, z = x × y.
//!
//! The bearing frames sit where the model lumps each member's supports (its centre on
//! its axis): the paper's model has no bearing spans (Table 1 gives none), so the
//! wrench is drawn at the member, not at each bearing. With `frames.base` set, one more
//! transform places `<prefix>/gear_set` in that frame (`frames.base_xyz`, m, and
//! `frames.base_rpy`, rad, fixed axes x-y-z as tf2's `setRPY`).

use hypoid_messages::{builtin_interfaces, geometry_msgs, std_msgs, tf2_msgs};
use hypoid_model::geometry::MeanPointMesh;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// The node's frame ids and where its gear set sits.
#[derive(Debug, Clone, PartialEq)]
pub struct Frames {
    /// `<prefix>/gear_set`.
    pub gear_set: String,
    /// `<prefix>/pinion_bearing`.
    pub pinion_bearing: String,
    /// `<prefix>/gear_bearing`.
    pub gear_bearing: String,
    /// `<prefix>/mesh`.
    pub mesh: String,
    /// The parent of the gear-set frame, with the gear set's origin (m) and roll, pitch,
    /// yaw (rad) in it; None: the gear-set frame is the root.
    pub base: Option<(String, [f64; 3], [f64; 3])>,
}

impl Frames {
    /// The frames under `prefix` (a node's full name `/ns/name` gives `ns/name`).
    pub fn new(prefix: &str, base: Option<(String, [f64; 3], [f64; 3])>) -> Frames {
        let p = prefix.trim_matches('/');
        let f = |n: &str| if p.is_empty() { n.to_string() } else { format!("{p}/{n}") };
        Frames {
            gear_set: f("gear_set"),
            pinion_bearing: f("pinion_bearing"),
            gear_bearing: f("gear_bearing"),
            mesh: f("mesh"),
            base: base.filter(|(b, _, _)| !b.is_empty()),
        }
    }

    /// One /tf_static message with every static transform, stamped `stamp` (tf2 keeps
    /// only the last message of a static publisher, so all go in one).
    pub fn tf_static(&self, mesh: &MeanPointMesh, stamp: builtin_interfaces::Time) -> tf2_msgs::TFMessage {
        let at = |child: &str, parent: &str, origin: Vector3<f64>, axes: Matrix3<f64>| {
            transform(
                parent,
                child,
                &stamp,
                origin,
                UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&axes)),
            )
        };
        let x = mesh.normal;
        let z = x.cross(&mesh.trace).normalize();
        let mesh_axes = Matrix3::from_columns(&[x, z.cross(&x), z]);
        let mut transforms = vec![
            at(&self.pinion_bearing, &self.gear_set, mesh.pinion_origin, mesh.pinion_frame),
            at(&self.gear_bearing, &self.gear_set, Vector3::zeros(), mesh.gear_frame),
            at(&self.mesh, &self.gear_set, mesh.point, mesh_axes),
        ];
        if let Some((base, xyz, rpy)) = &self.base {
            let q = UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]);
            transforms.insert(0, transform(base, &self.gear_set, &stamp, Vector3::from(*xyz), q));
        }
        tf2_msgs::TFMessage { transforms }
    }
}

fn transform(
    parent: &str,
    child: &str,
    stamp: &builtin_interfaces::Time,
    origin: Vector3<f64>,
    q: UnitQuaternion<f64>,
) -> geometry_msgs::TransformStamped {
    geometry_msgs::TransformStamped {
        header: std_msgs::Header { stamp: stamp.clone(), frame_id: parent.to_string() },
        child_frame_id: child.to_string(),
        transform: geometry_msgs::Transform {
            translation: geometry_msgs::Vector3 { x: origin.x, y: origin.y, z: origin.z },
            rotation: geometry_msgs::Quaternion { x: q.i, y: q.j, z: q.k, w: q.w },
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mesh() -> MeanPointMesh {
        let p = hypoid_config::default_params().expect("defaults");
        hypoid_model::geometry::mean_point_mesh(&p.blank).expect("mesh")
    }

    fn rotate(q: &geometry_msgs::Quaternion, v: Vector3<f64>) -> Vector3<f64> {
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z));
        q * v
    }

    /// The transforms put each frame where the model has it: the mesh frame's x is the
    /// flank normal at the mean point, the bearing frames' y the member axes.
    #[test]
    fn the_static_transforms_place_the_model_frames() {
        let m = mesh();
        let f = Frames::new("/bench/axle", None);
        assert_eq!(f.mesh, "bench/axle/mesh");
        let tf = f.tf_static(&m, builtin_interfaces::Time::default());
        assert_eq!(tf.transforms.len(), 3);
        for t in &tf.transforms {
            assert_eq!(t.header.frame_id, "bench/axle/gear_set");
            let q = &t.transform.rotation;
            assert!((q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w - 1.0).abs() < 1e-12);
        }
        let by = |c: &str| tf.transforms.iter().find(|t| t.child_frame_id == c).expect(c);
        let mesh_t = by("bench/axle/mesh");
        let p = &mesh_t.transform.translation;
        assert!((Vector3::new(p.x, p.y, p.z) - m.point).norm() < 1e-12);
        assert!((rotate(&mesh_t.transform.rotation, Vector3::x()) - m.normal).norm() < 1e-12);
        let pin = by("bench/axle/pinion_bearing");
        assert!((rotate(&pin.transform.rotation, Vector3::y()) - m.pinion_axis).norm() < 1e-12);
        assert!((pin.transform.translation.y - m.pinion_origin.y).abs() < 1e-15);
        let gear = by("bench/axle/gear_bearing");
        assert!((rotate(&gear.transform.rotation, Vector3::y()) - m.gear_axis).norm() < 1e-12);
    }

    /// With a base, the gear set is placed in it by xyz and roll-pitch-yaw.
    #[test]
    fn a_base_frame_carries_the_gear_set() {
        let f = Frames::new("hd", Some(("base_link".into(), [0.1, 0.2, 0.3], [0.0, 0.0, std::f64::consts::FRAC_PI_2])));
        let tf = f.tf_static(&mesh(), builtin_interfaces::Time::default());
        let b = &tf.transforms[0];
        assert_eq!((b.header.frame_id.as_str(), b.child_frame_id.as_str()), ("base_link", "hd/gear_set"));
        assert_eq!(b.transform.translation.z, 0.3);
        assert!((rotate(&b.transform.rotation, Vector3::x()) - Vector3::y()).norm() < 1e-12, "yaw 90°");
        assert_eq!(Frames::new("hd", Some((String::new(), [0.0; 3], [0.0; 3]))).base, None);
    }
}
