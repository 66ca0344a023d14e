//! Mean-point mesh geometry of a hypoid gear pair from its blank data.
//!
//! The paper takes its mesh point, line of action and directional rotation radii from a
//! loaded tooth contact analysis (CAPP) that is not available. Here they are built from
//! the blank data as the pitch point of the two tangent pitch cones and the flank normal
//! there, following the mean-point construction of Lim & Cheng (1999), ref. \[33\] of the
//! paper (see `shared/reference/hypoid-mesh-geometry.md`).
//!
//! Construction (gear-set frame G: gear axis along z through the origin, pinion axis
//! parallel to x through (0, a, 0), a = pinion offset):
//! 1. Gear pitch angle δ2 from Table 1's face and root angles, split in the ratio of
//!    addendum to dedendum (an inference: Table 1 gives no pitch angle); mean pitch radius
//!    rm2 = Rm2·sin δ2 with Table 1's mean cone distance Rm2.
//! 2. For a trial angular position ψ of the mean point P around the gear axis, tangency of
//!    the two pitch cones at P fixes the pinion pitch angle (sin δ1 = cos δ2·cos ψ), the
//!    common pitch-plane normal m, the pinion mean radius rm1 and P itself.
//! 3. The tooth trace τ at P is along the relative velocity of the pitch surfaces
//!    (v12 = u·e1×r1 − e2×r2 with the rolling sense): this is the condition for correct
//!    hypoid pitch cones and gives the ratio u = rm2·cos β2 / (rm1·cos β1).
//! 4. ψ is found by bisection so that the spiral angle of the pinion, angle(τ, g1), equals
//!    the design mean spiral angle βm1 (an inferred input).
//! 5. Flank normal n = cos αn·ν + sin αn·m with ν = m × τ oriented so that positive pinion
//!    rotation pushes the pinion flank into the gear (drive flank); the pressure angle
//!    component separates the gears.
//! 6. λ1 = e1·(r1 × n), λ2 = e2·(r2 × n) (eq. (1) at the single mean point). The gear axis
//!    sense e2 is chosen so that λ2 > 0: both members then turn positively about their own
//!    Y axes in forward drive, and λ2/λ1 = z2/z1 holds to round-off (a built-in check).
//!
//! Body frames: S1 has Y1 = pinion axis, X1 = gear axis direction, Z1 = X1 × Y1; S2 has
//! Y2 = gear axis, X2 = pinion axis direction, Z2 = X2 × Y2. The paper does not print its
//! frame orientation; these keep each member's frame parallel to the gear-set frame.

use nalgebra::{Matrix3, Vector3, Vector6};

/// Blank data of the gear set (SI: m, rad). Field docs say which come from Table 1.
#[derive(Debug, Clone, PartialEq)]
pub struct GearBlank {
    /// Number of pinion teeth z1 (Table 1).
    pub pinion_teeth: u32,
    /// Number of gear teeth z2 (Table 1).
    pub gear_teeth: u32,
    /// Gear face width b2, m (Table 1).
    pub gear_face_width: f64,
    /// Gear face angle, rad (Table 1).
    pub gear_face_angle: f64,
    /// Gear root angle, rad (Table 1).
    pub gear_root_angle: f64,
    /// Gear addendum, m (Table 1).
    pub gear_addendum: f64,
    /// Gear dedendum, m (Table 1).
    pub gear_dedendum: f64,
    /// Gear mean cone distance Rm2, m (Table 1).
    pub mean_cone_distance: f64,
    /// Pinion offset a, m (Table 1).
    pub pinion_offset: f64,
    /// Pinion mean spiral angle βm1, rad (inferred: Table 1 does not give it).
    pub pinion_spiral_angle: f64,
    /// Normal pressure angle of the drive flank at the mean point, rad (inferred).
    pub pressure_angle: f64,
}

/// The mesh at the mean point, in the gear-set frame and in each member's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct MeanPointMesh {
    /// Mean point P in the gear-set frame, m.
    pub point: Vector3<f64>,
    /// Unit flank normal n (direction of the force of the pinion on the gear), gear-set frame.
    pub normal: Vector3<f64>,
    /// Unit normal of the pitch plane at P, pointing from the pinion cone into the gear cone.
    pub pitch_normal: Vector3<f64>,
    /// Unit tooth-trace direction at P in the pitch plane (along the relative velocity).
    pub trace: Vector3<f64>,
    /// Unit in-pitch-plane flank direction ν = ±m × τ, oriented so that n = cos αn·ν +
    /// sin αn·m is the drive flank normal (the coast flank has −ν).
    pub in_plane: Vector3<f64>,
    /// Pinion axis origin O1 (gear-set frame), m; the gear axis passes through the origin.
    pub pinion_origin: Vector3<f64>,
    /// Unit sliding direction: velocity of the pinion surface relative to the gear at P
    /// in forward drive, gear-set frame.
    pub sliding: Vector3<f64>,
    /// Pinion axis unit vector e1 (gear-set frame).
    pub pinion_axis: Vector3<f64>,
    /// Gear axis unit vector e2 (gear-set frame), sense of forward rotation.
    pub gear_axis: Vector3<f64>,
    /// Pinion frame S1 as columns X1, Y1, Z1 in the gear-set frame.
    pub pinion_frame: Matrix3<f64>,
    /// Gear frame S2 as columns X2, Y2, Z2 in the gear-set frame.
    pub gear_frame: Matrix3<f64>,
    /// Mesh vector h(1) = {n; r1 × n} in S1 (m⁰ for the force part, m for the moment part).
    pub h1: Vector6<f64>,
    /// Mesh vector h(2) = {n; r2 × n} in S2.
    pub h2: Vector6<f64>,
    /// Friction vector g(1) = {v; r1 × v} in S1 (v the unit sliding direction).
    pub g1: Vector6<f64>,
    /// Friction vector g(2) = {v; r2 × v} in S2.
    pub g2: Vector6<f64>,
    /// Hand of spiral of the constructed pinion (Table 1: left-hand).
    pub pinion_left_hand: bool,
    /// Pitch angles δ1, δ2, rad.
    pub pitch_angles: (f64, f64),
    /// Mean pitch radii rm1, rm2, m.
    pub mean_radii: (f64, f64),
    /// Mean spiral angles βm1, βm2, rad.
    pub spiral_angles: (f64, f64),
}

impl MeanPointMesh {
    /// Directional rotation radius λy(1) of the pinion, m.
    pub fn lambda1(&self) -> f64 {
        self.h1[4]
    }
    /// Directional rotation radius λy(2) of the gear, m.
    pub fn lambda2(&self) -> f64 {
        self.h2[4]
    }
}

/// Why the construction failed (out-of-range blank data).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// A blank value (or a quantity derived from it) outside its range; the text says which.
    #[error("blank data out of range: {0}")]
    OutOfRange(String),
    /// No mean pitch point gives the requested pinion mean spiral angle βm1.
    #[error("no pitch point gives pinion spiral angle {target_deg:.2}° (reachable {lo_deg:.2}°..{hi_deg:.2}°)")]
    SpiralAngleUnreachable {
        /// Requested pinion mean spiral angle βm1, degrees.
        target_deg: f64,
        /// Smallest βm1 the scan over pitch points reached, degrees.
        lo_deg: f64,
        /// Largest βm1 the scan over pitch points reached, degrees.
        hi_deg: f64,
    },
}

/// Gear pitch angle δ2 between root and face angle, split as dedendum : addendum.
pub fn gear_pitch_angle(b: &GearBlank) -> f64 {
    let w = b.gear_dedendum / (b.gear_addendum + b.gear_dedendum);
    b.gear_root_angle + (b.gear_face_angle - b.gear_root_angle) * w
}

struct Trial {
    point: Vector3<f64>,
    m: Vector3<f64>,
    delta1: f64,
    rm1: f64,
    tau: Vector3<f64>,
    beta1: f64,
    beta2: f64,
}

fn trial(b: &GearBlank, delta2: f64, rm2: f64, psi: f64) -> Option<Trial> {
    let u = b.gear_teeth as f64 / b.pinion_teeth as f64;
    let a = b.pinion_offset;
    let (s2, c2) = delta2.sin_cos();
    let rho2 = Vector3::new(psi.cos(), psi.sin(), 0.0);
    let ez = Vector3::z();
    let ex = Vector3::x();
    // Pitch-plane normal pointing from the pinion cone into the gear cone.
    let m = -c2 * rho2 + s2 * ez;
    let sin_d1 = c2 * psi.cos();
    let cos_d1 = (1.0 - sin_d1 * sin_d1).sqrt();
    let rho1 = Vector3::new(0.0, m.y, m.z) / cos_d1;
    if rho1.y.abs() < 1e-12 {
        return None;
    }
    let rm1 = (rm2 * psi.sin() - a) / rho1.y;
    if rm1.is_nan() || rm1 <= 0.0 || rm1.is_infinite() {
        return None;
    }
    let point = Vector3::new(rm2 * psi.cos(), rm2 * psi.sin(), rm1 * rho1.z);
    let o1 = Vector3::new(0.0, a, 0.0);
    let v1 = ex.cross(&(point - o1));
    let v2 = ez.cross(&point);
    let sense = if v1.dot(&v2) >= 0.0 { 1.0 } else { -1.0 };
    let v12 = u * v1 - sense * v2;
    let tau = v12.normalize();
    let g1 = sin_d1 * rho1 + cos_d1 * ex;
    let g2 = s2 * rho2 + c2 * ez;
    let beta1 = tau.dot(&g1).abs().clamp(0.0, 1.0).acos();
    let beta2 = tau.dot(&g2).abs().clamp(0.0, 1.0).acos();
    Some(Trial { point, m, delta1: sin_d1.asin(), rm1, tau, beta1, beta2 })
}

/// Builds the mean-point mesh of the gear set from its blank data.
pub fn mean_point_mesh(b: &GearBlank) -> Result<MeanPointMesh, GeometryError> {
    if b.pinion_teeth == 0 || b.gear_teeth == 0 {
        return Err(GeometryError::OutOfRange("tooth numbers must be positive".into()));
    }
    let positive = [
        ("gear_face_width", b.gear_face_width),
        ("mean_cone_distance", b.mean_cone_distance),
        ("pinion_offset", b.pinion_offset),
        ("gear_addendum", b.gear_addendum),
        ("gear_dedendum", b.gear_dedendum),
    ];
    for (name, v) in positive {
        if v.is_nan() || v <= 0.0 || v.is_infinite() {
            return Err(GeometryError::OutOfRange(format!("{name} must be > 0, got {v}")));
        }
    }
    let delta2 = gear_pitch_angle(b);
    if !(delta2 > 0.0 && delta2 < std::f64::consts::FRAC_PI_2) {
        return Err(GeometryError::OutOfRange(format!(
            "gear pitch angle {delta2} rad from face/root angles is outside (0, π/2)"
        )));
    }
    if !(b.pinion_spiral_angle > 0.0 && b.pinion_spiral_angle < 1.4) {
        return Err(GeometryError::OutOfRange("pinion_spiral_angle must be in (0, 1.4) rad".into()));
    }
    if !(b.pressure_angle > 0.0 && b.pressure_angle < 0.8) {
        return Err(GeometryError::OutOfRange("pressure_angle must be in (0, 0.8) rad".into()));
    }
    let rm2 = b.mean_cone_distance * delta2.sin();
    if b.pinion_offset >= rm2 {
        return Err(GeometryError::OutOfRange("pinion offset must be smaller than the gear mean pitch radius".into()));
    }
    // β1(ψ) falls from ~90° at ψ→0 (a huge pinion) to ~0 and rises again as ψ grows to
    // asin(a/rm2) (pinion radius → 0). The first crossing of the target is the usual
    // design (β1 > β2, pinion larger than the offset); scan for it, then bisect.
    let psi_max = (b.pinion_offset / rm2).asin();
    let f = |psi: f64| trial(b, delta2, rm2, psi).map(|t| t.beta1 - b.pinion_spiral_angle);
    const SCAN: usize = 4000;
    let mut bracket = None;
    let mut prev: Option<(f64, f64)> = None;
    let (mut reach_lo, mut reach_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 1..SCAN {
        let psi = psi_max * i as f64 / SCAN as f64;
        let Some(v) = f(psi) else { continue };
        reach_lo = reach_lo.min(v);
        reach_hi = reach_hi.max(v);
        if let Some((p0, v0)) = prev {
            if v0 > 0.0 && v <= 0.0 {
                bracket = Some((p0, psi));
                break;
            }
        }
        prev = Some((psi, v));
    }
    let Some((mut lo, mut hi)) = bracket else {
        return Err(GeometryError::SpiralAngleUnreachable {
            target_deg: b.pinion_spiral_angle.to_degrees(),
            lo_deg: (reach_lo + b.pinion_spiral_angle).to_degrees(),
            hi_deg: (reach_hi + b.pinion_spiral_angle).to_degrees(),
        });
    };
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        match f(mid) {
            Some(v) if v > 0.0 => lo = mid,
            _ => hi = mid,
        }
        if hi - lo < 1e-15 {
            break;
        }
    }
    let t = trial(b, delta2, rm2, 0.5 * (lo + hi))
        .ok_or_else(|| GeometryError::OutOfRange("pitch point lost in bisection".into()))?;
    build(b, delta2, rm2, &t)
}

fn build(b: &GearBlank, delta2: f64, rm2: f64, t: &Trial) -> Result<MeanPointMesh, GeometryError> {
    let o1 = Vector3::new(0.0, b.pinion_offset, 0.0);
    let r1 = t.point - o1;
    let r2 = t.point;
    let (sa, ca) = b.pressure_angle.sin_cos();
    // Forward drive is the sense of pinion rotation σ·x whose driving flank thrusts the
    // pinion away from its pitch-cone apex (at −x): Gleason's rule for the drive side, so
    // that load does not draw the pinion into mesh. The force on the pinion is −F·n.
    let flank = |sigma: f64| {
        let e1 = Vector3::x() * sigma;
        let v1 = e1.cross(&r1);
        let mut nu = t.m.cross(&t.tau).normalize();
        if nu.dot(&v1) < 0.0 {
            nu = -nu;
        }
        (e1, v1, ca * nu + sa * t.m, nu)
    };
    let (e1, v1, n, nu) = {
        let f = flank(1.0);
        if f.2.x < 0.0 {
            f
        } else {
            flank(-1.0)
        }
    };
    // Hand of spiral (AGMA): looking at the face (from the apex side, along +x), the
    // outer half of a left-hand tooth leans counterclockwise from the axial plane.
    let tau_out = if t.tau.x > 0.0 { t.tau } else { -t.tau };
    let pinion_left_hand = tau_out.dot(&Vector3::x().cross(&r1)) < 0.0;
    let mut e2 = Vector3::z();
    if e2.dot(&r2.cross(&n)) < 0.0 {
        e2 = -e2;
    }
    // Pinion surface velocity relative to the gear, forward drive (positive sense about e1, e2).
    let u = b.gear_teeth as f64 / b.pinion_teeth as f64;
    let sliding = (u * v1 - e2.cross(&r2)).normalize();
    let pinion_frame = Matrix3::from_columns(&[e2, e1, e2.cross(&e1)]);
    let gear_frame = Matrix3::from_columns(&[e1, e2, e1.cross(&e2)]);
    let six = |frame: &Matrix3<f64>, r: &Vector3<f64>, v: &Vector3<f64>| {
        let f = frame.transpose() * v;
        let mo = frame.transpose() * r.cross(v);
        Vector6::new(f.x, f.y, f.z, mo.x, mo.y, mo.z)
    };
    Ok(MeanPointMesh {
        point: t.point,
        normal: n,
        pitch_normal: t.m,
        trace: t.tau,
        in_plane: nu,
        pinion_origin: o1,
        sliding,
        pinion_axis: e1,
        gear_axis: e2,
        h1: six(&pinion_frame, &r1, &n),
        h2: six(&gear_frame, &r2, &n),
        g1: six(&pinion_frame, &r1, &sliding),
        g2: six(&gear_frame, &r2, &sliding),
        pinion_frame,
        gear_frame,
        pinion_left_hand,
        pitch_angles: (t.delta1, delta2),
        mean_radii: (t.rm1, rm2),
        spiral_angles: (t.beta1, t.beta2),
    })
}

/// Table 1 of the paper plus the \[TCA\] spiral and pressure angles: the blank of
/// `params/cheng_lim_2003.yaml` (`gear_set.*`), the built-in default.
impl Default for GearBlank {
    fn default() -> GearBlank {
        GearBlank {
            pinion_teeth: 10,
            gear_teeth: 43,
            gear_face_width: 0.048,
            gear_face_angle: 1.2834,
            gear_root_angle: 1.2322,
            gear_addendum: 0.00341,
            gear_dedendum: 0.01042,
            mean_cone_distance: 0.15214,
            pinion_offset: 0.03175,
            // [TCA] the surfaces' angles at the pitch-height mean point, as in
            // params/cheng_lim_2003.yaml (`gear_set.*`).
            pinion_spiral_angle: 0.8083237,
            pressure_angle: 0.3494377,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The blank with the angles the construction of
    /// shared/reference/hypoid-mesh-geometry.md assumed (βm1 ≈ 50°), and the pressure
    /// angle the project inferred before issue 13 (21.25°).
    fn reference_blank() -> GearBlank {
        GearBlank {
            pinion_spiral_angle: 50f64.to_radians(),
            pressure_angle: 21.25f64.to_radians(),
            ..GearBlank::default()
        }
    }

    #[test]
    fn built_in_checks_hold() {
        let b = GearBlank::default();
        let m = mean_point_mesh(&b).unwrap();
        let (rm1, rm2) = m.mean_radii;
        // P lies on both pitch cones at their mean radii.
        let p = m.point;
        assert!(((p.x * p.x + p.y * p.y).sqrt() - rm2).abs() < 1e-12);
        let d1 = ((p.y - b.pinion_offset).powi(2) + p.z * p.z).sqrt();
        assert!((d1 - rm1).abs() < 1e-12, "{d1} vs {rm1}");
        // λ2/λ1 = z2/z1 to round-off.
        assert!((m.lambda2() / m.lambda1() - 4.3).abs() < 1e-9, "{}", m.lambda2() / m.lambda1());
        // Spiral angle recovered; normal unit; tangential part = cos α cos β.
        assert!((m.spiral_angles.0 - b.pinion_spiral_angle).abs() < 1e-9);
        assert!((m.normal.norm() - 1.0).abs() < 1e-12);
        let t1 = m.pinion_axis.cross(&(p - Vector3::new(0.0, b.pinion_offset, 0.0))).normalize();
        let expect = b.pressure_angle.cos() * m.spiral_angles.0.cos();
        assert!((m.normal.dot(&t1) - expect).abs() < 1e-9);
        // Ratio condition of correct pitch cones.
        let (b1, b2) = m.spiral_angles;
        assert!((4.3 * rm1 * b1.cos() - rm2 * b2.cos()).abs() < 1e-9);
    }

    #[test]
    fn sanity_numbers_for_the_paper_set() {
        // shared/reference/hypoid-mesh-geometry.md: rm1 ≈ 41.6 mm, rm2 ≈ 145.7 mm, βm2 ≈ 38°,
        // λ1 ≈ 25 mm, δ1 ≈ 0.286 rad: our δ2 is a little different, so allow a few %.
        // Those numbers were seen with βm1 ≈ 50°, so they are checked with it.
        let m = mean_point_mesh(&reference_blank()).unwrap();
        let (rm1, rm2) = m.mean_radii;
        assert!((rm1 - 0.0416).abs() < 0.003, "rm1 {rm1}");
        assert!((rm2 - 0.1457).abs() < 0.002, "rm2 {rm2}");
        assert!((m.spiral_angles.1.to_degrees() - 38.0).abs() < 3.0);
        assert!((m.lambda1() - 0.0252).abs() < 0.002, "λ1 {}", m.lambda1());
        assert!((m.pitch_angles.0 - 0.286).abs() < 0.02);
        // Frames are orthonormal and right-handed.
        for f in [m.pinion_frame, m.gear_frame] {
            assert!((f.transpose() * f - Matrix3::identity()).norm() < 1e-12);
            assert!((f.determinant() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn out_of_range_blank_data_is_an_error() {
        let b = GearBlank { pinion_offset: 1.0, ..GearBlank::default() };
        assert!(matches!(mean_point_mesh(&b), Err(GeometryError::OutOfRange(_))));
        let b = GearBlank { pressure_angle: 0.0, ..GearBlank::default() };
        assert!(mean_point_mesh(&b).is_err());
    }
}
