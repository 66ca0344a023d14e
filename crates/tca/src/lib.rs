//! Tooth surfaces and unloaded tooth contact analysis (TCA) of a face-milled hypoid
//! gear set from its machine settings (Table 1 of Cheng & Lim 2003): a formate gear and
//! a generated pinion.
//!
//! - [`gear_surface`]: the gear flank is the cutter cone placed by the gear machine
//!   settings (formate: no roll).
//! - [`pinion_surface`]: the pinion flank is the envelope of a tool surface carried by a
//!   generating body (a cradle, or a generating gear imitating the formate gear), with
//!   the equation of meshing n·v = 0 solved for each point.
//! - [`contact`]: r₁ = r₂, n₁ ∥ n₂ for each tooth pair in mesh → contact points, unloaded
//!   transmission error, pair transitions, edge contact ([`blank`]).
//! - [`ellipse`]: contact ellipse from the relative principal curvatures.
//!
//! Three pinions can be generated (`tca.pinion_variant`):
//! - `conjugate`: the generating body is the gear itself (its cutter cone, as placed on
//!   the gear), turning with the gear about the gear axis while the pinion turns about
//!   its own axis at ratio z₂/z₁ — the exact envelope of the gear flank, so TE ≡ 0 and line
//!   contact. (The "Formate" generating gear of Litvin & Gutman 1981, with no mismatch.)
//! - `tilted_formate` (default): the same generating motion, but the tool is Table 1's
//!   pinion cutter (point radius, blade angle), tilted and placed so that it touches the
//!   gear flank at the mean point with the same normal and its circle is tangent to the
//!   gear's tooth trace there (the HFT "hypoid formate tilt" pinion; Litvin & Fuentes
//!   2004 §21.4 with tilt, Litvin, Fuentes & Hayasaka, Mech. Mach. Theory 41 (2006)).
//!   The cutter radius and blade angle are \[T1\]; the placement is \[inferred\]: Table 1's
//!   pinion settings include a swivel but no tilt, so they cannot be applied as printed
//!   on an untilted cradle with any consistent convention we found (see `machine`).
//! - `machine`: Table 1's pinion machine settings read literally on a Gleason cradle
//!   without tilt (radial, cradle angle, ratio of roll, blank offset, sliding base,
//!   machine centre to back, machine root angle; the swivel does nothing without tilt).
//!   With `tca.pinion.tilt` and `fitted_convention` (the params file's values) it is
//!   Table 1's pinion with the fitted tilt and sign reading.
//! - `synthesized` (the params file's default): the `machine` pinion with the tilt,
//!   swivel, ratio of roll, sliding base and machine centre to back derived by local
//!   synthesis at the mean contact point ([`synthesis`]); the other settings stay at
//!   Table 1's values.
//!
//! Citations: the section and equation numbers given in these module docs (Litvin &
//! Fuentes 2004 §6.1, §9.4–9.5, ch. 21; Litvin & Zhang CR-4342 §2, §5) are from memory;
//! none of these texts could be read here, so none is checked. The formulas themselves
//! are checked by the tests (meshing residual, conjugate pinion, Hertz axes of two spheres).
//!
//! Frames: the fixed frame is the one of `hypoid_model::geometry`: gear axis along z through
//! the origin (the gear's crossing point), pinion axis parallel to x through (0, ±E, 0),
//! the pinion's teeth at x > 0 (its apex towards −x). The sign of the offset is the one
//! that gives the pinion the larger spiral angle (the usual hypoid, pinion enlarged).
//!
//! Units: SI (m, rad) throughout; degrees and arcseconds only in reports.
//!
//! The parameters usually come from the params file's `tca.*` keys
//! (`hypoid_config::tca_params`); [`table1_params`] gives Table 1's settings in code.
//! Build the gear set, then run the analysis over a mesh cycle:
//!
//! ```
//! let mut params = hypoid_tca::table1_params(); // Table 1's settings
//! // The params file's pinion: Table 1's with a fitted cutter tilt, then local synthesis.
//! params.variant = hypoid_tca::PinionVariant::Synthesized;
//! params.pinion.tilt = 0.23864; // rad
//! params.pinion.tilt_axis_offset = std::f64::consts::FRAC_PI_2;
//! params.pinion.fitted_convention = true;
//! let set = hypoid_tca::build(&params)?;
//! let r = set.run(50, 1, None, false)?; // 50 roll positions over 1 mesh cycle, no ellipses
//! println!(
//!     "unloaded TE {:.3} arcsec peak-to-peak, ratio {:.9}, path {:.1} mm at {:.1}°, transitions {:?}",
//!     r.unloaded_te_pp_arcsec,
//!     r.transmission_ratio,
//!     r.path_length * 1e3,
//!     r.path_angle_deg,
//!     r.transitions
//! );
//! assert!((r.transmission_ratio - 4.3).abs() < 1e-9 * 4.3);
//! assert_eq!(r.failures_inside, 0);
//! # Ok::<(), hypoid_tca::TcaError>(())
//! ```
#![warn(missing_docs)]

pub mod blank;
pub mod contact;
pub mod cutter;
pub mod ellipse;
pub mod gear_surface;
pub mod machine;
pub mod pinion_surface;
pub mod placement;
pub mod report;
pub mod synthesis;

use std::f64::consts::PI;

use blank::BlankSection;
use contact::Unknowns;
use cutter::{Blade, BladeSide};
use gear_surface::{GearFlank, GearSettings};
use machine::{cutter_on_cradle, Axis, Frame, WorkSetting, V3};
use pinion_surface::Generator;

/// Table 1's pinion machine and cutter settings (SI) plus what is inferred.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PinionSettings {
    /// Cutter blade angle α, rad.
    pub blade_angle: f64,
    /// Cutter point radius R_p of the drive-side (concave, outside-blade) cutter, m.
    pub point_radius: f64,
    /// Radial setting S_r: distance of the cutter centre from the cradle axis, m.
    pub radial: f64,
    /// Basic cradle angle q, rad.
    pub cradle_angle: f64,
    /// Basic swivel angle j, rad.
    pub swivel: f64,
    /// Sliding base ΔB, m.
    pub sliding_base: f64,
    /// Blank offset E_m, m.
    pub blank_offset: f64,
    /// Machine root angle γ_m, rad.
    pub machine_root_angle: f64,
    /// Machine centre to back ΔA, m.
    pub machine_center_to_back: f64,
    /// Ratio of roll m = ω_work/ω_cradle (dimensionless).
    pub ratio_of_roll: f64,
    /// \[inferred\] point radius of the coast-side (convex, inside-blade) pinion cutter.
    pub coast_point_radius: f64,
    /// \[inferred\] cutter tilt, rad (Table 1 gives a swivel but no tilt): the cutter axis
    /// turned by this angle about the line through the cutter centre in the cradle plane
    /// at angle q + j + `tilt_axis_offset` (q cradle angle, j swivel).
    pub tilt: f64,
    /// \[inferred\] convention of the tilt axis: 0 or π/2 added to q + j.
    pub tilt_axis_offset: f64,
    /// \[inferred\] read the settings in the convention fitted to the gear (see
    /// `fitted_convention`) rather than literally.
    pub fitted_convention: bool,
}

impl PinionSettings {
    /// The sign convention found by fitting (`tca_fit_pinion_tilt`): of the 128 readings
    /// of the signs of blank offset, sliding base, machine centre to back, cradle and
    /// swivel angles, machine root angle, the ratio of roll and the tilt axis, with the
    /// tilt free, only this one lets the generated pinion touch the gear's mean point in
    /// mesh with the gear's normal (residual 0.018 in mm and 1/10 of normal components,
    /// the next best 0.06, then ≥ 0.18): the left-hand pinion's settings mirrored
    /// (E_m, q, j negated — Table 1 prints them for the mirror image), machine centre to
    /// back measured towards the machine centre, tilt axis at q + j + π/2.
    pub fn in_fitted_convention(&self) -> PinionSettings {
        PinionSettings {
            blank_offset: -self.blank_offset,
            cradle_angle: -self.cradle_angle,
            swivel: -self.swivel,
            machine_center_to_back: -self.machine_center_to_back,
            ..*self
        }
    }
}

/// Which pinion is generated (`tca.pinion_variant`; see the crate docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PinionVariant {
    /// The exact envelope of the gear flank: TE ≡ 0, line contact.
    Conjugate,
    /// Table 1's pinion cutter, tilted and placed to touch the gear at the mean point,
    /// in the gear's own generating motion.
    TiltedFormate,
    /// Table 1's pinion machine settings on a Gleason cradle.
    Machine,
    /// Table 1's pinion with five settings derived by local synthesis (`synthesis.rs`).
    Synthesized,
}

impl PinionVariant {
    /// From its params-file name ("conjugate", "tilted_formate", "machine",
    /// "synthesized"); None for any other.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "conjugate" => Some(Self::Conjugate),
            "tilted_formate" => Some(Self::TiltedFormate),
            "machine" => Some(Self::Machine),
            "synthesized" => Some(Self::Synthesized),
            _ => None,
        }
    }
}

/// Drive: gear convex (inside blade) with pinion concave; coast: gear concave with pinion convex.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TcaFlank {
    /// The flanks in contact in forward drive.
    Drive,
    /// The flanks in contact in coast (reverse torque).
    Coast,
}

/// Everything a TCA run needs (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct TcaParams {
    /// Pinion teeth z₁ \[T1\].
    pub pinion_teeth: u32,
    /// Gear teeth z₂ \[T1\].
    pub gear_teeth: u32,
    /// Hypoid offset E, m \[T1\].
    pub offset: f64,
    /// Gear machine and cutter settings \[T1\].
    pub gear: GearSettings,
    /// Pinion machine and cutter settings \[T1\] and the inferred ones.
    pub pinion: PinionSettings,
    /// Gear blank limits in the axial section.
    pub blank: BlankSection,
    /// Which pinion to generate.
    pub variant: PinionVariant,
    /// Which flank pair to analyse.
    pub flank: TcaFlank,
    /// Relative change of the generating ratio of roll (0 for the nominal pinion).
    pub ratio_perturbation: f64,
    /// Elastic approach δ for the contact ellipse, m.
    pub elastic_approach: f64,
    /// Design targets of the `synthesized` pinion at the mean point.
    pub synthesis: synthesis::SynthesisTargets,
    /// Roll positions per mesh cycle.
    pub roll_positions: usize,
    /// Mesh cycles sampled.
    pub mesh_cycles: usize,
}

/// Why a gear set could not be built or analysed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TcaError {
    /// Parameters out of range; the text says which.
    #[error("tca parameters out of range: {0}")]
    Params(String),
    /// A solver found no solution (mean point, contact, synthesis); the text says where.
    #[error("tca: {0}")]
    NoSolution(String),
}

/// The assembled gear set: both flanks, the axes and a start for the contact solver.
#[derive(Debug, Clone)]
pub struct GearSet {
    /// Pinion teeth z₁.
    pub(crate) z1: u32,
    /// Gear teeth z₂.
    pub(crate) z2: u32,
    /// Pinion axis offset along y of the fixed frame (±E), m.
    pub(crate) offset_y: f64,
    /// The gear flank.
    pub(crate) gear: GearFlank,
    /// The pinion flank's generator.
    pub(crate) pinion: Generator,
    /// Pinion body frame in the fixed frame at φ₁ = 0.
    pub pinion_body: Frame,
    /// Pinion axis with the sense of forward rotation.
    pub pinion_axis: Axis,
    /// Gear axis with the sense of rotation that φ₁ > 0 drives.
    pub gear_axis: Axis,
    /// Gear blank limits.
    pub blank: BlankSection,
    /// Gear mean point parameters (s₂, θ₂).
    pub mean: (f64, f64),
    /// Start of the contact solver: pinion roll and unknowns at the mean-point contact.
    pub seed_phi1: f64,
    /// (s₁, θ₁, ψ₁, s₂, θ₂, φ₂) at that contact.
    pub(crate) seed: Unknowns,
    /// True when the pinion is the exact envelope of the gear (line contact expected).
    pub line_contact: bool,
    /// Which pinion this is.
    pub variant: PinionVariant,
    /// Which flank pair this is.
    pub flank: TcaFlank,
    /// Elastic approach δ for the contact ellipses, m.
    pub(crate) approach: f64,
    /// For the `machine` pinion: how far (scaled: mm and 0.1 of normal components) the
    /// best generated point is from the gear's mean point in mesh; 0 otherwise.
    pub seed_mismatch: f64,
    /// For the `synthesized` pinion: the settings derived and the local mesh met.
    pub synthesis: Option<Box<synthesis::Synthesis>>,
}

impl GearSet {
    /// Angular pitch of the pinion, 2π/z₁, rad.
    pub(crate) fn pinion_pitch(&self) -> f64 {
        2.0 * PI / self.z1 as f64
    }
    /// Angular pitch of the gear, 2π/z₂, rad.
    pub(crate) fn gear_pitch(&self) -> f64 {
        2.0 * PI / self.z2 as f64
    }
    /// Nominal transmission ratio z₂/z₁.
    pub fn ratio(&self) -> f64 {
        self.z2 as f64 / self.z1 as f64
    }
}

/// Solves (s₂, θ₂) of the gear flank point at section coordinates (ξ, η).
fn gear_point_at(gear: &GearFlank, b: &BlankSection, xi: f64, eta: f64, th0: f64) -> Option<(f64, f64)> {
    let mut x = [eta / gear.blade.blade_angle.cos(), th0];
    let res = |x: &[f64; 2]| {
        let (l, r) = BlankSection::axial(&gear.point(x[0], x[1]));
        let (a, e) = b.xi_eta(l, r);
        [a - xi, e - eta]
    };
    for _ in 0..50 {
        let f = res(&x);
        let h = [1e-7, 1e-7];
        let mut j = nalgebra::Matrix2::zeros();
        for c in 0..2 {
            let mut xp = x;
            let mut xm = x;
            xp[c] += h[c];
            xm[c] -= h[c];
            let (fp, fm) = (res(&xp), res(&xm));
            j[(0, c)] = (fp[0] - fm[0]) / (2.0 * h[c]);
            j[(1, c)] = (fp[1] - fm[1]) / (2.0 * h[c]);
        }
        let d = j.try_inverse()? * nalgebra::Vector2::new(f[0], f[1]);
        x[0] -= d[0];
        x[1] -= d[1];
        if d.norm() < 1e-15 {
            break;
        }
    }
    let f = res(&x);
    (f[0].abs() < 1e-12 && f[1].abs() < 1e-12).then_some((x[0], x[1]))
}

/// Tilted pinion cutter touching the gear flank at P (gear body frame) with the pinion's
/// outward normal `n_out` (= −gear outward normal) and its circle tangent to `trace`.
fn tilted_cutter(blade: &Blade, p: &V3, n_out: &V3, trace: &V3, s_p: f64, gear_axis_dir: &V3) -> Frame {
    let sigma = blade.sigma();
    // Pinion outward normal = −σ·n_t  ⇒  n_t = −σ·n_out.
    let nt = -sigma * n_out;
    let t = (trace - nt * trace.dot(&nt)).normalize();
    let pr = nt.cross(&t);
    let (sa, ca) = blade.blade_angle.sin_cos();
    let mut k = sigma * sa * nt + ca * pr;
    let mut ur = ca * nt - sigma * sa * pr;
    // The pinion cutter faces the gear cutter: its axis is against the gear cutter's.
    if k.dot(gear_axis_dir) > 0.0 {
        k = sigma * sa * nt - ca * pr;
        ur = ca * nt + sigma * sa * pr;
    }
    let rho = blade.radius(s_p);
    let origin = p - rho * ur + s_p * ca * k;
    Frame::from_axes(origin, ur, k.cross(&ur), k)
}

/// Builds the gear set for the parameters.
///
/// Both signs of the offset are tried; the one giving the pinion the larger spiral
/// angle is the set (the usual hypoid, pinion enlarged: see the crate docs' frames).
pub fn build(p: &TcaParams) -> Result<GearSet, TcaError> {
    check_counts(p)?;
    if p.variant == PinionVariant::Synthesized {
        return build_synthesized(p);
    }
    let mean = MeanPoint::new(p)?;
    let mut best: Option<(f64, GearSet)> = None;
    for ysign in [1.0, -1.0] {
        let Some((spiral_excess, set)) = mean.candidate(ysign) else { continue };
        if best.as_ref().is_none_or(|(bb, _)| spiral_excess > *bb) {
            best = Some((spiral_excess, set));
        }
    }
    best.map(|b| b.1).ok_or_else(|| TcaError::NoSolution("the gear mean point never comes into mesh".into()))
}

/// The tooth and roll counts `build` needs before anything is solved.
fn check_counts(p: &TcaParams) -> Result<(), TcaError> {
    if p.pinion_teeth == 0 || p.gear_teeth == 0 {
        return Err(TcaError::Params("tooth numbers must be positive".into()));
    }
    if p.roll_positions < 4 || p.mesh_cycles == 0 {
        return Err(TcaError::Params("need ≥ 4 roll positions and ≥ 1 mesh cycle".into()));
    }
    Ok(())
}

/// The gear flank and its mean point: what the candidates of both offset signs in
/// [`build`] share (none of it depends on the sign).
struct MeanPoint<'a> {
    p: &'a TcaParams,
    gear: GearFlank,
    pinion_side: BladeSide,
    /// Gear flank parameters (s₂, θ₂) of the mean point.
    s2m: f64,
    th2m: f64,
    /// The mean point in the gear body frame.
    pm: V3,
    /// The gear flank's lengthwise tangent at the mean point (the tooth trace).
    tt: V3,
    /// The gear's outward normal at the mean point.
    gear_out: V3,
    /// Nominal ratio z₂/z₁.
    ratio: f64,
    gear_axis: Axis,
    /// Distance of the mean point from the gear axis and its azimuth.
    radius: f64,
    az0: f64,
}

impl<'a> MeanPoint<'a> {
    /// The gear flank of `p.flank` and its mean point: the mean section at pitch height
    /// (dedendum above the root).
    fn new(p: &'a TcaParams) -> Result<Self, TcaError> {
        let (gear_side, pinion_side) = match p.flank {
            TcaFlank::Drive => (BladeSide::Inside, BladeSide::Outside),
            TcaFlank::Coast => (BladeSide::Outside, BladeSide::Inside),
        };
        let gear = GearFlank::new(&p.gear, gear_side);
        let b = p.blank;
        let c = gear.cutter.inverse();
        let (l0, r0) = b.l_rho(b.mean_cone_distance, b.dedendum);
        let target = c.point(&V3::new(r0, 0.0, l0));
        let th0 = target.y.atan2(target.x);
        let (s2m, th2m) = gear_point_at(&gear, &b, b.mean_cone_distance, b.dedendum, th0)
            .ok_or_else(|| TcaError::NoSolution("gear mean point not found on the formate flank".into()))?;
        let pm = gear.point(s2m, th2m);
        let (_, tt) = gear.tangents(s2m, th2m);
        Ok(MeanPoint {
            p,
            gear,
            pinion_side,
            s2m,
            th2m,
            pm,
            tt,
            gear_out: gear.normal(th2m),
            ratio: p.gear_teeth as f64 / p.pinion_teeth as f64,
            gear_axis: Axis::new(V3::zeros(), V3::z()),
            radius: (pm.x * pm.x + pm.y * pm.y).sqrt(),
            az0: pm.y.atan2(pm.x),
        })
    }

    /// The gear set with the pinion axis at y = `ysign`·E, the gear turned so that the
    /// mean point is nearest the pinion axis, and how much the pinion's spiral angle
    /// exceeds the gear's there (β₁ − β₂, which picks the sign); None when the mean
    /// point never comes into mesh or no seed is found.
    fn candidate(&self, ysign: f64) -> Option<(f64, GearSet)> {
        let (p, gear) = (self.p, self.gear);
        let e = ysign * p.offset;
        let o1 = V3::new(0.0, e, 0.0);
        let zone = (e / self.radius).clamp(-1.0, 1.0).asin() - self.az0;
        let pz = self.gear_axis.motion(zone).point(&self.pm);
        let a1 = self.pinion_axis(o1, &pz);
        let spiral_excess = self.spiral_excess(e, zone, &pz);
        let pinion_body = Frame::from_axes(o1, V3::z(), -V3::y(), V3::x());
        let m = self.ratio * (1.0 + p.ratio_perturbation);
        let (pinion, line) = self.pinion_generator(a1, pinion_body, m);
        // Seed: the gear angle at which the mean point is in mesh (conjugate motion).
        let conj = self.conjugate_generator(a1, pinion_body, self.ratio);
        let psi = conj.solve_psi(self.s2m, self.th2m, zone)?;
        let (seed, seed_phi1, seed_mismatch) = self.seed(&pinion, &pinion_body, &a1, psi, m)?;
        let set = GearSet {
            z1: p.pinion_teeth,
            z2: p.gear_teeth,
            offset_y: e,
            gear,
            pinion,
            pinion_body,
            pinion_axis: a1,
            gear_axis: self.gear_axis,
            blank: p.blank,
            mean: (self.s2m, self.th2m),
            seed_phi1,
            seed,
            line_contact: line,
            variant: p.variant,
            flank: p.flank,
            approach: p.elastic_approach,
            seed_mismatch,
            synthesis: None,
        };
        Some((spiral_excess, set))
    }

    /// The pinion axis through `o1` along ±x, with the sense whose surface speed at the
    /// zone point `pz` matches the gear's at the nominal ratio.
    fn pinion_axis(&self, o1: V3, pz: &V3) -> Axis {
        let a1 = Axis::new(o1, V3::x());
        let v2 = self.gear_axis.velocity(pz);
        if (self.ratio * a1.velocity(pz) - v2).norm() > (-self.ratio * a1.velocity(pz) - v2).norm() {
            Axis::new(o1, -V3::x())
        } else {
            a1
        }
    }

    /// β₁ − β₂: pinion minus gear spiral angle at the zone point `pz` (offset `e`, gear
    /// turned by `zone`), both measured against the trace (the gear flank's lengthwise
    /// tangent) projected on the pitch plane.
    fn spiral_excess(&self, e: f64, zone: f64, pz: &V3) -> f64 {
        let b = self.p.blank;
        let tau = self.gear_axis.motion(zone).vector(&self.tt).normalize();
        let rh2 = V3::new(pz.x, pz.y, 0.0).normalize();
        let (d2s, d2c) = (b.machine_root_angle.sin(), b.machine_root_angle.cos());
        let g2 = d2s * rh2 + d2c * V3::z();
        let m2 = -d2c * rh2 + d2s * V3::z();
        let tau_p = (tau - m2 * tau.dot(&m2)).normalize();
        let rh1 = V3::new(0.0, pz.y - e, pz.z).normalize();
        let sin_d1 = (d2c * (zone + self.az0).cos()).clamp(-1.0, 1.0);
        let g1 = sin_d1 * rh1 + (1.0 - sin_d1 * sin_d1).sqrt() * V3::x();
        let beta1 = tau_p.dot(&g1).abs().acos();
        let beta2 = tau_p.dot(&g2).abs().acos();
        beta1 - beta2
    }

    /// The gear's own generating motion carrying its cutter, the pinion turning about
    /// `a1` at ratio `m`: the exact envelope of the gear flank.
    fn conjugate_generator(&self, a1: Axis, pinion_body: Frame, m: f64) -> Generator {
        Generator {
            blade: self.gear.blade,
            tool: self.gear.cutter,
            cradle: self.gear_axis,
            work: a1,
            ratio: m,
            work_frame: pinion_body,
            out_sign: -self.gear.blade.out_of_material(),
        }
    }

    /// The pinion flank's generator for `p.variant` (see the crate docs) and whether it
    /// has line contact (the conjugate pinion only).
    fn pinion_generator(&self, a1: Axis, pinion_body: Frame, m: f64) -> (Generator, bool) {
        let (p, b, gear) = (self.p, self.p.blank, self.gear);
        match p.variant {
            PinionVariant::Conjugate => (self.conjugate_generator(a1, pinion_body, m), true),
            PinionVariant::TiltedFormate => {
                let radius = match p.flank {
                    TcaFlank::Drive => p.pinion.point_radius,
                    TcaFlank::Coast => p.pinion.coast_point_radius,
                };
                let blade = Blade { point_radius: radius, blade_angle: p.pinion.blade_angle, side: self.pinion_side };
                let depth = self.s2m * gear.blade.blade_angle.cos();
                let s_p = (b.whole_depth + b.clearance - depth) / blade.blade_angle.cos();
                let kg = gear.cutter.vector(&V3::z());
                let tool = tilted_cutter(&blade, &self.pm, &(-self.gear_out), &self.tt, s_p, &kg);
                let g = Generator {
                    blade,
                    tool,
                    cradle: self.gear_axis,
                    work: a1,
                    ratio: m,
                    work_frame: pinion_body,
                    out_sign: blade.out_of_material(),
                };
                (g, false)
            }
            PinionVariant::Machine | PinionVariant::Synthesized => {
                let mut ps = if p.pinion.fitted_convention { p.pinion.in_fitted_convention() } else { p.pinion };
                // Table 1's pinion settings are the concave (drive) side's; the coast side
                // reuses them with the inferred convex cutter radius (it does not mesh:
                // the coast side needs its own settings, which Table 1 does not give).
                if p.flank == TcaFlank::Coast {
                    ps.point_radius = ps.coast_point_radius;
                }
                let mut g = machine_generator(&ps, self.pinion_side, b.whole_depth);
                g.ratio = ps.ratio_of_roll * (1.0 + p.ratio_perturbation);
                (g, false)
            }
        }
    }

    /// Start of the contact solver at the mean point in mesh (gear angle `psi`): the
    /// unknowns, the pinion roll and, for the machine pinions, how far the best generated
    /// point is from it; None when no generated point is found.
    fn seed(&self, pinion: &Generator, body: &Frame, a1: &Axis, psi: f64, m: f64) -> Option<(Unknowns, f64, f64)> {
        let (s2m, th2m, b) = (self.s2m, self.th2m, self.p.blank);
        match self.p.variant {
            PinionVariant::Conjugate => Some(([s2m, th2m, psi, s2m, th2m, psi], m * psi, 0.0)),
            PinionVariant::TiltedFormate => {
                // The tool touches the gear at P at its θ = 0 with the gear's normal, so P
                // satisfies the meshing equation at the same ψ as in the conjugate motion.
                let s_p = (b.whole_depth + b.clearance - s2m * self.gear.blade.blade_angle.cos())
                    / pinion.blade.blade_angle.cos();
                Some(([s_p, 0.0, psi, s2m, th2m, psi], m * psi, 0.0))
            }
            PinionVariant::Machine | PinionVariant::Synthesized => {
                let motion = self.gear_axis.motion(psi);
                let (x1, phi1, cost) = machine_seed(
                    pinion,
                    body,
                    a1,
                    &motion.point(&self.pm),
                    &motion.vector(&self.gear_out),
                    b.whole_depth,
                )?;
                Some(([x1[0], x1[1], x1[2], s2m, th2m, psi], phi1, cost.sqrt()))
            }
        }
    }
}

/// The `synthesized` pinion: the gear, axes and mean point of the set, the pinion from
/// Table 1's settings (with the fitted tilt and reading) with five of them derived by
/// local synthesis (`synthesis.rs`).
///
/// The coast (convex) side, for which Table 1 gives nothing: the drive side is
/// synthesized first; its settings, with the inferred convex cutter radius, are the
/// start. The cutter is then placed at the coast mean point with the gear's normal
/// (`placement::place_cutter_at_mean`: radial, cradle angle, tilt, swivel, sliding base)
/// and the local synthesis derives tilt, swivel, ratio of roll, sliding base and blank
/// offset for the coast targets. Machine root angle and machine centre to back stay at
/// the drive side's values.
fn build_synthesized(p: &TcaParams) -> Result<GearSet, TcaError> {
    let base_at_m = |flank: TcaFlank| -> Result<GearSet, TcaError> {
        // The base set's mean point is the bearing centre M at `mean_height` above the root.
        let mut q = TcaParams { variant: PinionVariant::Conjugate, ratio_perturbation: 0.0, flank, ..p.clone() };
        q.blank.dedendum = p.synthesis.mean_height;
        let mut base = build(&q)?;
        base.blank.dedendum = p.blank.dedendum;
        Ok(base)
    };
    let converged = |syn: &synthesis::Synthesis, side: &str| -> Result<(), TcaError> {
        if syn.residual > 1e-6 {
            return Err(TcaError::NoSolution(format!(
                "local synthesis of the {side} side did not converge (largest scaled residual {:.2e} after {} iterations)",
                syn.residual, syn.iterations
            )));
        }
        Ok(())
    };
    let drive_base = base_at_m(TcaFlank::Drive)?;
    let (drive, drive_set) =
        synthesis::synthesize(&drive_base, &p.pinion, BladeSide::Outside, &p.synthesis, &synthesis::DEFAULT_DERIVED)?;
    converged(&drive, "drive")?;
    let (syn, mut set) = match p.flank {
        TcaFlank::Drive => (drive, drive_set),
        TcaFlank::Coast => {
            let base = base_at_m(TcaFlank::Coast)?;
            let mut start = drive.settings;
            start.point_radius = p.pinion.coast_point_radius;
            let s_p =
                (base.blank.whole_depth + base.blank.clearance - p.synthesis.mean_height) / start.blade_angle.cos();
            let placed = placement::place_cutter_at_mean(&base, &start, BladeSide::Inside, s_p).ok_or_else(|| {
                TcaError::NoSolution("coast side: no cutter placement touches the coast mean point".into())
            })?;
            let targets = synthesis::SynthesisTargets { path_angle: p.synthesis.coast_path_angle, ..p.synthesis };
            let (mut syn, set) =
                synthesis::synthesize(&base, &placed, BladeSide::Inside, &targets, &synthesis::COAST_DERIVED)?;
            converged(&syn, "coast")?;
            // What the coast side derives, from the drive side's settings: the placement's
            // five and the synthesis's five (three in common).
            syn.start = start;
            syn.derived = synthesis::COAST_ALL_DERIVED.to_vec();
            (syn, set)
        }
    };
    set.pinion.ratio *= 1.0 + p.ratio_perturbation;
    set.synthesis = Some(Box::new(syn));
    Ok(set)
}

/// The generator for settings `ps` (read in the fitted convention when flagged) with the
/// work's sense of rotation of the start (`sense`), so a step can never flip it.
pub fn generator(ps: &PinionSettings, side: BladeSide, whole_depth: f64, sense: Option<f64>) -> Generator {
    let read = if ps.fitted_convention { ps.in_fitted_convention() } else { *ps };
    let mut g = machine_generator(&read, side, whole_depth);
    g.ratio = read.ratio_of_roll;
    if let Some(s) = sense {
        let axis = machine::WorkSetting {
            machine_root_angle: read.machine_root_angle,
            machine_center_to_back: read.machine_center_to_back,
            sliding_base: read.sliding_base,
            blank_offset: read.blank_offset,
        }
        .axis_dir();
        g.work = machine::Axis::new(g.work.origin, s * axis);
    }
    g
}

/// The `machine` pinion: Table 1's settings on a cradle (cutter tilted by `ps.tilt`).
pub fn machine_generator(ps: &PinionSettings, side: BladeSide, whole_depth: f64) -> Generator {
    let blade = Blade { point_radius: ps.point_radius, blade_angle: ps.blade_angle, side };
    let work = WorkSetting {
        machine_root_angle: ps.machine_root_angle,
        machine_center_to_back: ps.machine_center_to_back,
        sliding_base: ps.sliding_base,
        blank_offset: ps.blank_offset,
    };
    let wf = work.work_frame();
    let mut tool = cutter_on_cradle(ps.radial, ps.cradle_angle);
    if ps.tilt != 0.0 {
        let a = ps.cradle_angle + ps.swivel + ps.tilt_axis_offset;
        tool.rot = Axis::new(V3::zeros(), V3::new(a.cos(), a.sin(), 0.0)).rotation(ps.tilt);
    }
    let cradle = Axis::new(V3::zeros(), V3::z());
    // Rolling sense: the work sense whose surface speed best matches the cradle's at the
    // blade's mid-depth points.
    let mut pick = (f64::INFINITY, Axis::new(wf.origin, work.axis_dir()));
    for sense in [1.0, -1.0] {
        let wa = Axis::new(wf.origin, sense * work.axis_dir());
        for i in 0..72 {
            let th = i as f64 * PI / 36.0;
            let q = tool.point(&blade.point(0.5 * whole_depth, th));
            let v = cradle.velocity(&q) - ps.ratio_of_roll * wa.velocity(&q);
            let rel = v.norm() / cradle.velocity(&q).norm();
            if rel < pick.0 {
                pick = (rel, wa);
            }
        }
    }
    Generator {
        blade,
        tool,
        cradle,
        work: pick.1,
        ratio: ps.ratio_of_roll,
        work_frame: wf,
        out_sign: blade.out_of_material(),
    }
}

/// Start for the literal machine-setting pinion: the generated point whose distance from
/// the pinion axis, axial position and normal best match the gear's mean point in mesh.
pub(crate) fn machine_seed(
    g: &Generator,
    body: &Frame,
    a1: &Axis,
    p: &V3,
    n_gear: &V3,
    depth: f64,
) -> Option<([f64; 3], f64, f64)> {
    let cyl = |q: &V3, n: &V3| {
        let r = q - a1.origin;
        let ax = r.dot(&a1.dir);
        let radial = r - a1.dir * ax;
        let rho = radial.norm();
        let er = radial / rho;
        let et = a1.dir.cross(&er);
        (ax, rho, [n.dot(&a1.dir), n.dot(&er), n.dot(&et)], er.z.atan2(er.y))
    };
    let target = cyl(p, &(-n_gear));
    let mut best: Option<(f64, [f64; 3], f64)> = None;
    for i in 0..=40 {
        let psi = -0.8 + 1.6 * i as f64 / 40.0;
        for j in 0..=8 {
            let s = depth * j as f64 / 8.0;
            for k in 0..36 {
                // Every root θ of the meshing equation on this blade circle, not just the
                // first one found (the circle meets the characteristic more than once).
                let Some((t, _)) = g.solve_theta(s, psi, k as f64 * PI / 18.0) else { continue };
                let gp = g.point(s, t, psi);
                let q = body.point(&gp.r);
                let nq = body.vector(&gp.n);
                let c = cyl(&q, &nq);
                let cost = ((c.0 - target.0) / 1e-3).powi(2)
                    + ((c.1 - target.1) / 1e-3).powi(2)
                    + 100.0
                        * ((c.2[0] - target.2[0]).powi(2)
                            + (c.2[1] - target.2[1]).powi(2)
                            + (c.2[2] - target.2[2]).powi(2));
                if best.as_ref().is_none_or(|b| cost < b.0) {
                    // Roll that brings the pinion point to the gear point's azimuth.
                    // Azimuth atan2(z, y) grows with a positive turn about +x.
                    let d = (target.3 - c.3) * a1.dir.x.signum();
                    best = Some((cost, [s, t, psi], d));
                }
            }
        }
    }
    // Gauss–Newton on (s, ψ) from the best grid point: position and normal matched; the
    // grid point stands if a step leaves the surface's solvable region.
    let (cost0, x0, d0) = best?;
    let res = |s: f64, psi: f64, th0: f64| -> Option<([f64; 5], f64, f64)> {
        let (t, _) = g.solve_theta(s, psi, th0)?;
        let gp = g.point(s, t, psi);
        let c = cyl(&body.point(&gp.r), &body.vector(&gp.n));
        let r = [
            (c.0 - target.0) / 1e-3,
            (c.1 - target.1) / 1e-3,
            10.0 * (c.2[0] - target.2[0]),
            10.0 * (c.2[1] - target.2[1]),
            10.0 * (c.2[2] - target.2[2]),
        ];
        Some((r, t, (target.3 - c.3) * a1.dir.x.signum()))
    };
    let mut out = (x0, d0, cost0);
    let (mut s, mut th, mut psi) = (x0[0], x0[1], x0[2]);
    for _ in 0..30 {
        let Some((r0, t0, d)) = res(s, psi, th) else { break };
        th = t0;
        let c = r0.iter().map(|v| v * v).sum::<f64>();
        if c < out.2 {
            out = ([s, th, psi], d, c);
        }
        let h = 1e-7;
        let (Some((rs, _, _)), Some((rp, _, _))) = (res(s + h, psi, th), res(s, psi + h, th)) else { break };
        let mut jm = nalgebra::SMatrix::<f64, 5, 2>::zeros();
        for k in 0..5 {
            jm[(k, 0)] = (rs[k] - r0[k]) / h;
            jm[(k, 1)] = (rp[k] - r0[k]) / h;
        }
        let Ok(dx) = jm.svd(true, true).solve(&nalgebra::SVector::<f64, 5>::from_row_slice(&r0), 1e-12) else { break };
        let sc = (dx[0].abs() / 2e-3).max(dx[1].abs() / 0.05).max(1.0);
        s -= dx[0] / sc;
        psi -= dx[1] / sc;
        if dx.norm() < 1e-12 {
            break;
        }
    }
    Some(out)
}

/// Table 1's settings with the inferred values of the default params file (SI).
// 0.3927 rad is Table 1's gear blade angle as printed, not π/8.
#[allow(clippy::approx_constant)]
pub fn table1_params() -> TcaParams {
    TcaParams {
        pinion_teeth: 10,
        gear_teeth: 43,
        offset: 0.03175,
        gear: GearSettings {
            machine_root_angle: 1.2287,
            machine_center_to_back: 0.00127,
            horizontal: 0.085598,
            vertical: 0.096177,
            blade_angle: 0.3927,
            nominal_radius: 0.1143,
            point_width: 0.00381,
        },
        pinion: PinionSettings {
            blade_angle: 0.3491,
            point_radius: 0.10845,
            radial: 0.118513,
            cradle_angle: 1.0614,
            swivel: -0.7046,
            sliding_base: 0.018242,
            blank_offset: 0.024542,
            machine_root_angle: -0.0226,
            machine_center_to_back: -0.0045847,
            ratio_of_roll: 3.9936,
            coast_point_radius: 0.12015,
            tilt: 0.0,
            tilt_axis_offset: 0.0,
            fitted_convention: false,
        },
        blank: BlankSection {
            machine_root_angle: 1.2287,
            machine_center_to_back: 0.00127,
            mean_cone_distance: 0.15214,
            face_width: 0.048,
            whole_depth: 0.00341 + 0.01042,
            dedendum: 0.01042,
            face_angle: 1.2834,
            clearance: 0.00154,
        },
        variant: PinionVariant::TiltedFormate,
        flank: TcaFlank::Drive,
        ratio_perturbation: 0.0,
        synthesis: synthesis::SynthesisTargets {
            te_amplitude: 8.0 / report::ARCSEC_PER_RAD,
            path_angle: 20f64.to_radians(),
            ellipse_major: 0.010,
            mean_height: 0.5 * (0.00154 + 0.00341 + 0.01042),
            coast_path_angle: (-40f64).to_radians(),
        },
        elastic_approach: 6.35e-6,
        roll_positions: 200,
        mesh_cycles: 2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(variant: PinionVariant, perturb: f64) -> GearSet {
        let mut p = table1_params();
        p.variant = variant;
        p.ratio_perturbation = perturb;
        build(&p).expect("gear set")
    }

    #[test]
    fn tca_generated_points_satisfy_the_meshing_equation() {
        for v in [PinionVariant::Conjugate, PinionVariant::TiltedFormate] {
            let g = set(v, 0.0);
            let base = g.base_sweep().expect("base sweep");
            let (mut worst, mut nerr, mut n, mut fail, mut it_max) = (0.0f64, 0.0f64, 0, 0, 0);
            for c in &base {
                for ds in [-1e-3, 0.0, 1e-3] {
                    for dpsi in [-0.01, 0.0, 0.01] {
                        let (s, psi) = (c.x[0] + ds, c.x[2] + dpsi);
                        let Some((t, it)) = g.pinion.solve_theta(s, psi, c.x[1]) else {
                            fail += 1;
                            continue;
                        };
                        it_max = it_max.max(it);
                        let p = g.pinion.point(s, t, psi);
                        worst = worst.max(p.residual.abs());
                        nerr = nerr.max((p.n.norm() - 1.0).abs());
                        n += 1;
                    }
                }
            }
            eprintln!("{v:?}: {n} generated points, {fail} unsolved, ≤ {it_max} Newton iterations, max |f̂| = {worst:.3e}, max |‖n‖−1| = {nerr:.3e}");
            assert!(worst < 1e-10 && nerr < 1e-12 && fail == 0);
        }
    }

    const T1_TE_TOL_ARCSEC: f64 = 0.1;

    #[test]
    fn tca_conjugate_pinion_has_no_transmission_error_and_line_contact() {
        let g = set(PinionVariant::Conjugate, 0.0);
        let r = g.run(200, 1, None, false).expect("tca");
        eprintln!(
            "conjugate: TE p-p {:.3e} arcsec over {} positions, ratio {:.12}, iterations ≤ {} (mean {:.2}), failures {}",
            r.unloaded_te_pp_arcsec, r.cycle.len(), r.transmission_ratio, r.iterations_max, r.iterations_mean, r.failures_inside
        );
        assert!(r.unloaded_te_pp_arcsec < T1_TE_TOL_ARCSEC, "TE {}", r.unloaded_te_pp_arcsec);
        assert!(r.cycle.iter().all(|c| c.te.is_some()), "a roll position without contact");
        // Line contact: at the mean roll, points at three depths of the gear flank are in
        // contact at one and the same gear angle.
        let depth = g.blank.whole_depth;
        let mut phis = vec![];
        let mut pts = vec![];
        for f in [0.3, 0.5, 0.8] {
            let mut x = g.seed;
            x[3] = f * depth / g.gear.blade.blade_angle.cos();
            x[0] = x[3];
            let c = g.solve_contact(0, g.seed_phi1, &x, Some(x[3])).expect("line point");
            phis.push(c.x[5]);
            pts.push(c.point);
        }
        let spread = phis.iter().fold(0.0f64, |m, p| m.max((p - phis[0]).abs()));
        let span = (pts[2] - pts[0]).norm();
        eprintln!("conjugate: contact line at the mean roll spans {:.2} mm, φ₂ spread {:.2e} rad", span * 1e3, spread);
        assert!(spread < 1e-11 && span > 3e-3);
        let e =
            g.ellipse_at(&g.solve_contact(0, g.seed_phi1, &g.seed, Some(g.mean.0)).expect("mean")).expect("ellipse");
        eprintln!("conjugate: relative curvatures {:?} 1/m (one must vanish)", e.curvatures);
        assert!(e.curvatures[0].abs() < 1e-3);
    }

    #[test]
    fn tca_ratio_of_roll_change_tilts_te_as_predicted() {
        // A pinion generated by the gear flank at ratio m' = m(1 + ε) is conjugate to the
        // gear for φ₂ = φ₁/m'. Meshed (ratio m) each pair keeps line contact and its TE is
        // linear, dTE/dφ₁ = 1/m' − 1/m, the envelope a sawtooth of p-p |1/m' − 1/m|·2π/z₁.
        for eps in [1e-3, -1e-3] {
            let g = set(PinionVariant::Conjugate, eps);
            let m = g.ratio();
            let expected = 1.0 / (m * (1.0 + eps)) - 1.0 / m;
            let base = g.base_sweep().expect("sweep");
            let pts: Vec<(f64, f64)> = base.iter().map(|c| (c.phi1, c.x[5] - c.phi1 / m)).collect();
            let n = pts.len() as f64;
            let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
            let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
            let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
            let slope = sxy / sxx;
            let r = g.run_with_base(&base, 200, 2, None, false).expect("tca");
            // Periodic with the mesh period, here with a TE that is not zero.
            let worst =
                (0..=200).filter_map(|j| Some((r.cycle[j].te? - r.cycle[j + 200].te?).abs())).fold(0.0f64, f64::max);
            assert!(worst * report::ARCSEC_PER_RAD < 1e-6, "periodicity {worst}");
            assert!((r.transmission_ratio - m).abs() < 1e-9 * m, "cycle-mean ratio {}", r.transmission_ratio);
            let pp_expected = expected.abs() * g.pinion_pitch() * 199.0 / 200.0 * report::ARCSEC_PER_RAD;
            eprintln!(
                "ε = {eps:+e}: TE slope expected {expected:.6e}, measured {slope:.6e} rad/rad; p-p expected {pp_expected:.4} (sampled), measured {:.4} arcsec",
                r.unloaded_te_pp_arcsec
            );
            eprintln!(
                "ε = {eps:+e}: |TE(φ₁ + 2π/z₁) − TE(φ₁)| ≤ {:.2e} arcsec, cycle-mean ratio {:.12}",
                worst * report::ARCSEC_PER_RAD,
                r.transmission_ratio
            );
            assert!((slope - expected).abs() < 1e-6 * expected.abs());
            assert!((r.unloaded_te_pp_arcsec - pp_expected).abs() < 1e-3 * pp_expected);
        }
    }

    #[test]
    fn tca_table1_set_contact_converges_and_is_periodic() {
        let g = set(PinionVariant::TiltedFormate, 0.0);
        let geo =
            hypoid_model::geometry::mean_point_mesh(&hypoid_model::geometry::GearBlank::default()).expect("geometry");
        let r = g.run(200, 2, Some(&geo), true).expect("tca");
        let t = g.pinion_pitch();
        eprintln!(
            "Table 1 set (tilted formate): TE p-p {:.3e} arcsec, ratio {:.12} (43/10 = 4.3), iterations ≤ {} (mean {:.2}), failures inside {}, \
             meshing residual ≤ {:.1e}, |‖n‖−1| ≤ {:.1e}, path {:.2} mm at {:.1}° to the root line, transitions at {:?}, edge contacts {}",
            r.unloaded_te_pp_arcsec, r.transmission_ratio, r.iterations_max, r.iterations_mean, r.failures_inside,
            r.max_meshing_residual, r.max_normal_error, r.path_length * 1e3, r.path_angle_deg, r.transitions, r.edge_contacts.len()
        );
        if let (Some(m), Some(e)) = (&r.mean, &r.ellipse_at_mean) {
            eprintln!(
                "mean point: gear spiral {:.3}° (today {:.3}°), pinion spiral {:.3}° (today {:.3}°), pressure {:.3}° (today {:.3}°), λ1 {:.3} mm (today {:.3}), λ2 {:.3} mm (today {:.3}); ellipse {:.2} × {:.3} mm",
                m.gear_spiral_angle.to_degrees(), m.today_gear_spiral_angle.to_degrees(), m.pinion_spiral_angle.to_degrees(),
                m.today_pinion_spiral_angle.to_degrees(), m.pressure_angle.to_degrees(), m.today_pressure_angle.to_degrees(),
                m.lambda1 * 1e3, m.today_lambda1 * 1e3, m.lambda2 * 1e3, m.today_lambda2 * 1e3,
                2e3 * e.semi_axes[0], 2e3 * e.semi_axes[1]
            );
        }
        assert_eq!(r.failures_inside, 0);
        assert!(r.max_meshing_residual < 1e-10 && r.max_normal_error < 1e-12);
        assert!((r.transmission_ratio - 4.3).abs() < 1e-9 * 4.3, "{}", r.transmission_ratio);
        // Every roll position has a contact inside the working flank.
        assert!(r.cycle.iter().all(|c| c.contact.is_some_and(|p| p.edge.is_none())));
        // Periodic with the mesh period: position j and j + 200 are one pitch apart.
        let mut worst = 0.0f64;
        for j in 0..=200 {
            let (a, b) = (&r.cycle[j], &r.cycle[j + 200]);
            assert!((b.phi1 - a.phi1 - t).abs() < 1e-12);
            if let (Some(x), Some(y)) = (a.te, b.te) {
                worst = worst.max((x - y).abs());
            }
        }
        eprintln!("TE periodicity: |TE(φ₁ + 2π/z₁) − TE(φ₁)| ≤ {:.2e} arcsec", worst * report::ARCSEC_PER_RAD);
        assert!(worst * report::ARCSEC_PER_RAD < 1e-6);
    }

    #[test]
    fn tca_table1_machine_pinion_with_the_fitted_tilt() {
        // Table 1's pinion settings in the fitted sign convention with the fitted tilt
        // (the defaults of the params file): measured, not tuned.
        let mut p = table1_params();
        p.variant = PinionVariant::Machine;
        p.pinion.fitted_convention = true;
        p.pinion.tilt = 0.23864;
        p.pinion.tilt_axis_offset = std::f64::consts::FRAC_PI_2;
        let g = build(&p).expect("gear set");
        eprintln!("machine pinion: seed mismatch {:.4}, generating ratio {}", g.seed_mismatch, g.pinion.ratio);
        let geo =
            hypoid_model::geometry::mean_point_mesh(&hypoid_model::geometry::GearBlank::default()).expect("geometry");
        let r = g.run(200, 2, Some(&geo), true).expect("tca");
        let inside = r.cycle.iter().filter(|c| c.contact.is_some()).count();
        eprintln!(
            "machine pinion: TE p-p {:.4} arcsec, ratio {:.12}, {} of {} positions in contact, iterations ≤ {} (mean {:.2}), failures inside {}, \
             path {:.2} mm at {:.1}° to the root line, transitions {:?}, edge contacts {}, |f̂| ≤ {:.1e}",
            r.unloaded_te_pp_arcsec, r.transmission_ratio, inside, r.cycle.len(), r.iterations_max, r.iterations_mean,
            r.failures_inside, r.path_length * 1e3, r.path_angle_deg, r.transitions, r.edge_contacts.len(), r.max_meshing_residual
        );
        for c in r.cycle.iter().step_by(20) {
            eprintln!(
                "  φ1 {:+.4} TE {:?} pair {:?} ξ,η {:?} edge {:?}",
                c.phi1,
                c.te.map(|t| t * report::ARCSEC_PER_RAD),
                c.contact.map(|p| p.pair),
                c.contact.map(|p| (p.xi * 1e3, p.eta * 1e3)),
                c.edge_contact
            );
        }
        if let (Some(m), Some(e)) = (&r.mean, &r.ellipse_at_mean) {
            eprintln!("  mean: pinion spiral {:.3}°, gear spiral {:.3}°, pressure {:.3}°, λ1 {:.3} mm, λ2 {:.3} mm; ellipse {:.2} × {:.3} mm",
                m.pinion_spiral_angle.to_degrees(), m.gear_spiral_angle.to_degrees(), m.pressure_angle.to_degrees(), m.lambda1 * 1e3, m.lambda2 * 1e3, 2e3 * e.semi_axes[0], 2e3 * e.semi_axes[1]);
        }
        assert!(g.seed_mismatch < 0.05);
        assert!(r.max_meshing_residual < 1e-10 && r.max_normal_error < 1e-12);
        assert_eq!(r.failures_inside, 0);
        assert!((r.transmission_ratio - 4.3).abs() < 1e-9 * 4.3, "{}", r.transmission_ratio);
        let worst =
            (0..=200).filter_map(|j| Some((r.cycle[j].te? - r.cycle[j + 200].te?).abs())).fold(0.0f64, f64::max);
        eprintln!("  TE periodicity ≤ {:.2e} arcsec", worst * report::ARCSEC_PER_RAD);
        assert!(worst * report::ARCSEC_PER_RAD < 1e-6);
        // Not asserted, reported: whether the path stays inside the working flank.
        let outside = r.cycle.iter().filter(|c| c.edge_contact.is_some()).count();
        eprintln!("  {outside} of {} positions have an edge ahead of the interior contact", r.cycle.len());
    }

    #[test]
    fn tca_table1_machine_settings_read_literally() {
        // Table 1's pinion settings on an untilted cradle, under each of the 64 sign and
        // ratio conventions: how close the generated pinion comes to the gear's mean point
        // in mesh (scaled distance, see `machine_seed`). Reported, and the search must run.
        let mut best = f64::INFINITY;
        let mut built = 0;
        for flags in 0..64u32 {
            let mut p = table1_params();
            p.variant = PinionVariant::Machine;
            let f = |b: u32| if flags & (1 << b) != 0 { -1.0 } else { 1.0 };
            p.pinion.blank_offset *= f(0);
            p.pinion.sliding_base *= f(1);
            p.pinion.machine_center_to_back *= f(2);
            p.pinion.cradle_angle *= f(3);
            p.pinion.machine_root_angle *= f(4);
            if flags & 32 != 0 {
                p.pinion.ratio_of_roll = 1.0 / p.pinion.ratio_of_roll;
            }
            if let Ok(g) = build(&p) {
                built += 1;
                best = best.min(g.seed_mismatch);
            }
        }
        eprintln!("literal Table 1 pinion settings: {built} of 64 conventions built, best mismatch {best:.3} (0 = meshes at the mean point)");
        assert!(built > 0 && best.is_finite());
    }
}
