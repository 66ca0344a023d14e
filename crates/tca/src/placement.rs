//! First-order placement of the pinion cutter at a mean point, for a side whose machine
//! settings Table 1 does not give (the coast side): the cutter cone through M with the
//! gear's normal, where the equation of meshing of the generation holds, read back as
//! cradle settings. The local synthesis (`synthesis.rs`) starts from it.

use super::cutter::BladeSide;
use super::{generator, GearSet, PinionSettings};

/// First-order placement of the cutter at the mean point M, for a side whose settings
/// Table 1 does not give (Litvin's step "the cutter, the pinion and the gear are in
/// tangency at M"). The work placement (E_m, ΔB, ΔA, γ_m) and the ratio of roll are the
/// start's; at cradle roll ψ = 0 the pinion's roll φ₁ is chosen so that M with the
/// gear's normal satisfies the equation of meshing of the generation, n·v⁽ᶜʷ⁾ = 0 (which
/// depends on the point and normal only). Then the cutter cone is put through M with
/// that normal at blade distance `s_p`: its axis k lies on the cone k·n_t = σ sin α about
/// the cutter normal, the one turn β about n_t that puts the cutter's tip-plane centre
/// in the cradle plane z_m = 0 is taken (of the two, the smaller tilt), and the radial,
/// cradle angle, tilt and swivel are read off the centre and the axis. Returns settings
/// in the start's (printed) convention.
pub fn place_cutter_at_mean(
    base: &GearSet,
    start: &PinionSettings,
    side: BladeSide,
    s_p: f64,
) -> Option<PinionSettings> {
    use std::f64::consts::{PI, TAU};
    let depth = base.blank.whole_depth;
    let g0 = generator(start, side, depth, None);
    let (pm, nm) = base.mean_point_fixed();
    // M and the pinion's outward normal (−gear's) in S_m at ψ = 0, pinion roll φ₁.
    let at = |phi1: f64| {
        let f = base.pinion_axis.motion(phi1).then(&base.pinion_body).inverse();
        let (p, n) = (f.point(&pm), f.vector(&(-nm)));
        (g0.work_frame.point(&p), g0.work_frame.vector(&n))
    };
    let mesh = |phi1: f64| {
        let (q, n) = at(phi1);
        let v = g0.cradle.velocity(&q) - g0.ratio * g0.work.velocity(&q);
        n.dot(&v) / g0.cradle.velocity(&q).norm()
    };
    let roots = |f: &dyn Fn(f64) -> f64, lo: f64, hi: f64, n: usize| -> Vec<f64> {
        let mut out = vec![];
        let mut a = lo;
        let mut fa = f(a);
        for i in 1..=n {
            let b = lo + (hi - lo) * i as f64 / n as f64;
            let fb = f(b);
            if fa.signum() != fb.signum() {
                let (mut x0, mut x1, mut f0) = (a, b, fa);
                for _ in 0..100 {
                    let m = 0.5 * (x0 + x1);
                    let fm = f(m);
                    if fm.signum() == f0.signum() {
                        x0 = m;
                        f0 = fm;
                    } else {
                        x1 = m;
                    }
                }
                out.push(0.5 * (x0 + x1));
            }
            a = b;
            fa = fb;
        }
        out
    };
    let blade = g0.blade;
    let sigma = blade.sigma();
    let (sa, ca) = blade.blade_angle.sin_cos();
    let read = if start.fitted_convention { start.in_fitted_convention() } else { *start };
    let mut best: Option<(f64, PinionSettings)> = None;
    for phi1 in roots(&mesh, -PI, PI, 720) {
        let (q, nn) = at(phi1);
        let nt = -sigma * nn;
        let (e1, e2) = super::ellipse::tangent_basis(&nt);
        let axis = |b: f64| sigma * sa * nt + ca * (b.cos() * e1 + b.sin() * e2);
        let centre = |b: f64| {
            let k = axis(b);
            let ur = (nt - sigma * sa * k) / ca;
            q - blade.radius(s_p) * ur + s_p * ca * k
        };
        // The β that puts the centre in the cradle plane, or, where none does, the one
        // nearest it; the sliding base then moves the work by what is left (a shift along
        // z_m changes neither the equation of meshing nor the cutter's relation to M).
        let mut cands = roots(&|b| centre(b).z, 0.0, TAU, 720);
        if cands.is_empty() {
            let n = 720;
            let f = |b: f64| centre(b).z.abs();
            let i0 = (0..n).min_by(|&a, &b| f(a as f64 * TAU / n as f64).total_cmp(&f(b as f64 * TAU / n as f64)))?;
            let (mut lo, mut hi) = ((i0 as f64 - 1.0) * TAU / n as f64, (i0 as f64 + 1.0) * TAU / n as f64);
            for _ in 0..100 {
                let (m1, m2) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
                if f(m1) < f(m2) {
                    hi = m2;
                } else {
                    lo = m1;
                }
            }
            cands.push(0.5 * (lo + hi));
        }
        for b in cands {
            let k = axis(b);
            if k.z <= 0.0 {
                continue;
            }
            let c = centre(b);
            let shift = c.z;
            let tilt = k.z.clamp(-1.0, 1.0).acos();
            let a = k.x.atan2(-k.y);
            let qr = c.y.atan2(c.x);
            let wrap = |x: f64| (x + PI).rem_euclid(TAU) - PI;
            let mut out = read;
            out.radial = c.x.hypot(c.y);
            out.cradle_angle = qr;
            out.tilt = tilt;
            out.swivel = wrap(a - qr - read.tilt_axis_offset);
            out.sliding_base = read.sliding_base - shift;
            // Back to the start's convention (the fitted reading negates q and j).
            if start.fitted_convention {
                out = PinionSettings {
                    cradle_angle: -out.cradle_angle,
                    swivel: -out.swivel,
                    blank_offset: start.blank_offset,
                    machine_center_to_back: start.machine_center_to_back,
                    fitted_convention: true,
                    ..out
                };
            }
            // The least change of sliding base, then the least tilt.
            let rank = shift.abs() + 1e-3 * tilt;
            if best.as_ref().is_none_or(|x| rank < x.0) {
                best = Some((rank, out));
            }
        }
    }
    best.map(|b| b.1)
}
