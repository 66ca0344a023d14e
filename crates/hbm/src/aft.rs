//! Alternating frequency–time (AFT) transforms of the harmonic balance: real Fourier
//! coefficients ⇄ N samples per period (rustfft), the τ-derivative on coefficients, and
//! the Galerkin matrix of a pointwise product (the AFT Jacobian of a nonlinear force).
//!
//! Layout of one periodic signal x(τ), τ = Ωt ∈ [0, 2π) (one period of the response):
//! `[c0, c1, s1, c2, s2, …, cH, sH]` (length 2H + 1) with
//! x(τ) = c0 + Σ_k (c_k·cos kτ + s_k·sin kτ). The complex amplitude of harmonic k is
//! X_k = c_k − i·s_k, so that x = Re(Σ X_k e^{ikτ}) (NLvib's convention,
//! Krack & Gross 2019, §2.4).

use std::sync::Arc;

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};

/// Samples per period of the AFT, by default.
pub const DEFAULT_SAMPLES: usize = 256;

/// FFT plans and scratch for H harmonics on N samples (N > 2H, so no harmonic aliases
/// onto another in synthesis).
pub struct Aft {
    /// Harmonics H.
    pub(crate) harmonics: usize,
    /// Samples N per period.
    pub(crate) samples: usize,
    fwd: Arc<dyn Fft<f64>>,
    inv: Arc<dyn Fft<f64>>,
    buf: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl std::fmt::Debug for Aft {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Aft {{ harmonics: {}, samples: {} }}", self.harmonics, self.samples)
    }
}

impl Clone for Aft {
    fn clone(&self) -> Self {
        Aft::new(self.harmonics, self.samples)
    }
}

impl Aft {
    /// `samples` must exceed 2·`harmonics` (checked by the callers that take user input).
    pub fn new(harmonics: usize, samples: usize) -> Aft {
        assert!(samples > 2 * harmonics, "AFT needs N > 2H");
        let mut p = FftPlanner::new();
        let fwd = p.plan_fft_forward(samples);
        let inv = p.plan_fft_inverse(samples);
        let len = fwd.get_inplace_scratch_len().max(inv.get_inplace_scratch_len());
        Aft {
            harmonics,
            samples,
            fwd,
            inv,
            buf: vec![Complex::default(); samples],
            scratch: vec![Complex::default(); len],
        }
    }

    /// Coefficients per signal, 2H + 1.
    pub fn len(&self) -> usize {
        2 * self.harmonics + 1
    }

    /// Never empty (H ≥ 0 gives at least the mean).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Sample times τ_n = 2πn/N of one period.
    pub fn tau(&self, n: usize) -> f64 {
        std::f64::consts::TAU * n as f64 / self.samples as f64
    }

    /// Samples x(τ_n) of the coefficients `c` (length 2H + 1) into `out` (length N).
    pub fn synthesize(&mut self, c: &[f64], out: &mut [f64]) {
        let n = self.samples;
        self.buf.iter_mut().for_each(|b| *b = Complex::default());
        self.buf[0] = Complex::new(c[0], 0.0);
        for k in 1..=self.harmonics {
            let x = Complex::new(0.5 * c[2 * k - 1], -0.5 * c[2 * k]);
            self.buf[k] = x;
            self.buf[n - k] = x.conj();
        }
        self.inv.process_with_scratch(&mut self.buf, &mut self.scratch);
        for (o, b) in out.iter_mut().zip(&self.buf) {
            *o = b.re;
        }
    }

    /// Fourier coefficients (length 2H + 1) of the samples `x` (length N): the discrete
    /// projection, exact for trigonometric polynomials of degree < N/2.
    pub fn analyze(&mut self, x: &[f64], out: &mut [f64]) {
        self.spectrum(x);
        let s = 1.0 / self.samples as f64;
        out[0] = self.buf[0].re * s;
        for k in 1..=self.harmonics {
            out[2 * k - 1] = 2.0 * self.buf[k].re * s;
            out[2 * k] = -2.0 * self.buf[k].im * s;
        }
    }

    /// DFT of real samples into the internal buffer.
    fn spectrum(&mut self, x: &[f64]) {
        for (b, v) in self.buf.iter_mut().zip(x) {
            *b = Complex::new(*v, 0.0);
        }
        self.fwd.process_with_scratch(&mut self.buf, &mut self.scratch);
    }

    /// The Galerkin matrix T (row-major, (2H+1)², added into `out` times `scale`) of
    /// the product y = g·x: the coefficients of y are T·(coefficients of x), y formed
    /// from the samples of g and x and projected back. Written through the DFT of g:
    /// `T[j][k]` uses G_{j−k} and G_{j+k} (indices mod N), so this is exactly the
    /// derivative of the AFT projection, for any N, at O(H²) per matrix instead of
    /// O(H²·N) by summing over the samples.
    pub fn add_product_matrix(&mut self, g: &[f64], scale: f64, out: &mut [f64]) {
        self.spectrum(g);
        let n = self.samples as isize;
        let inv_n = 1.0 / self.samples as f64;
        let buf = &self.buf;
        let gt = |p: isize| buf[p.rem_euclid(n) as usize] * inv_n;
        let h = self.harmonics;
        let l = 2 * h + 1;
        // Column of input coefficient, value of dỹ_j (complex) for output harmonic j.
        let put = |out: &mut [f64], col: usize, j: usize, d: Complex<f64>| {
            if j == 0 {
                out[col] += scale * d.re;
            } else {
                out[(2 * j - 1) * l + col] += scale * 2.0 * d.re;
                out[(2 * j) * l + col] += scale * -2.0 * d.im;
            }
        };
        for j in 0..=h {
            let ji = j as isize;
            put(out, 0, j, gt(ji));
            for k in 1..=h {
                let ki = k as isize;
                let (a, b) = (gt(ji - ki), gt(ji + ki));
                put(out, 2 * k - 1, j, (a + b) * 0.5);
                put(out, 2 * k, j, Complex::new(0.0, -0.5) * (a - b));
            }
        }
    }
}

/// dx/dτ on coefficients: (c_k, s_k) → (k·s_k, −k·c_k).
pub fn derivative(c: &[f64], out: &mut [f64]) {
    out[0] = 0.0;
    let h = (c.len() - 1) / 2;
    for k in 1..=h {
        let kf = k as f64;
        out[2 * k - 1] = kf * c[2 * k];
        out[2 * k] = -kf * c[2 * k - 1];
    }
}

/// Right-multiplies the L×L row-major matrix `m` by the τ-derivative matrix D, in
/// place: (M·D)[:, c_k] = −k·M[:, s_k], (M·D)[:, s_k] = k·M[:, c_k].
pub fn times_derivative(m: &mut [f64], l: usize) {
    let h = (l - 1) / 2;
    for row in m.chunks_mut(l) {
        row[0] = 0.0;
        for k in 1..=h {
            let kf = k as f64;
            let (c, s) = (row[2 * k - 1], row[2 * k]);
            row[2 * k - 1] = -kf * s;
            row[2 * k] = kf * c;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn coeffs(h: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        (0..2 * h + 1)
            .map(|_| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
            })
            .collect()
    }

    #[test]
    fn synthesis_and_analysis_are_inverse_and_match_the_series() {
        let (h, n) = (7, 64);
        let mut a = Aft::new(h, n);
        let c = coeffs(h, 3);
        let mut x = vec![0.0; n];
        a.synthesize(&c, &mut x);
        for (i, xi) in x.iter().enumerate() {
            let t = a.tau(i);
            let direct: f64 = c[0]
                + (1..=h).map(|k| c[2 * k - 1] * (k as f64 * t).cos() + c[2 * k] * (k as f64 * t).sin()).sum::<f64>();
            assert!((xi - direct).abs() < 1e-13);
        }
        let mut back = vec![0.0; 2 * h + 1];
        a.analyze(&x, &mut back);
        for (p, q) in c.iter().zip(&back) {
            assert!((p - q).abs() < 1e-14);
        }
    }

    /// The product matrix equals sampling, multiplying and projecting, for a g with
    /// harmonics beyond 2H (so aliasing in the DFT is exercised too).
    #[test]
    fn product_matrix_is_the_aft_of_the_product() {
        let (h, n) = (5, 16);
        let mut a = Aft::new(h, n);
        let l = 2 * h + 1;
        let g: Vec<f64> = (0..n).map(|i| (a.tau(i) * 3.0).sin().abs() + 0.3 * (a.tau(i) * 7.0).cos()).collect();
        let mut t = vec![0.0; l * l];
        a.add_product_matrix(&g, 1.0, &mut t);
        let x = coeffs(h, 9);
        let mut xs = vec![0.0; n];
        a.synthesize(&x, &mut xs);
        let ys: Vec<f64> = xs.iter().zip(&g).map(|(p, q)| p * q).collect();
        let mut y = vec![0.0; l];
        a.analyze(&ys, &mut y);
        for j in 0..l {
            let ty: f64 = (0..l).map(|k| t[j * l + k] * x[k]).sum();
            assert!((ty - y[j]).abs() < 1e-13, "row {j}: {ty} vs {}", y[j]);
        }
        // M·D against applying D first.
        let mut td = t.clone();
        times_derivative(&mut td, l);
        let mut dx = vec![0.0; l];
        derivative(&x, &mut dx);
        for j in 0..l {
            let a1: f64 = (0..l).map(|k| td[j * l + k] * x[k]).sum();
            let a2: f64 = (0..l).map(|k| t[j * l + k] * dx[k]).sum();
            assert!((a1 - a2).abs() < 1e-13);
        }
    }
}
