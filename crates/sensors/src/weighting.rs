//! A-weighting (IEC 61672-1:2013, Annex E) for the level outputs.
//!
//! The analogue weighting of the standard, normalised to 0 dB at 1 kHz,
//!
//! ```text
//! A(s) = G · ω4² s⁴ / ((s + ω1)² (s + ω2) (s + ω3) (s + ω4)²),  ωi = 2π fi,
//! f1 = 20.598997 Hz, f2 = 107.65265 Hz, f3 = 737.86223 Hz, f4 = 12194.217 Hz,
//! G = 10^(2.000/20)  (A1000 = −2.000 dB, eq. E.6),
//! ```
//!
//! realised by the same band-limited discretisation as the transfer paths
//! ([`super::discrete`]): its exact real poles and a least-squares numerator. It holds
//! to the standard's formula within 0.62 % (0.05 dB) and 0.25° over 25 Hz–10 kHz at
//! 25.6 kHz, a twentieth of the class 1 tolerances (the bilinear transform would warp
//! its 12.2 kHz poles onto the band).

use rustfft::num_complex::Complex64;

use super::discrete::{self, Continuous, Discrete};

const F1: f64 = 20.598997;
const F2: f64 = 107.65265;
const F3: f64 = 737.86223;
const F4: f64 = 12194.217;
/// A1000 of IEC 61672-1 eq. E.6, dB.
const A1000_DB: f64 = -2.000;

/// The analogue A-weighting of IEC 61672-1.
pub struct AWeighting;

impl Continuous for AWeighting {
    fn poles(&self) -> Vec<Complex64> {
        let w = |f: f64| Complex64::new(-std::f64::consts::TAU * f, 0.0);
        vec![w(F1), w(F1), w(F2), w(F3), w(F4), w(F4)]
    }
    fn inputs(&self) -> usize {
        1
    }
    fn response(&self, _j: usize, omega: f64) -> Complex64 {
        let s = Complex64::new(0.0, omega);
        let w = |f: f64| std::f64::consts::TAU * f;
        let g = 10f64.powf(-A1000_DB / 20.0) * w(F4) * w(F4);
        g * s.powi(4) / ((s + w(F1)).powi(2) * (s + w(F2)) * (s + w(F3)) * (s + w(F4)).powi(2))
    }
}

/// The A-weighting filter of one signal.
pub type Weighting = Discrete<{ discrete::TAPS }, { discrete::DIRECT_TAPS }>;

/// The A-weighting filter at `sample_rate` Hz.
pub fn a_weighting(sample_rate: f64) -> Result<Weighting, discrete::RealiseError> {
    discrete::realise(&AWeighting, sample_rate, 25.0)
}

/// A-weighting in dB at `f` Hz, from the standard's closed form (eq. E.6): the
/// independent reference of the tests.
pub fn a_db(f: f64) -> f64 {
    let f2 = f * f;
    let ra = F4 * F4 * f2 * f2 / ((f2 + F1 * F1) * ((f2 + F2 * F2) * (f2 + F3 * F3)).sqrt() * (f2 + F4 * F4));
    20.0 * ra.log10() - A1000_DB
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_realised_weighting_follows_the_standard() {
        // Table 3 of IEC 61672-1 (nominal A-weightings, dB).
        for (f, db) in [(31.5, -39.4), (100.0, -19.1), (1000.0, 0.0), (4000.0, 1.0), (10000.0, -2.5)] {
            // The table is at the nominal, not the exact, band frequencies: 0.2 dB.
            assert!((a_db(f) - db).abs() < 0.2, "{f} Hz: {}", a_db(f));
        }
        let w = a_weighting(25600.0).expect("realise");
        // 0.1 dB: a tenth of the narrowest class 1 tolerance of IEC 61672-1 Table 3.
        assert!(w.accuracy.amplitude < 0.0116, "{:?}", w.accuracy);
        let dt = 1.0 / 25600.0;
        for f in [31.5, 63.0, 125.0, 250.0, 500.0, 1000.0, 2000.0, 4000.0, 8000.0, 10000.0] {
            let got = 20.0 * w.response(0, std::f64::consts::TAU * f, dt).norm().log10();
            assert!((got - a_db(f)).abs() < 0.1, "{f} Hz: {got} dB against {}", a_db(f));
        }
    }
}
