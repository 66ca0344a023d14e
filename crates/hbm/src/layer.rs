//! The contact layer: the engaged flank's force ramped over a thin layer of its guard,
//! so that the sampled harmonic balance stays continuous where a sample crosses a
//! contact switch. Shared by the NLTI ([`super::gear`]) and NLTV ([`super::nltv`])
//! systems.

/// The fraction h of an engaged flank's force taken at contact guard g ≥ 0 (the law's
/// guard, [`MeshLaw::guard`](hypoid_model::backlash::MeshLaw::guard): s where the flank re-engages, F/km where it lifts off) and
/// dh/dg: h = 3x² − 2x³, x = g/ε, inside the layer g < ε, 1 above it (and for ε = 0).
///
/// Why: the law's force jumps by cm·ṡ when a flank re-engages (s crosses 0 with ṡ > 0,
/// eq. (9)), so the sampled balance jumps where a sample does, and its branch has gaps.
/// Next to a fold the jump's effect on Z grows like 1/σ_min of ∂R/∂Z, and the branch
/// beyond it turns back, so that no arc-length step reaches it: at 1300 Hz NLTV in
/// torque the continuation stopped at 63.47 N·m with sample 162 of 256 at
/// s = 6e-7·z_scale, just re-engaged, at every step from 1e-7 to 0.5 (with 512 samples
/// the same, at 63.45 N·m). The force ramped over a thin layer of the guard (C¹, also at
/// lift-off, where the law has a kink at which the corrector cycled between the two
/// sides: 1300 Hz, 145.17 N·m) joins the two sides by solutions on which the sample sits
/// in the layer with a force between 0 and its full value: the convex hull of the jump
/// (Filippov's), which is what the exact, continuous-time balance does, where the
/// re-contact instant moves continuously. Points with no sample inside the layer solve
/// the unmodified sampled balance.
pub(crate) fn contact_layer(g: f64, eps: f64) -> (f64, f64) {
    if eps.is_nan() || eps <= 0.0 || g >= eps {
        return (1.0, 0.0);
    }
    // The quadratic B-spline's integral: h′ is a hat on [0, ε], so the h′ of samples
    // x = 1/2 apart (the re-engaging side's time layer of two sample intervals,
    // [`layer_fraction`]) add up to a constant as the re-contact instant moves.
    let x = (g / eps).max(0.0);
    if x <= 0.5 {
        (2.0 * x * x, 4.0 * x / eps)
    } else {
        (1.0 - 2.0 * (1.0 - x) * (1.0 - x), 4.0 * (1.0 - x) / eps)
    }
}

/// The guard of an engaged flank (deflection s, rate ṡ, stiffness k: min(s, s + cm·ṡ/k),
/// [`MeshLaw::guard`](hypoid_model::backlash::MeshLaw::guard)) and its derivatives in s and ṡ.
fn guard(s: f64, sd: f64, k: f64, cm: f64) -> (f64, f64, f64) {
    let lift = s + cm * sd / k;
    if s <= lift {
        (s, 1.0, 0.0)
    } else {
        (lift, 1.0, cm / k)
    }
}

/// The layer of [`layer_fraction`] in sample intervals.
const TIME_LAYER_SAMPLES: f64 = 2.0;

/// The contact layer's fraction h of an engaged flank's force ([`contact_layer`]) and
/// ∂h/∂s, ∂h/∂ṡ, for deflection s, rate ṡ, stiffness k, the layer `eps` (m) and the
/// sample interval `dt` (s). The layer is at least the distance the guard moves in two
/// sample intervals, E = 2·|ṡ|·dt (on the lift-off side the guard s + cm·ṡ/k moves at
/// ṡ + cm·s̈/k, within a few per cent of ṡ here, cm/k ≈ 5 µs): x = g/E is then half the
/// number of sample intervals since the flank engaged, and with the ramp's h′ a hat on
/// [0, 1] the neighbouring samples' h′ (x ½ apart) add up to a constant, so the balance
/// moves on as the re-contact and lift-off instants move between samples.
///
/// Why: with the fixed layer alone (1e-2·z_scale) the NLTV branch in torque at 1300 Hz
/// zigzagged near the upper fold (ten extra turns at 145.2–149.1 N·m). There ṡ·dt of the
/// re-engaging sample is 0.046·z_scale, 4.6 layers, so on most of the branch no sample
/// was inside the layer and the balance had a fixed contact pattern, whose solutions run
/// back in torque (det ∂R/∂Z > 0), while each sample crossing the layer (215, 216, 217,
/// 218 of 256 in turn) carried it forward again: an S, two turns, per sample. With one
/// interval and the cubic ramp (h′ = 0 at both ends) two turns were left in every
/// transit (x ≈ 0.13, 0.87); with two intervals and this ramp only the lift-off sample
/// crossing the fixed layer turned it (149.74–149.90 N·m), hence the time layer there
/// too. `eps` ≤ 0 (or NaN): the law itself (h = 1).
pub(crate) fn layer_fraction(s: f64, sd: f64, k: f64, cm: f64, eps: f64, dt: f64) -> (f64, f64, f64) {
    if eps.is_nan() || eps <= 0.0 {
        return (1.0, 0.0, 0.0);
    }
    let (g, gs, gsd) = guard(s, sd, k, cm);
    let e = TIME_LAYER_SAMPLES * sd.abs() * dt.max(0.0);
    if e > eps {
        // x = g/E, E = c·|ṡ|: ∂x/∂s = gs/E, ∂x/∂ṡ = gsd/E − x·c·sgn(ṡ)/E = (gsd − g/ṡ)/E.
        let (h, dh) = contact_layer(g, e);
        (h, dh * gs, dh * (gsd - g / sd))
    } else {
        let (h, dh) = contact_layer(g, eps);
        (h, dh * gs, dh * gsd)
    }
}
