//! Rigid frames and the machine-tool coordinate transforms of a Gleason-type hypoid
//! generator (no cutter tilt unless a tilted tool frame is passed in).
//!
//! Conventions (the standard structure of Litvin & Fuentes, *Gear Geometry and Applied
//! Theory*, 2nd ed., 2004, §21.2–21.4 (coordinate systems S_m, S_c, S_p of the cradle,
//! cutter and work, matrices M_{1m}, M_{mc}, M_{cp}); Litvin & Gutman, "Methods of synthesis
//! and analysis for hypoid gear-drives of Formate and Helixform", ASME J. Mech. Des. 103
//! (1981) 83–113, their fig. of the hypoid generator with blank offset E_m, sliding base
//! ΔB, machine centre to back ΔA and machine root angle γ_m):
//!
//! - Machine frame S_m: origin at the machine centre, z_m along the cradle axis pointing
//!   from the cradle towards the work; the cutter tip plane is z_m = 0 (blades reach back
//!   into z_m < 0, so a cut tooth's top is on the −z_m side of its root).
//! - Work axis in the plane y_m = E_m (blank offset), direction
//!   a_w = (cos γ_m, 0, sin γ_m) (machine root angle γ_m measured from the cutter tip
//!   plane), from the work's apex towards its back.
//! - Work crossing point (the foot of the common perpendicular of the two axes of the
//!   assembled pair) at O_w = E_m·y_m + ΔB·z_m + ΔA·a_w. That ΔA ("machine centre to
//!   back") and ΔB ("sliding base") are measured from the crossing point, and their signs,
//!   are \[inferred\] conventions: Table 1 prints numbers, not a convention.
//! - Work body frame S_w: z_w = a_w, x_w = (sin γ_m, 0, −cos γ_m), y_w = y_m.
//!
//! Signs of Table 1's pinion settings as used (`PinionSettings::in_fitted_convention`,
//! \[inferred\] by the fit of `tca_fit_pinion_tilt`, the only reading of 128 that meets the
//! gear's mean point): Table 1 prints the settings of the mirror image (a right-hand
//! machine set-up), so E_m, the cradle angle q and the swivel j are negated. The
//! machine centre to back is measured from the work's crossing point towards the
//! machine centre, i.e. O_w = −E_m·y_m + ΔB·z_m − ΔA·a_w with Table 1's printed E_m, ΔB,
//! ΔA. The sliding base ΔB is along +z_m (from the machine centre towards the work) as
//! printed. The tilt (not in Table 1) turns the cutter axis about the cradle-plane line at
//! angle q + j + π/2 through the cutter centre. The synthesized values are reported in
//! the same printed convention, so they compare with Table 1 directly.

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

/// A 3-vector: a point (m) or a direction (unitless).
pub type V3 = Vector3<f64>;
/// A 3×3 matrix (rotations).
pub(crate) type M3 = Matrix3<f64>;

/// A rigid frame: local point l ↦ origin + rot·l in the parent frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Origin in the parent frame, m.
    pub(crate) origin: V3,
    /// Rotation: columns are the local axes in the parent frame.
    pub(crate) rot: M3,
}

impl Frame {
    /// Frame with the given origin and orthonormal axes (columns) in the parent.
    pub fn from_axes(origin: V3, x: V3, y: V3, z: V3) -> Self {
        Frame { origin, rot: M3::from_columns(&[x, y, z]) }
    }
    /// A local point in the parent frame.
    pub(crate) fn point(&self, l: &V3) -> V3 {
        self.origin + self.rot * l
    }
    /// A local vector (direction) in the parent frame.
    pub(crate) fn vector(&self, l: &V3) -> V3 {
        self.rot * l
    }
    /// The parent frame seen from this one.
    pub(crate) fn inverse(&self) -> Frame {
        let rt = self.rot.transpose();
        Frame { origin: -(rt * self.origin), rot: rt }
    }
    /// `self` ∘ `inner`: inner's local → self's parent.
    pub fn then(&self, inner: &Frame) -> Frame {
        Frame { origin: self.point(&inner.origin), rot: self.rot * inner.rot }
    }
}

/// A rotation axis: a point on it and a unit direction (the positive sense of rotation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axis {
    /// A point on the axis, m.
    pub(crate) origin: V3,
    /// Unit direction.
    pub(crate) dir: V3,
}

impl Axis {
    /// The axis through `origin` along `dir` (normalised here).
    pub(crate) fn new(origin: V3, dir: V3) -> Self {
        Axis { origin, dir: dir.normalize() }
    }
    /// Rotation matrix of a turn by `angle` (rad, right-handed about `dir`).
    pub(crate) fn rotation(&self, angle: f64) -> M3 {
        Rotation3::from_axis_angle(&Unit::new_unchecked(self.dir), angle).into_inner()
    }
    /// The rigid motion "turn by `angle` about this axis" as a frame.
    pub fn motion(&self, angle: f64) -> Frame {
        let r = self.rotation(angle);
        Frame { origin: self.origin - r * self.origin, rot: r }
    }
    /// Velocity of point p of a body turning at unit rate about this axis.
    pub fn velocity(&self, p: &V3) -> V3 {
        self.dir.cross(&(p - self.origin))
    }
}

/// Work placement on the machine (SI: m, rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkSetting {
    /// Machine root angle γ_m, rad.
    pub machine_root_angle: f64,
    /// Machine centre to back ΔA, m (from the work's crossing point).
    pub machine_center_to_back: f64,
    /// Sliding base ΔB along the cradle axis, m.
    pub sliding_base: f64,
    /// Blank offset E_m along y_m, m.
    pub blank_offset: f64,
}

impl WorkSetting {
    /// Work axis direction a_w in S_m.
    pub fn axis_dir(&self) -> V3 {
        let (s, c) = self.machine_root_angle.sin_cos();
        V3::new(c, 0.0, s)
    }
    /// Work body frame S_w (origin at the crossing point) in S_m.
    pub fn work_frame(&self) -> Frame {
        let (s, c) = self.machine_root_angle.sin_cos();
        let z = self.axis_dir();
        let x = V3::new(s, 0.0, -c);
        let y = z.cross(&x);
        let origin = V3::new(0.0, self.blank_offset, self.sliding_base) + self.machine_center_to_back * z;
        Frame::from_axes(origin, x, y, z)
    }
}

/// Cutter frame in S_m at cradle angle q with radial setting S_r (cutter axis ∥ z_m, tip
/// plane z_m = 0): the cutter centre is at S_r(cos q, sin q, 0).
pub fn cutter_on_cradle(radial: f64, cradle_angle: f64) -> Frame {
    let (s, c) = cradle_angle.sin_cos();
    Frame { origin: V3::new(radial * c, radial * s, 0.0), rot: M3::identity() }
}

/// The gear's formate set-up: cutter centre at the horizontal and vertical settings
/// (H, V) of the machine plane, i.e. S_r = √(H² + V²), q = atan2(V, H).
pub fn cutter_at_hv(horizontal: f64, vertical: f64) -> Frame {
    Frame { origin: V3::new(horizontal, vertical, 0.0), rot: M3::identity() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_invert_and_work_frame_is_orthonormal() {
        let w = WorkSetting {
            machine_root_angle: 1.2287,
            machine_center_to_back: 0.00127,
            sliding_base: 0.01,
            blank_offset: 0.02,
        };
        let f = w.work_frame();
        assert!((f.rot.transpose() * f.rot - M3::identity()).norm() < 1e-14);
        assert!((f.rot.determinant() - 1.0).abs() < 1e-14);
        let p = V3::new(0.1, -0.2, 0.3);
        assert!((f.inverse().point(&f.point(&p)) - p).norm() < 1e-15);
        let a = Axis::new(V3::new(0.0, 0.1, 0.0), V3::x());
        let m = a.motion(0.3);
        assert!((m.point(&a.origin) - a.origin).norm() < 1e-15);
    }
}
