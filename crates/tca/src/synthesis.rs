//! Local synthesis of the generated pinion: machine settings that give, at the gear's
//! mean point M, a chosen mesh to second order.
//!
//! Litvin's approach (Litvin & Zhang, NASA CR-4342, 1991; Litvin & Fuentes, *Gear
//! Geometry and Applied Theory*, 2nd ed., 2004, the chapter on face-milled spiral bevel
//! gears; Argyris, Fuentes & Litvin, CMAME 191 (2002); Litvin, Fuentes & Hayasaka, Mech.
//! Mach. Theory 41 (2006)): the gear is given; at the mean point M of the gear flank the
//! pinion must
//!
//! 1. touch the gear at M with the gear's normal (first order: position and normal), at
//!    the gear angle φ₂* at which M is in mesh at the nominal ratio, so that the ratio at
//!    M is exactly m₂₁ = z₁/z₂ (n·v⁽¹²⁾ = 0 there, λ₂/λ₁ = z₂/z₁);
//! 2. give three second-order quantities chosen by the designer: the second derivative
//!    of the transmission function at M (the predesigned parabolic TE), the direction of
//!    the path of contact at M, and the length of the contact ellipse's major axis for
//!    the elastic approach δ.
//!
//! These are 2 + 3 conditions on the pinion's machine settings (the pinion's phase φ₁*
//! and its surface coordinates at M are free). Litvin solves the second-order part in
//! closed form: the pinion's principal curvatures and directions at M from the three
//! design quantities, then the machine-tool settings from the curvatures through the
//! relations between the curvatures of the tool and of the generated surface. **We do
//! not do that**: the curvature relations of a tilted-cutter cradle machine were not
//! available to us in a text we could check. Instead the five conditions are evaluated
//! on the generated surfaces themselves, with the same TCA that analyses the result
//! (M's contact from r₁ = r₂ and n₁ = −n₂; TE″ and the path direction from contacts at
//! φ₁* ± h; the ellipse from the relative normal curvature at M, `ellipse.rs`), and solved
//! by Gauss–Newton for five chosen machine settings, the others kept at Table 1's
//! values. The conditions are the same; the route to them is numerical. The curvature
//! condition is imposed as k_a = 8δ/(2a)² (the relative principal curvature that gives
//! the major axis 2a, `ellipse.rs`), which stays finite where the ellipse does not.
//!
//! The coast side (Table 1 gives no settings for it) first needs a pinion that touches
//! its mean point at all: [`super::placement::place_cutter_at_mean`] puts the cutter
//! cone through M with the gear's normal where the generation's equation of meshing
//! holds, and reads the radial,
//! cradle angle, tilt, swivel and sliding base off it; the local synthesis then starts
//! there (`tca::build_synthesized`).
//!
//! Continuation: the targets are reached from the start settings' own local mesh in
//! steps (the start, Table 1 with the fitted tilt, has the opposite TE curvature and a
//! ratio slope at M), each step a few Gauss–Newton iterations through an SVD.
//!
//! Citations: the three second-order design quantities (path direction, major axis of
//! the ellipse, second derivative of the TE at the mean point) are the ones named in the
//! local-synthesis literature we could read in excerpt (e.g. Inverse Problems in Science
//! and Engineering 22 (2014) 214–234, abstract: "the directional angle, the magnitude of
//! major axis of contact ellipse and the second derivative of transmission errors at the
//! mean contact point"). Litvin's chapter, section and equation numbers are **from
//! memory and not checked**: none of those texts was readable here.

use super::contact::{Contact, Unknowns};
use super::cutter::BladeSide;
use super::generator;
use super::machine::V3;
use super::pinion_surface::Generator;

use super::{GearSet, PinionSettings, PinionVariant, TcaError};

/// The designer's choices at the mean point (SI).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SynthesisTargets {
    /// Predesigned unloaded TE amplitude over one mesh cycle, rad: the parabola's depth
    /// at the pair transitions φ₁* ± π/z₁, so TE″ = 8·A/T² with T = 2π/z₁.
    pub te_amplitude: f64,
    /// Direction of the path of contact at M on the projected gear tooth, rad, from the
    /// root line towards the top, toe → heel (the convention of `path_angle_deg`).
    pub path_angle: f64,
    /// Major axis 2a of the contact ellipse at M for the elastic approach, m.
    pub ellipse_major: f64,
    /// Height of M (the bearing's centre) above the gear root line at the mean section,
    /// m: the pitch height is the gear dedendum, high on this gear's flank (addendum
    /// 3.41 mm of 13.83 mm), so the middle of the working depth is offered instead.
    pub mean_height: f64,
    /// Path direction at the coast mean point, rad (the coast side's own target).
    pub coast_path_angle: f64,
}

/// A machine setting the synthesis may change.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Setting {
    /// Cutter tilt, rad.
    Tilt,
    /// Swivel angle j, rad.
    Swivel,
    /// Radial setting S_r, m.
    Radial,
    /// Cradle angle q, rad.
    CradleAngle,
    /// Ratio of roll (dimensionless).
    RatioOfRoll,
    /// Sliding base ΔB, m.
    SlidingBase,
    /// Blank offset E_m, m.
    BlankOffset,
    /// Machine root angle γ_m, rad.
    MachineRootAngle,
    /// Machine centre to back ΔA, m.
    MachineCenterToBack,
}

impl Setting {
    /// Every setting, in declaration order (for the tests).
    #[cfg(test)]
    pub(crate) const ALL: [Setting; 9] = [
        Setting::Tilt,
        Setting::Swivel,
        Setting::Radial,
        Setting::CradleAngle,
        Setting::RatioOfRoll,
        Setting::SlidingBase,
        Setting::BlankOffset,
        Setting::MachineRootAngle,
        Setting::MachineCenterToBack,
    ];
    /// This setting's value in `p` (SI).
    pub fn get(self, p: &PinionSettings) -> f64 {
        match self {
            Setting::Tilt => p.tilt,
            Setting::Swivel => p.swivel,
            Setting::Radial => p.radial,
            Setting::CradleAngle => p.cradle_angle,
            Setting::RatioOfRoll => p.ratio_of_roll,
            Setting::SlidingBase => p.sliding_base,
            Setting::BlankOffset => p.blank_offset,
            Setting::MachineRootAngle => p.machine_root_angle,
            Setting::MachineCenterToBack => p.machine_center_to_back,
        }
    }
    /// Sets this setting in `p` to `v` (SI).
    pub(crate) fn set(self, p: &mut PinionSettings, v: f64) {
        match self {
            Setting::Tilt => p.tilt = v,
            Setting::Swivel => p.swivel = v,
            Setting::Radial => p.radial = v,
            Setting::CradleAngle => p.cradle_angle = v,
            Setting::RatioOfRoll => p.ratio_of_roll = v,
            Setting::SlidingBase => p.sliding_base = v,
            Setting::BlankOffset => p.blank_offset = v,
            Setting::MachineRootAngle => p.machine_root_angle = v,
            Setting::MachineCenterToBack => p.machine_center_to_back = v,
        }
    }
    /// Scale of the unknown (rad, m or –): steps and the trust region are in these units.
    fn scale(self) -> f64 {
        match self {
            Setting::Radial | Setting::SlidingBase | Setting::BlankOffset | Setting::MachineCenterToBack => 1e-3,
            _ => 1e-2,
        }
    }
    /// Its name as a field of [`PinionSettings`] (and a `tca.pinion.*` key).
    pub fn name(self) -> &'static str {
        match self {
            Setting::Tilt => "tilt",
            Setting::Swivel => "swivel",
            Setting::Radial => "radial",
            Setting::CradleAngle => "cradle_angle",
            Setting::RatioOfRoll => "ratio_of_roll",
            Setting::SlidingBase => "sliding_base",
            Setting::BlankOffset => "blank_offset",
            Setting::MachineRootAngle => "machine_root_angle",
            Setting::MachineCenterToBack => "machine_center_to_back",
        }
    }
}

/// The settings the synthesis derives by default (the others stay at Table 1's values):
/// the cutter-axis orientation (tilt, swivel) places the cutter's normal on the gear's at
/// M; the ratio of roll, sliding base and machine centre to back set the generated
/// surface's curvature there.
pub const DEFAULT_DERIVED: [Setting; 5] =
    [Setting::Tilt, Setting::Swivel, Setting::RatioOfRoll, Setting::SlidingBase, Setting::MachineCenterToBack];

/// The settings the coast side's synthesis derives (after the cutter placement).
pub const COAST_DERIVED: [Setting; 5] =
    [Setting::Tilt, Setting::Swivel, Setting::RatioOfRoll, Setting::SlidingBase, Setting::BlankOffset];

/// Every setting the coast side changes from the drive side's: placement and synthesis.
pub const COAST_ALL_DERIVED: [Setting; 7] = [
    Setting::Radial,
    Setting::CradleAngle,
    Setting::Tilt,
    Setting::Swivel,
    Setting::SlidingBase,
    Setting::RatioOfRoll,
    Setting::BlankOffset,
];

/// The pinion's local mesh at the mean point, as the TCA measures it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LocalMesh {
    /// Pinion roll φ₁* at which the pinion passes through M at the gear angle φ₂*.
    pub phi1: f64,
    /// (s₁, θ₁, ψ₁) of the pinion point at M.
    pub pinion_at_m: [f64; 3],
    /// n₁ + n₂ at M in a tangent basis (0 when the normals agree).
    pub normal_mismatch: [f64; 2],
    /// d²TE/dφ₁² of the pair at φ₁*, rad/rad².
    pub te2: f64,
    /// dTE/dφ₁ at φ₁* (0 when the ratio at M is z₁/z₂).
    pub te1: f64,
    /// Path direction on the projected gear tooth at M, rad.
    pub path_angle: f64,
    /// Smaller relative principal curvature at the contact at φ₁*, 1/m.
    pub curvature: f64,
}

/// The result: settings, which were derived, the local mesh met, and the solve.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Synthesis {
    /// The pinion settings found.
    pub settings: PinionSettings,
    /// The settings the synthesis started from.
    pub start: PinionSettings,
    /// The settings it changed.
    pub derived: Vec<Setting>,
    /// The targets it met.
    pub targets: SynthesisTargets,
    /// TE″ required at M, rad/rad² (sign from which way the pairs' envelope is taken).
    pub te2_target: f64,
    /// The local mesh at M with the settings found.
    pub local: LocalMesh,
    /// Largest scaled residual of the five conditions at the end.
    pub residual: f64,
    /// Gauss–Newton iterations taken, over all continuation steps.
    pub iterations: usize,
}

/// Roll step for the second-order quantities, rad of pinion roll.
const H: f64 = 0.02;

fn work_sense(g: &Generator, ps: &PinionSettings) -> f64 {
    let read = if ps.fitted_convention { ps.in_fitted_convention() } else { *ps };
    let (s, c) = read.machine_root_angle.sin_cos();
    g.work.dir.dot(&V3::new(c, 0.0, s)).signum()
}

impl GearSet {
    /// This set with another pinion generator (seed unchanged).
    pub fn with_pinion(&self, g: Generator, variant: PinionVariant) -> GearSet {
        GearSet { pinion: g, variant, line_contact: false, ..self.clone() }
    }
    /// The gear's mean point M and its outward normal in the fixed frame at φ₂*.
    pub fn mean_point_fixed(&self) -> (V3, V3) {
        let (p, n, _, _) = self.gear_fixed(0, self.seed[5], self.mean.0, self.mean.1);
        (p, n)
    }
    /// Solves the pinion point at M: (s₁, θ₁, ψ₁, φ₁) with r₁ = M and f = 0 from `y0`.
    pub fn pinion_through_mean(&self, y0: [f64; 4]) -> Option<([f64; 4], [f64; 2])> {
        let (pm, nm) = self.mean_point_fixed();
        let res = |y: &[f64; 4]| -> [f64; 4] {
            let (p, _, f) = self.pinion_fixed(0, y[3], y[0], y[1], y[2]);
            let d = (p - pm) / 1e-3;
            [d.x, d.y, d.z, f]
        };
        let mut y = y0;
        let mut done = false;
        for _ in 0..40 {
            let r0 = res(&y);
            let mut j = nalgebra::Matrix4::<f64>::zeros();
            for c in 0..4 {
                let (mut yp, mut ym) = (y, y);
                yp[c] += 1e-7;
                ym[c] -= 1e-7;
                let (rp, rm) = (res(&yp), res(&ym));
                for r in 0..4 {
                    j[(r, c)] = (rp[r] - rm[r]) / 2e-7;
                }
            }
            let dy = j.lu().solve(&nalgebra::Vector4::from_row_slice(&r0))?;
            let sc = (dy[0].abs() / 3e-3).max(dy[1].abs() / 0.1).max(dy[2].abs() / 0.1).max(dy[3].abs() / 0.1).max(1.0);
            for c in 0..4 {
                y[c] -= dy[c] / sc;
            }
            if sc == 1.0 && dy.amax() < 1e-14 {
                done = true;
                break;
            }
        }
        let r = res(&y);
        if !(done || r.iter().all(|v| v.abs() < 1e-11)) || r.iter().any(|v| v.abs() > 1e-9) {
            return None;
        }
        let (_, n1, _) = self.pinion_fixed(0, y[3], y[0], y[1], y[2]);
        let (e1, e2) = super::ellipse::tangent_basis(&nm);
        let d = n1 + nm;
        Some((y, [d.dot(&e1), d.dot(&e2)]))
    }
    /// The local mesh at M of this set's pinion, from the pinion point at M near `y0`.
    pub fn local_mesh(&self, y0: [f64; 4]) -> Option<(LocalMesh, GearSet)> {
        let (y, mismatch) = self.pinion_through_mean(y0)?;
        let mut set = self.clone();
        set.seed = [y[0], y[1], y[2], self.mean.0, self.mean.1, self.seed[5]];
        set.seed_phi1 = y[3];
        let c0 = set.solve_contact(0, y[3], &set.seed, None)?;
        let cp = set.solve_contact(0, y[3] + H, &c0.x, None)?;
        let cm = set.solve_contact(0, y[3] - H, &c0.x, None)?;
        let m = set.ratio();
        let te = |c: &Contact| c.x[5] - c.phi1 / m;
        let te2 = (te(&cp) - 2.0 * te(&c0) + te(&cm)) / (H * H);
        let te1 = (te(&cp) - te(&cm)) / (2.0 * H);
        let (pp, pm) = (set.path_point(&cp), set.path_point(&cm));
        let (dx, de) = (pp.xi - pm.xi, pp.eta - pm.eta);
        let path_angle = if dx >= 0.0 { de.atan2(dx) } else { (-de).atan2(-dx) };
        let e = set.ellipse_at(&c0)?;
        set.seed_mismatch = (mismatch[0].powi(2) + mismatch[1].powi(2)).sqrt();
        Some((
            LocalMesh {
                phi1: y[3],
                pinion_at_m: [y[0], y[1], y[2]],
                normal_mismatch: mismatch,
                te2,
                te1,
                path_angle,
                curvature: e.curvatures[0],
            },
            set,
        ))
    }
}

/// TE″ at M for the targets: positive when the gear's position is the least advanced
/// pair contact (each pair's parabola then opens upwards, away from the envelope).
pub fn te2_target(set: &GearSet, t: &SynthesisTargets) -> f64 {
    let period = set.pinion_pitch();
    let (p, n) = set.mean_point_fixed();
    let closes = set.gear_axis.velocity(&p).dot(&n) > 0.0;
    let mag = 8.0 * t.te_amplitude / (period * period);
    if closes {
        mag
    } else {
        -mag
    }
}

/// Relative curvature that gives the major axis 2a for the approach δ: a = √(2δ/k).
pub fn curvature_target(t: &SynthesisTargets, approach: f64) -> f64 {
    8.0 * approach / (t.ellipse_major * t.ellipse_major)
}

fn residuals(l: &LocalMesh, goal: &[f64; 5], scales: &[f64; 5]) -> [f64; 5] {
    let v = [l.normal_mismatch[0], l.normal_mismatch[1], l.te2, l.path_angle, l.curvature];
    std::array::from_fn(|i| (v[i] - goal[i]) / scales[i])
}

/// Synthesizes the pinion for `base` (a set whose gear, axes and mean point are used;
/// its pinion is replaced) from the settings `start`, changing the settings `derived`.
pub fn synthesize(
    base: &GearSet,
    start: &PinionSettings,
    side: BladeSide,
    targets: &SynthesisTargets,
    derived: &[Setting],
) -> Result<(Synthesis, GearSet), TcaError> {
    if derived.is_empty() {
        return Err(TcaError::Params("synthesis needs at least one derived setting".into()));
    }
    let depth = base.blank.whole_depth;
    let g0 = generator(start, side, depth, None);
    let sense = work_sense(&g0, start);
    let set0 = base.with_pinion(g0, PinionVariant::Synthesized);
    // Start of the pinion point at M: the grid search of the machine pinion.
    let (pm, nm) = base.mean_point_fixed();
    let (x1, phi1, _) = super::machine_seed(&set0.pinion, &set0.pinion_body, &set0.pinion_axis, &pm, &nm, depth)
        .ok_or_else(|| {
            TcaError::NoSolution("synthesis: the start pinion has no generated point near the mean point".into())
        })?;
    let eval = |ps: &PinionSettings, y0: [f64; 4]| -> Option<(LocalMesh, GearSet)> {
        base.with_pinion(generator(ps, side, depth, Some(sense)), PinionVariant::Synthesized).local_mesh(y0)
    };
    let (l0, _) = eval(start, [x1[0], x1[1], x1[2], phi1])
        .ok_or_else(|| TcaError::NoSolution("synthesis: no contact of the start pinion at the mean point".into()))?;
    let te2 = te2_target(base, targets);
    let k = curvature_target(targets, base.approach);
    let goal = [0.0, 0.0, te2, targets.path_angle, k];
    let scales = [0.1, 0.1, te2.abs(), 0.1, k];
    let begin = [l0.normal_mismatch[0], l0.normal_mismatch[1], l0.te2, l0.path_angle, l0.curvature];
    let mut ps = *start;
    let mut local = l0;
    let mut iterations = 0;
    const STEPS: usize = 12;
    for step in 1..=STEPS {
        let w = step as f64 / STEPS as f64;
        let g: [f64; 5] = std::array::from_fn(|i| begin[i] + w * (goal[i] - begin[i]));
        let max_it = if step == STEPS { 40 } else { 10 };
        for _ in 0..max_it {
            iterations += 1;
            let y0 = [local.pinion_at_m[0], local.pinion_at_m[1], local.pinion_at_m[2], local.phi1];
            let r0 = residuals(&local, &g, &scales);
            let rn = r0.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if rn < if step == STEPS { 1e-9 } else { 1e-4 } {
                break;
            }
            let mut jm = nalgebra::DMatrix::<f64>::zeros(5, derived.len());
            for (c, s) in derived.iter().enumerate() {
                let mut q = ps;
                let hstep = 1e-4 * s.scale();
                s.set(&mut q, s.get(&ps) + hstep);
                let (lq, _) = eval(&q, y0).ok_or_else(|| {
                    TcaError::NoSolution(format!("synthesis: no local mesh after a step in {}", s.name()))
                })?;
                let rq = residuals(&lq, &g, &scales);
                for r in 0..5 {
                    jm[(r, c)] = (rq[r] - r0[r]) / 1e-4;
                }
            }
            let dz = jm
                .svd(true, true)
                .solve(&nalgebra::DVector::from_row_slice(&r0), 1e-12)
                .map_err(|e| TcaError::NoSolution(format!("synthesis: {e}")))?;
            // Trust region of 5 scale units, then halving until the residual drops.
            let mut lam = 1.0f64.min(5.0 / dz.amax().max(1e-300));
            let mut accepted = false;
            for _ in 0..12 {
                let mut q = ps;
                for (c, s) in derived.iter().enumerate() {
                    s.set(&mut q, s.get(&ps) - lam * dz[c] * s.scale());
                }
                if let Some((lq, _)) = eval(&q, y0) {
                    let rq = residuals(&lq, &g, &scales);
                    if rq.iter().fold(0.0f64, |m, v| m.max(v.abs())) < rn {
                        ps = q;
                        local = lq;
                        accepted = true;
                        break;
                    }
                }
                lam *= 0.5;
            }
            if !accepted {
                break;
            }
        }
    }
    let y0 = [local.pinion_at_m[0], local.pinion_at_m[1], local.pinion_at_m[2], local.phi1];
    let (local, set) = eval(&ps, y0).ok_or_else(|| TcaError::NoSolution("synthesis: final local mesh".into()))?;
    let r = residuals(&local, &goal, &scales);
    let residual = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    Ok((
        Synthesis {
            settings: ps,
            start: *start,
            derived: derived.to_vec(),
            targets: *targets,
            te2_target: te2,
            local,
            residual,
            iterations,
        },
        set,
    ))
}

/// The pinion's unknowns at M for a contact start.
pub fn seed_of(local: &LocalMesh, set: &GearSet) -> Unknowns {
    [local.pinion_at_m[0], local.pinion_at_m[1], local.pinion_at_m[2], set.mean.0, set.mean.1, set.seed[5]]
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::placement::place_cutter_at_mean;
    use crate::{build, report::ARCSEC_PER_RAD, table1_params, TcaFlank, TcaParams};

    /// Table 1 with the fitted tilt and reading of the params file (the start).
    pub(crate) fn fitted_table1(variant: PinionVariant, flank: TcaFlank) -> TcaParams {
        let mut p = table1_params();
        p.variant = variant;
        p.flank = flank;
        p.pinion.tilt = 0.23864;
        p.pinion.tilt_axis_offset = std::f64::consts::FRAC_PI_2;
        p.pinion.fitted_convention = true;
        p
    }

    fn synthesized() -> GearSet {
        build(&fitted_table1(PinionVariant::Synthesized, TcaFlank::Drive)).expect("synthesized pinion")
    }

    #[test]
    fn tca_synthesized_pinion_meets_its_local_design() {
        let set = synthesized();
        let syn = set.synthesis.as_deref().expect("synthesis record");
        let l = &syn.local;
        let k = curvature_target(&syn.targets, set.approach);
        eprintln!(
            "synthesis: {} iterations, scaled residual {:.2e}; at M: |n₁+n₂| {:.2e}, TE′ {:.2e} rad/rad, TE″ {:.6e} (target {:.6e}), \
             path {:.4}° (target {:.4}°), k_a {:.6} 1/m (target {k:.6}: 2a = {:.3} mm)",
            syn.iterations,
            syn.residual,
            l.normal_mismatch[0].hypot(l.normal_mismatch[1]),
            l.te1,
            l.te2,
            syn.te2_target,
            l.path_angle.to_degrees(),
            syn.targets.path_angle.to_degrees(),
            l.curvature,
            2e3 * (2.0 * set.approach / l.curvature).sqrt()
        );
        for s in &syn.derived {
            eprintln!(
                "  derived {:<24} Table 1 (fitted tilt) {:+.6}  synthesized {:+.6}",
                s.name(),
                s.get(&syn.start),
                s.get(&syn.settings)
            );
        }
        assert!(syn.residual < 1e-6);
        assert!(l.normal_mismatch[0].hypot(l.normal_mismatch[1]) < 1e-8);
        // The ratio at M is z₂/z₁: the TE slope there vanishes (checked, not imposed: it
        // follows from the contact at M at the gear angle φ₂*, up to the O(h²) of the
        // central difference).
        assert!(l.te1.abs() < 1e-6, "TE′ {}", l.te1);
        assert!((l.te2 - syn.te2_target).abs() < 1e-6 * syn.te2_target.abs());
        assert!((l.path_angle - syn.targets.path_angle).abs() < 1e-6);
        assert!((l.curvature - k).abs() < 1e-6 * k);
        // Not derived: exactly Table 1's (with the fitted tilt's reading).
        let start = fitted_table1(PinionVariant::Synthesized, TcaFlank::Drive).pinion;
        for s in Setting::ALL.iter().filter(|s| !syn.derived.contains(s)) {
            assert_eq!(s.get(&syn.settings), s.get(&start), "{} changed", s.name());
        }
        assert_eq!(syn.settings.point_radius, start.point_radius);
        assert_eq!(syn.settings.blade_angle, start.blade_angle);
    }

    #[test]
    fn tca_synthesized_pinion_has_the_predesigned_parabola_inside_the_blank() {
        let set = synthesized();
        let geo =
            hypoid_model::geometry::mean_point_mesh(&hypoid_model::geometry::GearBlank::default()).expect("geometry");
        let r = set.run(200, 2, Some(&geo), true).expect("tca");
        let design = set.synthesis.as_deref().expect("synthesis").targets.te_amplitude * ARCSEC_PER_RAD;
        let worst =
            (0..=200).filter_map(|j| Some((r.cycle[j].te? - r.cycle[j + 200].te?).abs())).fold(0.0f64, f64::max)
                * ARCSEC_PER_RAD;
        // The base pair's TE over its pitch around φ₁*: a least-squares parabola.
        let t = set.pinion_pitch();
        let pts: Vec<(f64, f64)> = r
            .base_path
            .iter()
            .filter(|p| (p.phi1 - set.seed_phi1).abs() <= 0.5 * t)
            .map(|p| (p.phi1 - set.seed_phi1, p.te * ARCSEC_PER_RAD))
            .collect();
        let mut a = nalgebra::DMatrix::<f64>::zeros(pts.len(), 3);
        let mut b = nalgebra::DVector::<f64>::zeros(pts.len());
        for (i, (x, y)) in pts.iter().enumerate() {
            a[(i, 0)] = 1.0;
            a[(i, 1)] = *x;
            a[(i, 2)] = x * x;
            b[i] = *y;
        }
        let c = a.clone().svd(true, true).solve(&b, 1e-14).expect("fit");
        let fit_rms = ((&a * &c - &b).norm_squared() / pts.len() as f64).sqrt();
        let ell = r.ellipse_at_mean.expect("ellipse");
        eprintln!(
            "synthesized: TE p-p {:.3} arcsec (design {design:.3}), periodic to {worst:.1e} arcsec, ratio {:.12}, \
             transitions {:?}, edge contacts {}, failures {}, iterations ≤ {}; path {:.2} mm at {:.1}°; \
             base-pair parabola {:.3} + {:.3}·x + {:.3}·x² arcsec (x rad), rms off it {:.3} arcsec over {} points; ellipse at M {:.2} × {:.3} mm",
            r.unloaded_te_pp_arcsec, r.transmission_ratio, r.transitions, r.edge_contacts.len(), r.failures_inside,
            r.iterations_max, r.path_length * 1e3, r.path_angle_deg, c[0], c[1], c[2], fit_rms, pts.len(),
            2e3 * ell.semi_axes[0], 2e3 * ell.semi_axes[1]
        );
        if let Some(m) = &r.mean {
            eprintln!(
                "  mean point: pinion spiral {:.3}° (gear_set {:.3}°), gear spiral {:.3}° (geometry.rs {:.3}°), pressure {:.3}° (gear_set {:.3}°), \
                 λ1 {:.3} mm, λ2 {:.3} mm, λ2/λ1 {:.9}",
                m.pinion_spiral_angle.to_degrees(), m.today_pinion_spiral_angle.to_degrees(),
                m.gear_spiral_angle.to_degrees(), m.today_gear_spiral_angle.to_degrees(),
                m.pressure_angle.to_degrees(), m.today_pressure_angle.to_degrees(),
                m.lambda1 * 1e3, m.lambda2 * 1e3, m.lambda2 / m.lambda1
            );
            assert!((m.lambda2 / m.lambda1 - 4.3).abs() < 1e-6, "λ2/λ1 {}", m.lambda2 / m.lambda1);
        }
        assert!((r.transmission_ratio - 4.3).abs() < 1e-9 * 4.3);
        assert!(worst < 1e-6, "periodicity {worst}");
        assert_eq!(r.failures_inside, 0);
        assert!(r.edge_contacts.is_empty(), "edge contact at {:?}", r.edge_contacts);
        assert!(r.cycle.iter().all(|c| c.te.is_some()), "a roll position without contact inside the blank");
        // About the predesigned amplitude (the synthesis is local: TE″ at M, not the depth at ±T/2).
        assert!((r.unloaded_te_pp_arcsec - design).abs() < 0.25 * design, "TE p-p {}", r.unloaded_te_pp_arcsec);
        // One transition per mesh cycle, a parabola per pair (rms off the fit < 5 % of its depth).
        assert!(r.transitions.len() == 2 || r.transitions.len() == 3, "{:?}", r.transitions);
        assert!(fit_rms < 0.05 * design, "rms {fit_rms}");
        // Diagonal: rises from toe to heel at 10–35° on the projected tooth.
        assert!((10.0..35.0).contains(&r.path_angle_deg), "path angle {}", r.path_angle_deg);
    }

    #[test]
    fn tca_synthesis_targets_steer_the_measured_mesh() {
        // Other targets, other pinion: 16 arcsec and a 30° path must come out as such in
        // the TCA (within the 25 % the local design allows for the amplitude).
        let mut p = fitted_table1(PinionVariant::Synthesized, TcaFlank::Drive);
        p.synthesis.te_amplitude = 16.0 / ARCSEC_PER_RAD;
        p.synthesis.path_angle = 30f64.to_radians();
        let set = build(&p).expect("synthesized");
        let r = set.run(200, 1, None, false).expect("tca");
        eprintln!(
            "targets 16″, 30°: TE p-p {:.3} arcsec, path chord {:.2}°, edge contacts {}, ratio {:.12}",
            r.unloaded_te_pp_arcsec,
            r.path_angle_deg,
            r.edge_contacts.len(),
            r.transmission_ratio
        );
        assert!((r.unloaded_te_pp_arcsec - 16.0).abs() < 0.25 * 16.0);
        assert!((r.path_angle_deg - 30.0).abs() < 5.0);
        assert!((r.transmission_ratio - 4.3).abs() < 1e-9 * 4.3);
    }

    #[test]
    fn tca_cutter_placement_gives_back_the_drive_cutter() {
        // Placing the cutter at M (at the blade distance where the synthesized drive pinion
        // has M) must give back that pinion's radial, tilt and swivel (the cradle angle
        // differs by the roll at which M is cut: only q + ψ matters) and sliding base.
        let p = fitted_table1(PinionVariant::Synthesized, TcaFlank::Drive);
        let set = build(&p).expect("drive");
        let syn = set.synthesis.as_deref().expect("synthesis");
        let placed =
            place_cutter_at_mean(&set, &syn.settings, BladeSide::Outside, syn.local.pinion_at_m[0]).expect("placement");
        eprintln!(
            "placement: radial {:.9} vs {:.9}, tilt {:.9} vs {:.9}, swivel {:.9} vs {:.9}, sliding base {:.9} vs {:.9}",
            placed.radial,
            syn.settings.radial,
            placed.tilt,
            syn.settings.tilt,
            placed.swivel,
            syn.settings.swivel,
            placed.sliding_base,
            syn.settings.sliding_base
        );
        assert!((placed.radial - syn.settings.radial).abs() < 1e-9);
        assert!((placed.tilt - syn.settings.tilt).abs() < 1e-8);
        assert!((placed.swivel - syn.settings.swivel).abs() < 1e-8);
        assert!((placed.sliding_base - syn.settings.sliding_base).abs() < 1e-9);
    }

    #[test]
    fn tca_synthesized_coast_side_meshes_with_its_own_settings() {
        // Table 1 gives no coast settings: the coast side is placed at its mean point and
        // synthesized from the drive side's (README, Tooth contact analysis).
        let set = build(&fitted_table1(PinionVariant::Synthesized, TcaFlank::Coast)).expect("coast pinion");
        let syn = set.synthesis.as_deref().expect("synthesis record");
        let geo =
            hypoid_model::geometry::mean_point_mesh(&hypoid_model::geometry::GearBlank::default()).expect("geometry");
        let r = set.run(200, 2, Some(&geo), false).expect("tca");
        let worst =
            (0..=200).filter_map(|j| Some((r.cycle[j].te? - r.cycle[j + 200].te?).abs())).fold(0.0f64, f64::max)
                * ARCSEC_PER_RAD;
        let design = syn.targets.te_amplitude * ARCSEC_PER_RAD;
        eprintln!(
            "coast: residual {:.1e} after {} iterations; TE p-p {:.3} arcsec (design {design:.1}), periodic to {worst:.1e}, ratio {:.12}, \
             edge contacts {}, failures {}, path chord {:.2}° (target {:.1}°), working path {:.2} mm at ξ {:.1}..{:.1} η {:.1}..{:.1} mm",
            syn.residual, syn.iterations, r.unloaded_te_pp_arcsec, r.transmission_ratio, r.edge_contacts.len(), r.failures_inside,
            r.path_angle_deg, syn.targets.path_angle.to_degrees(), r.working_path_length * 1e3,
            r.working_extent[0] * 1e3, r.working_extent[1] * 1e3, r.working_extent[2] * 1e3, r.working_extent[3] * 1e3
        );
        for s in &syn.derived {
            eprintln!(
                "  coast {:<24} drive side {:+.6}  coast side {:+.6}",
                s.name(),
                s.get(&syn.start),
                s.get(&syn.settings)
            );
        }
        if let Some(m) = &r.mean {
            eprintln!(
                "  coast mean point: pinion spiral {:.3}°, gear spiral {:.3}°, pressure {:.3}°, λ1 {:.3} mm, λ2 {:.3} mm, forward drive flank {}",
                m.pinion_spiral_angle.to_degrees(), m.gear_spiral_angle.to_degrees(), m.pressure_angle.to_degrees(),
                m.lambda1 * 1e3, m.lambda2 * 1e3, m.analysed_flank_is_forward_drive
            );
            assert!((m.lambda2 / m.lambda1 - 4.3).abs() < 1e-6);
            assert!(!m.analysed_flank_is_forward_drive);
        }
        assert!(syn.residual < 1e-6);
        assert!(syn.local.te1.abs() < 1e-6);
        assert!((r.transmission_ratio - 4.3).abs() < 1e-9 * 4.3);
        assert!(worst < 1e-6);
        assert_eq!(r.failures_inside, 0);
        assert!(r.edge_contacts.is_empty(), "{:?}", r.edge_contacts);
        assert!((r.unloaded_te_pp_arcsec - design).abs() < 0.25 * design);
        assert!((r.path_angle_deg - syn.targets.path_angle.to_degrees()).abs() < 5.0);
        // Kept from the drive side: machine root angle, machine centre to back, blade angle.
        let drive = build(&fitted_table1(PinionVariant::Synthesized, TcaFlank::Drive)).expect("drive");
        let d = drive.synthesis.as_deref().expect("drive synthesis").settings;
        assert_eq!(syn.settings.machine_root_angle, d.machine_root_angle);
        assert_eq!(syn.settings.machine_center_to_back, d.machine_center_to_back);
        assert_eq!(syn.settings.blade_angle, d.blade_angle);
    }
}
