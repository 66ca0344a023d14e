//! Loaded transmission error eL as the Fourier series of §2 of the paper:
//! Δθ_L(θ) = e0 + Σ_r (e_rc·cos(r·φ) + e_rs·sin(r·φ)), here in its translational form along
//! the line of action (m) and as a function of the mesh phase φ = z1·(θ − θ0) (rad, 2π
//! per mesh cycle), so that the paper's ωm·(θ − θ0) term is φ.
//!
//! Stored in a fixed-size array so that evaluating it in the stepping loop never
//! allocates and interpolation between torque levels is a plain blend.

use super::params::LteSeries;

/// Most harmonics an LTE series may carry.
pub const MAX_HARMONICS: usize = 16;

/// An LTE series ready for evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lte {
    /// Mean e0, m.
    pub(crate) mean: f64,
    /// Cosine coefficients e_rc, r = 1.., m.
    pub(crate) cos: [f64; MAX_HARMONICS],
    /// Sine coefficients e_rs, r = 1.., m.
    pub(crate) sin: [f64; MAX_HARMONICS],
    /// Harmonics in use: only the first `harmonics` coefficients are evaluated.
    pub harmonics: usize,
}

impl Lte {
    /// From a parameter series; harmonics beyond `MAX_HARMONICS` are an error upstream.
    pub fn from_series(s: &LteSeries) -> Lte {
        let mut l = Lte { mean: s.mean, cos: [0.0; MAX_HARMONICS], sin: [0.0; MAX_HARMONICS], harmonics: 0 };
        let n = s.cos.len().max(s.sin.len()).min(MAX_HARMONICS);
        for r in 0..n {
            l.cos[r] = s.cos.get(r).copied().unwrap_or(0.0);
            l.sin[r] = s.sin.get(r).copied().unwrap_or(0.0);
        }
        l.harmonics = n;
        l
    }

    /// A single harmonic of amplitude `amp` (m) as a cosine: used by validation runs.
    pub fn single(amp: f64) -> Lte {
        let mut l = Lte { mean: 0.0, cos: [0.0; MAX_HARMONICS], sin: [0.0; MAX_HARMONICS], harmonics: 1 };
        l.cos[0] = amp;
        l
    }

    /// (1 − w)·a + w·b, harmonic by harmonic.
    pub fn blend(a: &Lte, b: &Lte, w: f64) -> Lte {
        let mut l = *a;
        l.mean = a.mean + w * (b.mean - a.mean);
        for r in 0..MAX_HARMONICS {
            l.cos[r] = a.cos[r] + w * (b.cos[r] - a.cos[r]);
            l.sin[r] = a.sin[r] + w * (b.sin[r] - a.sin[r]);
        }
        l.harmonics = a.harmonics.max(b.harmonics);
        l
    }

    /// Keep only the first `n` harmonics (e.g. the fundamental only, Fig. 15).
    pub fn truncated(&self, n: usize) -> Lte {
        let mut l = *self;
        for r in n.min(MAX_HARMONICS)..MAX_HARMONICS {
            l.cos[r] = 0.0;
            l.sin[r] = 0.0;
        }
        l.harmonics = self.harmonics.min(n);
        l
    }

    /// (eL, deL/dφ) at mesh phase φ. One sin/cos; higher harmonics by angle addition.
    #[inline]
    pub fn eval(&self, phase: f64) -> (f64, f64) {
        let (s1, c1) = phase.sin_cos();
        let (mut s, mut c) = (s1, c1);
        let mut e = self.mean;
        let mut de = 0.0;
        for r in 0..self.harmonics {
            let k = (r + 1) as f64;
            e += self.cos[r] * c + self.sin[r] * s;
            de += k * (self.sin[r] * c - self.cos[r] * s);
            let (sn, cn) = (s * c1 + c * s1, c * c1 - s * s1);
            s = sn;
            c = cn;
        }
        (e, de)
    }

    /// Amplitude of harmonic r (1-based), m.
    pub fn amplitude(&self, r: usize) -> f64 {
        if r == 0 || r > self.harmonics {
            return 0.0;
        }
        self.cos[r - 1].hypot(self.sin[r - 1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eval_matches_direct_sum_and_derivative() {
        let s = LteSeries { mean: 1e-6, cos: vec![2e-6, -0.5e-6, 0.1e-6], sin: vec![0.3e-6, 0.2e-6, -0.05e-6] };
        let l = Lte::from_series(&s);
        for k in 0..50 {
            let p = -7.0 + 0.37 * k as f64;
            let direct: f64 = s.mean
                + (0..3)
                    .map(|r| {
                        let k = (r + 1) as f64;
                        s.cos[r] * (k * p).cos() + s.sin[r] * (k * p).sin()
                    })
                    .sum::<f64>();
            let (e, de) = l.eval(p);
            assert!((e - direct).abs() < 1e-18);
            let h = 1e-6;
            let fd = (l.eval(p + h).0 - l.eval(p - h).0) / (2.0 * h);
            assert!((de - fd).abs() < 1e-13, "{de} {fd}");
        }
        assert!((l.amplitude(1) - 2e-6f64.hypot(0.3e-6)).abs() < 1e-20);
        assert_eq!(l.truncated(1).amplitude(2), 0.0);
    }
}
