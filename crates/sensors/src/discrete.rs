//! Band-limited discretisation of a continuous transfer function with known poles.
//!
//! Every transfer path of a sensor (modal model, vector-fitted FRF) and the A-weighting
//! filter end as a continuous, stable, proper rational function H(s) whose poles are
//! known. It runs at the waveform rate (25.6 kHz by default) and must match H(jω) to
//! 0.5 % / 0.5° up to 10 kHz, 0.78 of Nyquist. The classical holds cannot: a zero-order
//! hold lags π f T (70° at 10 kHz), a first-order hold droops by its sinc² (≈ 40 %), and
//! plain impulse invariance aliases the residues. So the input samples are treated as
//! band-limited and:
//!
//! - the **poles are exact**: each continuous pole p maps to z = exp(p T) (impulse
//!   invariance of the denominator), so every resonance keeps its frequency and
//!   bandwidth at any rate;
//! - each second-order section's **numerator** (3 taps per input) and a direct FIR
//!   per input ([`DIRECT_TAPS`] taps, or [`SHORT_DIRECT_TAPS`] where they keep the
//!   error within the caller's budget, [`realise_within`]; shared by all sections: it carries the
//!   feedthrough of an accelerance, the in-band effect of poles above the band and the
//!   smooth remainder) are chosen **jointly by linear least squares** so that the
//!   discrete response H_d(e^{jωT}) matches H(jω) e^{−jωDT} on a dense grid of the
//!   band, in relative terms (rows weighted by 1/|H|), with the static response an
//!   exact constraint (neither a piezo accelerometer nor a microphone responds to the
//!   static bearing load; a static error would be multiplied by kilonewtons).
//! - a **modal model** ([`Continuous::modal_weights`]) keeps its structure: each mode's
//!   section gets one numerator shared by all inputs, scaled by the mode's weight at
//!   each input, fitted jointly over the inputs with the per-input FIRs (3 unknowns a
//!   mode instead of 3 per mode and input). The stepping loop then filters the mode's
//!   modal force, 8 products a section for six inputs instead of 12. Measured on the
//!   bench's 8 sensors of 20 modes with 16 FIR taps: worst errors 4.3–8.2e-5 /
//!   0.005–0.008°, against 4.4–7.8e-5 / 0.005–0.008° fitted input by input; with 12
//!   taps 2.4–7.6e-4 / 0.015–0.040°.
//!
//! **The fixed delay D = [`DELAY_SAMPLES`] (8 samples, 0.31 ms at 25.6 kHz) is needed**:
//! an accelerance has relative degree 0 and its damping term falls only as 1/(jω),
//! whose band-limited equivalent is not causal; no causal filter of a few taps follows
//! it to 0.78 of Nyquist. Measured on one 2 %-damped mode at 25.6 kHz, worst error over
//! 50 Hz–10 kHz: without delay and 3 FIR taps 1.5 % (3 kHz mode); 16 taps 0.47 %; with
//! D = 4 and 8 taps 0.63 % (10.5 kHz mode); with D = 8 and 16 taps ≤ 0.03 % / 0.03°
//! for modes from 80 Hz to 10.5 kHz. The delay is the same for every sensor and rate and
//! is compensated where samples get their times: offline the signal is shifted by D
//! samples, and the node stamps a sensor sample D samples earlier.
//! Poles above [`MAX_POLE_FRACTION`] of the sample rate would alias under exp(p T):
//! they get no section, and their in-band contribution is carried by the FIR taps.
//! The worst amplitude and phase error over the stated band is measured on a denser
//! grid than the fit's and reported ([`Accuracy`]).
//!
//! The least squares is solved by nalgebra's SVD on column-scaled basis functions.

use nalgebra::{DMatrix, DVector};
use rustfft::num_complex::Complex64;

/// Numerator taps per section and per input (z⁰, z⁻¹, z⁻²).
pub const TAPS: usize = 3;

/// Taps of the direct FIR per input (z⁰ … z⁻⁽ᴸ⁻¹⁾) at most; also the depth of the input
/// history.
pub const DIRECT_TAPS: usize = 16;

/// The shorter direct FIR [`realise_within`] tries first: the FIRs are about 30 % of a
/// sensor bank's stepping (a probe of the bench's 8 sensors without them took 7.9
/// against 11.2 ms per second of signal), and 12 taps keep a modal path's worst error
/// near 0.08 % / 0.06° where 16 give 0.008 % (10 taps: 0.46 %). With D = 8 the shorter
/// FIR still spans the delay with 3 taps after it.
pub const SHORT_DIRECT_TAPS: usize = 12;

/// Poles above this fraction of the sample rate get no section (their exp(p T) would
/// alias): their in-band effect is fitted by the direct FIR taps.
pub const MAX_POLE_FRACTION: f64 = 0.45;

/// The band the accuracy is stated over, as a fraction of the sample rate:
/// 10 kHz at 25.6 kHz.
pub const BAND_FRACTION: f64 = 0.390625;

/// Lowest frequency of the fit and of the stated accuracy, Hz.
pub const BAND_LOW_HZ: f64 = 50.0;

/// A continuous transfer function to discretise: its poles (one of each conjugate
/// pair, Im ≥ 0; real poles with Im = 0), all with Re < 0, and its response at s = jω
/// for each input.
pub trait Continuous {
    /// The poles in the s-plane, rad/s: one of each conjugate pair (Im ≥ 0), real ones
    /// with Im = 0, all with Re < 0.
    fn poles(&self) -> Vec<Complex64>;
    /// Number of inputs.
    fn inputs(&self) -> usize;
    /// H(jω) of input `j`, ω in rad/s (ω = 0: the static response).
    fn response(&self, j: usize, omega: f64) -> Complex64;
    /// A modal model's structure, if it has one: H_j(s) = Σ_k c_kj G_k(s), where G_k has
    /// only pole k of [`Continuous::poles`] (and its conjugate) and G_k(0) = 0, as an
    /// accelerance mode s²/(s² + 2ζωs + ω²) has. Row k holds c_kj for every input j.
    /// The realisation then gives each section one numerator shared by the inputs
    /// ([`realise`]), which the stepping loop runs on the mode's modal force.
    fn modal_weights(&self) -> Option<Vec<Vec<f64>>> {
        None
    }
}

/// A transfer function [`realise`] cannot realise.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RealiseError {
    /// The const sizes of the [`Discrete`] asked for do not fit the inputs (a bug).
    #[error("internal: {inputs} inputs for sections of {sections}, a history of {history} and {taps} taps")]
    Shape {
        /// Inputs of the transfer function ([`Continuous::inputs`]).
        inputs: usize,
        /// Numerator coefficients per section, `S` (must be `TAPS` × inputs).
        sections: usize,
        /// Input history, `H` (must be `DIRECT_TAPS` × inputs).
        history: usize,
        /// Direct FIR taps per input asked for (must be in `TAPS..=DIRECT_TAPS`).
        taps: usize,
    },
    /// A pole with Re ≥ 0 (or not finite), rad/s.
    #[error("pole {0} is not stable (Re must be < 0)")]
    UnstablePole(Complex64),
    /// nalgebra's SVD could not solve the fit's least squares (its message).
    #[error("least squares failed: {0}")]
    LeastSquares(&'static str),
    /// A least-squares problem without unknowns (a bug).
    #[error("no unknowns")]
    NoUnknowns,
}

/// The worst error of a realisation against its continuous target over a band.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Accuracy {
    /// Worst |(|H_d| − |H|)| / |H| over the band, fraction.
    pub amplitude: f64,
    /// Worst |arg(H_d / H)| over the band, degrees.
    pub phase_deg: f64,
    /// The band, Hz.
    pub band_hz: (f64, f64),
}

/// One recursive section: 1 / (1 + a1 z⁻¹ + a2 z⁻²) fed by Σ_j Σ_m b[m·inputs + j] x_j[n − m],
/// m < [`TAPS`]. `S = TAPS · inputs`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Section<const S: usize> {
    pub(crate) a1: f64,
    pub(crate) a2: f64,
    pub(crate) b: [f64; S],
}

/// A discrete multi-input, single-output filter: sections plus a direct FIR, on a
/// shared input history of `H = DIRECT_TAPS · inputs` values laid out
/// `[x(n) for each input, x(n−1) for each input, …]` (`S = TAPS · inputs`).
#[derive(Debug, Clone, PartialEq)]
pub struct Discrete<const S: usize, const H: usize> {
    pub(crate) sections: Vec<Section<S>>,
    pub(crate) direct: [f64; H],
    /// Taps of the direct FIR per input (≤ [`DIRECT_TAPS`]; `direct` is 0 beyond).
    pub taps: usize,
    /// Continuous poles realised as sections, and those left to the FIR taps.
    pub(crate) realised_poles: usize,
    pub(crate) folded_poles: usize,
    pub(crate) accuracy: Accuracy,
    /// A modal model's realisation: the numerators shared by the inputs (`sections`
    /// then hold their products with the weights).
    pub modal: Option<Modal>,
    run: Runtime,
}

/// The numerators of a modal realisation: section k's numerator for input j is
/// `weights[k][j] · numerators[k]` (taps z⁰, z⁻¹, z⁻²), one numerator per mode instead
/// of one per mode and input ([`Continuous::modal_weights`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Modal {
    pub(crate) weights: Vec<Vec<f64>>,
    pub(crate) numerators: Vec<[f64; TAPS]>,
}

/// Sections per block of the stepping loop.
pub const LANES: usize = 4;

/// The filter as the stepping loop runs it: the same transfer function as `sections`
/// and `direct`, rearranged to take fewer multiplications per sample.
///
/// - Each section's numerator is split into its z⁰ tap and a strictly proper rest,
///   b(z)/a(z) = b₀ + (b′₁ z⁻¹ + b′₂ z⁻²)/a(z) with b′₁ = b₁ − b₀a₁, b′₂ = b₂ − b₀a₂
///   (per input); the b₀ of all sections are added to the direct FIR's z⁰ taps. A
///   section then takes 2 taps per input instead of 3 (12 products for six inputs, not
///   18), and the FIR is no longer than it was. Equal in exact arithmetic; the
///   sections' states differ from the fitted form's by b₀·x, of the same size, so the
///   round-off is alike (checked against the fitted form in the tests below).
/// - The sections are in blocks of [`LANES`] (padded with empty ones), numerators laid
///   out `[block][tap][lane]`, so that a block's numerators accumulate in registers
///   over the taps and its recursions follow in the same pass, vectorised across the
///   lanes (per section the dot products would be reductions the compiler may not
///   reorder). The x(n−1) and x(n−2) taps accumulate separately, halving the chain
///   of dependent additions.
/// - The recursion is evaluated as v = (u − a₂ v(n−2)) − a₁ v(n−1): only the last
///   multiply and subtract wait for the previous sample's v, which is the chain that
///   bounds a block of sections stepped over many samples.
/// - A modal realisation ([`Modal`]) is run as a modal model is: each section first
///   sums its mode's modal force f = Σ_j c_j x_j(n) (one product per input), then takes
///   its numerator's two taps on f(n−1), f(n−2) (kept as states, like v): 6 + 2
///   products a section for six inputs instead of 12, and half the input loads. The
///   same transfer function as the fitted sections (b_kj = c_kj β_k) up to round-off.
#[derive(Debug, Clone, PartialEq, Default)]
struct Runtime {
    /// The direct FIR with every section's b₀ added to its z⁰ taps (`taps · inputs` values).
    fir: Vec<f64>,
    /// b′₁ then b′₂ of every input, `[block][tap][lane]`.
    bt: Vec<f64>,
    a1: Vec<f64>,
    a2: Vec<f64>,
    /// Section states v(n−1), v(n−2).
    w1: Vec<f64>,
    w2: Vec<f64>,
    inputs: usize,
    /// Modal form (empty otherwise): the weights c of every input, `[block][input][lane]`;
    /// `bt` then holds β′₁ then β′₂, `[block][tap][lane]`; the modal forces f(n−1), f(n−2).
    cw: Vec<f64>,
    f1: Vec<f64>,
    f2: Vec<f64>,
}

impl Runtime {
    fn of<const S: usize>(sections: &[Section<S>], direct: &[f64], modal: Option<&Modal>) -> Runtime {
        let n = S / TAPS;
        let k = sections.len().div_ceil(LANES) * LANES;
        if let Some(m) = modal {
            return Runtime::of_modal(sections, direct, m, n, k);
        }
        let mut bt = vec![0.0; 2 * n * k];
        let (mut a1, mut a2) = (vec![0.0; k], vec![0.0; k]);
        let mut fir = direct.to_vec();
        for (i, s) in sections.iter().enumerate() {
            let (blk, lane) = (i / LANES, i % LANES);
            for j in 0..n {
                let (b0, b1, b2) = (s.b[j], s.b[n + j], s.b[2 * n + j]);
                fir[j] += b0;
                bt[(blk * 2 * n + j) * LANES + lane] = b1 - b0 * s.a1;
                bt[(blk * 2 * n + n + j) * LANES + lane] = b2 - b0 * s.a2;
            }
            a1[i] = s.a1;
            a2[i] = s.a2;
        }
        Runtime { fir, bt, a1, a2, w1: vec![0.0; k], w2: vec![0.0; k], inputs: n, ..Runtime::default() }
    }
    fn of_modal<const S: usize>(sections: &[Section<S>], direct: &[f64], m: &Modal, n: usize, k: usize) -> Runtime {
        let mut cw = vec![0.0; n * k];
        let mut bt = vec![0.0; 2 * k];
        let (mut a1, mut a2) = (vec![0.0; k], vec![0.0; k]);
        let mut fir = direct.to_vec();
        for (i, (s, (c, b))) in sections.iter().zip(m.weights.iter().zip(&m.numerators)).enumerate() {
            let (blk, lane) = (i / LANES, i % LANES);
            for (j, &c) in c.iter().enumerate().take(n) {
                fir[j] += c * b[0];
                cw[(blk * n + j) * LANES + lane] = c;
            }
            bt[blk * 2 * LANES + lane] = b[1] - b[0] * s.a1;
            bt[(blk * 2 + 1) * LANES + lane] = b[2] - b[0] * s.a2;
            a1[i] = s.a1;
            a2[i] = s.a2;
        }
        let z = vec![0.0; k];
        Runtime { fir, bt, a1, a2, w1: z.clone(), w2: z.clone(), inputs: n, cw, f1: z.clone(), f2: z }
    }
    /// A modal section's modal force from the newest inputs `x`: Σ_j c_j x_j, fused, in
    /// input order from zero (so the AVX2 form rounds alike).
    #[inline(always)]
    fn modal_force(c: &[f64], lane: usize, x: &[f64]) -> f64 {
        let mut f = 0.0;
        for (j, x) in x.iter().enumerate() {
            f = c[j * LANES + lane].mul_add(*x, f);
        }
        f
    }
    /// [`Runtime::run`] of the modal form.
    #[inline(always)]
    fn run_modal(&mut self, hist: &[f64], prime: bool) -> f64 {
        let n = self.inputs;
        let x = &hist[..n];
        let mut y = [0.0; LANES];
        for blk in 0..self.a1.len() / LANES {
            let c = &self.cw[blk * n * LANES..(blk + 1) * n * LANES];
            let b = &self.bt[blk * 2 * LANES..(blk + 1) * 2 * LANES];
            for (i, y) in y.iter_mut().enumerate() {
                let l = blk * LANES + i;
                let f = Self::modal_force(c, i, x);
                let (f1, f2) = if prime { (f, f) } else { (self.f1[l], self.f2[l]) };
                let u = b[LANES + i].mul_add(f2, b[i] * f1);
                let (a1, a2) = (self.a1[l], self.a2[l]);
                let v = if prime { u / (1.0 + a1 + a2) } else { recursion(u, a1, a2, self.w1[l], self.w2[l]) };
                self.w2[l] = if prime { v } else { self.w1[l] };
                self.w1[l] = v;
                self.f2[l] = f1;
                self.f1[l] = f;
                *y += v;
            }
        }
        (y[0] + y[1]) + (y[2] + y[3])
    }
    /// [`Runtime::run_block`] of the modal form.
    #[inline(always)]
    fn run_block_modal<const N: usize>(&mut self, rev: &[f64], len: usize, yv: &mut [[f64; LANES]]) {
        let yv = &mut yv[..len];
        yv.iter_mut().for_each(|y| *y = [0.0; LANES]);
        let blocks = self.cw.chunks_exact(N * LANES).zip(self.bt.chunks_exact(2 * LANES));
        let st = self.a1.chunks_exact(LANES).zip(self.a2.chunks_exact(LANES));
        let ws = self.w1.chunks_exact_mut(LANES).zip(self.w2.chunks_exact_mut(LANES));
        let fs = self.f1.chunks_exact_mut(LANES).zip(self.f2.chunks_exact_mut(LANES));
        for (((c, b), (a1, a2)), ((w1, w2), (f1, f2))) in blocks.zip(st).zip(ws.zip(fs)) {
            assert!(c.len() == N * LANES && b.len() == 2 * LANES && a1.len() == LANES && a2.len() == LANES);
            let mut w1v: [f64; LANES] = [w1[0], w1[1], w1[2], w1[3]];
            let mut w2v: [f64; LANES] = [w2[0], w2[1], w2[2], w2[3]];
            let mut f1v: [f64; LANES] = [f1[0], f1[1], f1[2], f1[3]];
            let mut f2v: [f64; LANES] = [f2[0], f2[1], f2[2], f2[3]];
            for (k, y) in yv.iter_mut().enumerate() {
                let at = (len - 1 - k) * N;
                let Some(x) = rev[at..].first_chunk::<N>() else { unreachable!("window {at} out of its block") };
                for i in 0..LANES {
                    let f = Self::modal_force(c, i, x);
                    let u = b[LANES + i].mul_add(f2v[i], b[i] * f1v[i]);
                    let v = recursion(u, a1[i], a2[i], w1v[i], w2v[i]);
                    w2v[i] = w1v[i];
                    w1v[i] = v;
                    f2v[i] = f1v[i];
                    f1v[i] = f;
                    y[i] += v;
                }
            }
            w1.copy_from_slice(&w1v);
            w2.copy_from_slice(&w2v);
            f1.copy_from_slice(&f1v);
            f2.copy_from_slice(&f2v);
        }
    }
    /// [`Runtime::run_block_modal`] with AVX2 and FMA intrinsics, the same operations in
    /// the same order (bit for bit the portable form's results).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn run_block_modal_avx2<const N: usize>(&mut self, rev: &[f64], len: usize, yv: &mut [[f64; LANES]]) {
        use std::arch::x86_64::*;
        let (load, store) = (load_lanes, store_lanes);
        let yv = &mut yv[..len];
        assert!(rev.len() >= (len + DIRECT_TAPS) * N);
        yv.iter_mut().for_each(|y| *y = [0.0; LANES]);
        let blocks = self.cw.chunks_exact(N * LANES).zip(self.bt.chunks_exact(2 * LANES));
        let st = self.a1.chunks_exact(LANES).zip(self.a2.chunks_exact(LANES));
        let ws = self.w1.chunks_exact_mut(LANES).zip(self.w2.chunks_exact_mut(LANES));
        let fs = self.f1.chunks_exact_mut(LANES).zip(self.f2.chunks_exact_mut(LANES));
        for (((c, b), (a1, a2)), ((w1, w2), (f1, f2))) in blocks.zip(st).zip(ws.zip(fs)) {
            let c: [__m256d; N] = std::array::from_fn(|j| load(&c[j * LANES..]));
            let (b1, b2) = (load(b), load(&b[LANES..]));
            let (a1, a2) = (load(a1), load(a2));
            let (mut w1v, mut w2v) = (load(w1), load(w2));
            let (mut f1v, mut f2v) = (load(f1), load(f2));
            for (k, y) in yv.iter_mut().enumerate() {
                let at = (len - 1 - k) * N;
                let x = &rev[at..at + N];
                let mut f = _mm256_setzero_pd();
                for j in 0..N {
                    f = _mm256_fmadd_pd(c[j], _mm256_set1_pd(x[j]), f);
                }
                let u = _mm256_fmadd_pd(b2, f2v, _mm256_mul_pd(b1, f1v));
                // `recursion`: −a₁·v(n−1) + (−a₂·v(n−2) + u), each fused.
                let v = _mm256_fnmadd_pd(a1, w1v, _mm256_fnmadd_pd(a2, w2v, u));
                w2v = w1v;
                w1v = v;
                f2v = f1v;
                f1v = f;
                let sum = _mm256_add_pd(load(y), v);
                store(y, sum);
            }
            store(w1, w1v);
            store(w2, w2v);
            store(f1, f1v);
            store(f2, f2v);
        }
    }
    /// Step every section on `hist` (the whole newest-first history; `prime`: set the
    /// states to the steady values for a constant input instead); the sum of their
    /// outputs (without the z⁰ taps, which are in `fir`).
    #[inline(always)]
    fn run(&mut self, hist: &[f64], prime: bool) -> f64 {
        if !self.cw.is_empty() {
            return self.run_modal(hist, prime);
        }
        let n = self.inputs;
        let (h1, h2) = (&hist[n..2 * n], &hist[2 * n..3 * n]);
        let mut y = [0.0; LANES];
        let blocks = self.bt.chunks_exact(2 * n * LANES);
        let st = self.a1.chunks_exact(LANES).zip(self.a2.chunks_exact(LANES));
        let ws = self.w1.chunks_exact_mut(LANES).zip(self.w2.chunks_exact_mut(LANES));
        for ((b, (a1, a2)), (w1, w2)) in blocks.zip(st).zip(ws) {
            let (b1, b2) = b.split_at(n * LANES);
            let mut u = [0.0; LANES];
            let mut u2 = [0.0; LANES];
            for (bt, h) in b1.chunks_exact(LANES).zip(h1) {
                for i in 0..LANES {
                    u[i] = bt[i].mul_add(*h, u[i]);
                }
            }
            for (bt, h) in b2.chunks_exact(LANES).zip(h2) {
                for i in 0..LANES {
                    u2[i] = bt[i].mul_add(*h, u2[i]);
                }
            }
            for i in 0..LANES {
                let u = u[i] + u2[i];
                let v = if prime { u / (1.0 + a1[i] + a2[i]) } else { recursion(u, a1[i], a2[i], w1[i], w2[i]) };
                w2[i] = if prime { v } else { w1[i] };
                w1[i] = v;
                y[i] += v;
            }
        }
        (y[0] + y[1]) + (y[2] + y[3])
    }
    /// [`Runtime::run`] over `len` samples at once: `rev` holds them newest first
    /// followed by the [`DIRECT_TAPS`] samples before (`inputs` values per sample), so
    /// sample k's window starts at `(len − 1 − k) · inputs`; each sample's lanes of the
    /// sections' sum go to `yv[k]`. The arithmetic of every sample is that of `run`
    /// (the same products, summed in the same order): only the loops are turned round,
    /// blocks of sections outside and samples inside, so that a block's numerators,
    /// poles and states stay in registers over the samples instead of being loaded
    /// and stored again for each.
    #[inline(always)]
    fn run_block<const N: usize>(&mut self, rev: &[f64], len: usize, yv: &mut [[f64; LANES]]) {
        if !self.cw.is_empty() {
            return self.run_block_modal::<N>(rev, len, yv);
        }
        let yv = &mut yv[..len];
        yv.iter_mut().for_each(|y| *y = [0.0; LANES]);
        let blocks = self.bt.chunks_exact(2 * N * LANES);
        let st = self.a1.chunks_exact(LANES).zip(self.a2.chunks_exact(LANES));
        let ws = self.w1.chunks_exact_mut(LANES).zip(self.w2.chunks_exact_mut(LANES));
        for ((b, (a1, a2)), (w1, w2)) in blocks.zip(st).zip(ws) {
            let (b1, b2) = b.split_at(N * LANES);
            // Lets the compiler drop the bounds checks of the loops below.
            assert!(b1.len() == N * LANES && b2.len() == N * LANES);
            let (a1, a2): (&[f64; LANES], &[f64; LANES]) = match (a1.try_into(), a2.try_into()) {
                (Ok(a1), Ok(a2)) => (a1, a2),
                _ => unreachable!("chunks of LANES"),
            };
            let mut w1v: [f64; LANES] = [w1[0], w1[1], w1[2], w1[3]];
            let mut w2v: [f64; LANES] = [w2[0], w2[1], w2[2], w2[3]];
            for (k, y) in yv.iter_mut().enumerate() {
                let at = (len - 1 - k) * N;
                let (Some(h1), Some(h2)) = (rev[at + N..].first_chunk::<N>(), rev[at + 2 * N..].first_chunk::<N>())
                else {
                    unreachable!("window {at} out of its block")
                };
                let mut u = [0.0; LANES];
                let mut u2 = [0.0; LANES];
                for j in 0..N {
                    for i in 0..LANES {
                        u[i] = b1[j * LANES + i].mul_add(h1[j], u[i]);
                    }
                }
                for j in 0..N {
                    for i in 0..LANES {
                        u2[i] = b2[j * LANES + i].mul_add(h2[j], u2[i]);
                    }
                }
                for i in 0..LANES {
                    let v = recursion(u[i] + u2[i], a1[i], a2[i], w1v[i], w2v[i]);
                    w2v[i] = w1v[i];
                    w1v[i] = v;
                    y[i] += v;
                }
            }
            w1.copy_from_slice(&w1v);
            w2.copy_from_slice(&w2v);
        }
    }
    /// [`Runtime::run_block`] written with AVX2 and FMA intrinsics (four sections a
    /// vector), because the compiler leaves the portable loops scalar once it has
    /// unrolled the inputs. The same fused multiply-adds in the same order as the
    /// portable form's `mul_add`, so its results are bit for bit those of the portable
    /// form (`tests/sensors.rs` compares the two builds).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn run_block_avx2<const N: usize>(&mut self, rev: &[f64], len: usize, yv: &mut [[f64; LANES]]) {
        if !self.cw.is_empty() {
            return self.run_block_modal_avx2::<N>(rev, len, yv);
        }
        use std::arch::x86_64::*;
        let (load, store) = (load_lanes, store_lanes);
        let yv = &mut yv[..len];
        assert!(rev.len() >= (len + DIRECT_TAPS) * N);
        yv.iter_mut().for_each(|y| *y = [0.0; LANES]);
        let blocks = self.bt.chunks_exact(2 * N * LANES);
        let st = self.a1.chunks_exact(LANES).zip(self.a2.chunks_exact(LANES));
        let ws = self.w1.chunks_exact_mut(LANES).zip(self.w2.chunks_exact_mut(LANES));
        for ((b, (a1, a2)), (w1, w2)) in blocks.zip(st).zip(ws) {
            let b1: [__m256d; N] = std::array::from_fn(|j| load(&b[j * LANES..]));
            let b2: [__m256d; N] = std::array::from_fn(|j| load(&b[(N + j) * LANES..]));
            let (a1, a2) = (load(a1), load(a2));
            let (mut w1v, mut w2v) = (load(w1), load(w2));
            for (k, y) in yv.iter_mut().enumerate() {
                let at = (len - 1 - k) * N;
                let h = &rev[at + N..at + 3 * N];
                let mut u = _mm256_setzero_pd();
                let mut u2 = _mm256_setzero_pd();
                for j in 0..N {
                    u = _mm256_fmadd_pd(b1[j], _mm256_set1_pd(h[j]), u);
                }
                for j in 0..N {
                    u2 = _mm256_fmadd_pd(b2[j], _mm256_set1_pd(h[N + j]), u2);
                }
                // `recursion`: −a₁·v(n−1) + (−a₂·v(n−2) + u), each fused.
                let v = _mm256_fnmadd_pd(a1, w1v, _mm256_fnmadd_pd(a2, w2v, _mm256_add_pd(u, u2)));
                w2v = w1v;
                w1v = v;
                let sum = _mm256_add_pd(load(y), v);
                store(y, sum);
            }
            store(w1, w1v);
            store(w2, w2v);
        }
    }
}

/// The first [`LANES`] values of `x` as a vector (the AVX2 kernels' loads).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn load_lanes(x: &[f64]) -> std::arch::x86_64::__m256d {
    let Some(c) = x.first_chunk::<LANES>() else { unreachable!("a lane chunk of {}", x.len()) };
    // SAFETY: `c` is 4 f64s; loadu has no alignment requirement.
    unsafe { std::arch::x86_64::_mm256_loadu_pd(c.as_ptr()) }
}

/// `v` into the first [`LANES`] values of `x`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn store_lanes(x: &mut [f64], v: std::arch::x86_64::__m256d) {
    let Some(c) = x.first_chunk_mut::<LANES>() else { unreachable!("a lane chunk of {}", x.len()) };
    // SAFETY: `c` is 4 f64s; storeu has no alignment requirement.
    unsafe { std::arch::x86_64::_mm256_storeu_pd(c.as_mut_ptr(), v) }
}

/// A section's recursion v = u − a₂·v(n−2) − a₁·v(n−1), as two fused multiply-adds in
/// this order: only the last waits on the previous sample's v (the chain that bounds a
/// block of sections stepped over many samples), and the AVX2 form
/// (`_mm256_fnmadd_pd`) rounds exactly alike.
#[inline(always)]
fn recursion(u: f64, a1: f64, a2: f64, w1: f64, w2: f64) -> f64 {
    (-a1).mul_add(w1, (-a2).mul_add(w2, u))
}

/// Σ a_i b_i over the shorter of the two, with eight partial sums (vectorisable, and
/// chains of dependent additions an eighth as long), fused multiply-adds.
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for i in 0..8 {
            acc[i] = x[i].mul_add(y[i], acc[i]);
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7])) + tail
}

/// [`dot`] with AVX2 and FMA intrinsics: its eight partial sums as two vectors, summed
/// in the same order, so bit for bit the same result.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn dot_avx2(a: &[f64], b: &[f64]) -> f64 {
    use std::arch::x86_64::*;
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    let mut lo = _mm256_setzero_pd();
    let mut hi = _mm256_setzero_pd();
    for (x, y) in ca.zip(cb) {
        // SAFETY: chunks of exactly 8 f64s; loadu has no alignment requirement.
        let (x0, x1, y0, y1) = unsafe {
            (
                _mm256_loadu_pd(x.as_ptr()),
                _mm256_loadu_pd(x[4..].as_ptr()),
                _mm256_loadu_pd(y.as_ptr()),
                _mm256_loadu_pd(y[4..].as_ptr()),
            )
        };
        lo = _mm256_fmadd_pd(x0, y0, lo);
        hi = _mm256_fmadd_pd(x1, y1, hi);
    }
    let mut acc = [0.0; 8];
    // SAFETY: `acc` holds 8 f64s.
    unsafe {
        _mm256_storeu_pd(acc.as_mut_ptr(), lo);
        _mm256_storeu_pd(acc[4..].as_mut_ptr(), hi);
    }
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7])) + tail
}

/// Proof that the CPU runs AVX2 and FMA instructions: made only by
/// [`Avx2Fma::detect`], so the AVX2 kernels cannot be reached from safe code on a CPU
/// without them. Every x86-64 CPU with AVX2 made since 2013 also has FMA3, but they are
/// separate CPUID bits; std caches the answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Avx2Fma(());

impl Avx2Fma {
    /// Some where this CPU has AVX2 and FMA, else None (always None off x86-64).
    pub fn detect() -> Option<Avx2Fma> {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            return Some(Avx2Fma(()));
        }
        None
    }
}

impl<const S: usize, const H: usize> Discrete<S, H> {
    /// One output sample from the input history (newest first). Inlined, so that it is
    /// compiled for the caller's target features (see [`crate::SensorBank::step`]).
    #[inline(always)]
    pub fn step(&mut self, hist: &[f64; H]) -> f64 {
        dot(&self.run.fir, hist) + self.run.run(hist, false)
    }
    /// [`Discrete::step`] for `len` samples: `rev` holds them newest first, followed by
    /// the [`DIRECT_TAPS`] samples before them (`H / DIRECT_TAPS` values a sample);
    /// output k goes to `out[k]`. `yv` is scratch of at least `len`. Bit for bit the
    /// same as `len` calls of `step` on the windows of `rev`.
    ///
    /// `wide`: run the AVX2 form, with the proof that the CPU has AVX2 and FMA
    /// ([`Avx2Fma::detect`]); None runs the baseline form. Both give the same samples
    /// bit for bit (`tests/sensors.rs`, `the_wide_and_the_baseline_step_agree_exactly`).
    #[inline(always)]
    pub fn step_block(
        &mut self,
        rev: &[f64],
        len: usize,
        out: &mut [f64],
        yv: &mut [[f64; LANES]],
        wide: Option<Avx2Fma>,
    ) {
        const { assert!(matches!(S / TAPS, 1 | 2 | 6) && S.is_multiple_of(TAPS) && H == DIRECT_TAPS * (S / TAPS)) };
        #[cfg(target_arch = "x86_64")]
        if wide.is_some() {
            // SAFETY: an `Avx2Fma` exists only where the CPU reports AVX2 and FMA.
            unsafe { self.step_block_avx2(rev, len, out, yv) };
            return;
        }
        let _ = wide;
        // S is a constant: the match folds to one call, with the inputs' loops unrolled.
        match S / TAPS {
            1 => self.run.run_block::<1>(rev, len, yv),
            2 => self.run.run_block::<2>(rev, len, yv),
            6 => self.run.run_block::<6>(rev, len, yv),
            n => unreachable!("no block stepping for {n} inputs"),
        }
        for (k, (o, y)) in out[..len].iter_mut().zip(yv.iter()).enumerate() {
            let at = (len - 1 - k) * (S / TAPS);
            let Some(window) = rev[at..].first_chunk::<H>() else { unreachable!("window {at} out of its block") };
            *o = dot(&self.run.fir, window) + ((y[0] + y[1]) + (y[2] + y[3]));
        }
    }
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn step_block_avx2(&mut self, rev: &[f64], len: usize, out: &mut [f64], yv: &mut [[f64; LANES]]) {
        match S / TAPS {
            1 => self.run.run_block_avx2::<1>(rev, len, yv),
            2 => self.run.run_block_avx2::<2>(rev, len, yv),
            6 => self.run.run_block_avx2::<6>(rev, len, yv),
            n => unreachable!("no block stepping for {n} inputs"),
        }
        for (k, (o, y)) in out[..len].iter_mut().zip(yv.iter()).enumerate() {
            let at = (len - 1 - k) * (S / TAPS);
            *o = dot_avx2(&self.run.fir, &rev[at..at + H]) + ((y[0] + y[1]) + (y[2] + y[3]));
        }
    }
    /// Set every state to its steady value for a constant input equal to `hist` (whose
    /// samples must all be equal): a run that starts under static load starts at rest.
    pub fn prime(&mut self, hist: &[f64; H]) {
        self.run.run(hist, true);
    }
    /// Every state to 0 (at rest under no input).
    pub(crate) fn reset(&mut self) {
        let r = &mut self.run;
        for x in r.w1.iter_mut().chain(&mut r.w2).chain(&mut r.f1).chain(&mut r.f2) {
            *x = 0.0;
        }
    }
    /// H_d(e^{jωT}) of input `j`.
    pub fn response(&self, j: usize, omega: f64, dt: f64) -> Complex64 {
        let n_in = H / DIRECT_TAPS;
        let zi: Vec<Complex64> = (0..DIRECT_TAPS).map(|m| Complex64::from_polar(1.0, -omega * dt * m as f64)).collect();
        let mut h: Complex64 = (0..DIRECT_TAPS).map(|m| zi[m] * self.direct[m * n_in + j]).sum();
        for s in &self.sections {
            let num: Complex64 = (0..TAPS).map(|m| zi[m] * s.b[m * n_in + j]).sum();
            h += num / (Complex64::new(1.0, 0.0) + zi[1] * s.a1 + zi[2] * s.a2);
        }
        h
    }
    /// Time for the slowest section to decay by e⁻⁷ (≈ 1e-3), s.
    pub fn settling_time(&self, dt: f64) -> f64 {
        self.sections
            .iter()
            .map(|s| {
                let r = largest_root(s.a1, s.a2);
                if r > 0.0 && r < 1.0 {
                    7.0 * dt / -r.ln()
                } else {
                    0.0
                }
            })
            .fold(0.0, f64::max)
    }
}

fn largest_root(a1: f64, a2: f64) -> f64 {
    let disc = a1 * a1 - 4.0 * a2;
    if disc < 0.0 {
        a2.max(0.0).sqrt()
    } else {
        ((-a1).abs() + disc.sqrt()) / 2.0
    }
}

/// Samples the realisation lags its continuous model by. The bank's users compensate
/// it in the stamps (see [`crate::SensorBank::delay_samples`]).
pub const DELAY_SAMPLES: usize = 8;

/// H(jω) e^{−jω D T}: the target of the realisation.
fn delayed(h: &dyn Continuous, j: usize, omega: f64, dt: f64) -> Complex64 {
    h.response(j, omega) * Complex64::from_polar(1.0, -omega * dt * DELAY_SAMPLES as f64)
}

/// The fit grid, Hz: log-spaced over the band plus points across each resonance.
fn grid(lo: f64, hi: f64, poles: &[Complex64], points: usize) -> Vec<f64> {
    let mut f: Vec<f64> = (0..points).map(|i| lo * (hi / lo).powf(i as f64 / (points - 1).max(1) as f64)).collect();
    for p in poles {
        let fn_ = p.norm() / std::f64::consts::TAU;
        let zeta = (-p.re / p.norm()).clamp(1e-4, 1.0);
        if p.im > 0.0 {
            for k in [-4.0, -2.0, -1.0, -0.5, -0.25, 0.0, 0.25, 0.5, 1.0, 2.0, 4.0] {
                let x = fn_ * (1.0 + k * zeta);
                if x > lo && x < hi {
                    f.push(x);
                }
            }
        }
    }
    f.sort_by(f64::total_cmp);
    f
}

/// Sections of the poles: complex pairs and pairs of real poles (an odd one alone); the
/// poles not folded, and the index in `poles` of each complex pair's section (the
/// first sections, in order).
fn denominators(poles: &[Complex64], dt: f64, fs: f64) -> (Vec<(f64, f64)>, usize, Vec<usize>) {
    let mut dens = vec![];
    let mut kept = vec![];
    let mut reals = vec![];
    let mut folded = 0;
    for (i, p) in poles.iter().enumerate() {
        if p.norm() / std::f64::consts::TAU > MAX_POLE_FRACTION * fs && p.im.abs() > 0.0 {
            folded += 1;
            continue;
        }
        let z = (p * dt).exp();
        if p.im.abs() > 0.0 {
            dens.push((-2.0 * z.re, z.norm_sqr()));
            kept.push(i);
        } else {
            reals.push(z.re);
        }
    }
    for c in reals.chunks(2) {
        match c {
            [a, b] => dens.push((-(a + b), a * b)),
            [a] => dens.push((-a, 0.0)),
            _ => {}
        }
    }
    (dens, folded, kept)
}

/// Realise `h` at `sample_rate` Hz with a direct FIR of [`DIRECT_TAPS`] taps. `band_low`
/// is the low end of the fit and of the stated accuracy (Hz); the high end is
/// [`BAND_FRACTION`] of the rate.
pub fn realise<const S: usize, const H: usize>(
    h: &dyn Continuous,
    sample_rate: f64,
    band_low: f64,
) -> Result<Discrete<S, H>, RealiseError> {
    realise_taps(h, sample_rate, band_low, DIRECT_TAPS)
}

/// [`realise`] with the shortest direct FIR that keeps the worst error within `budget`
/// (amplitude as a fraction, phase in degrees): [`SHORT_DIRECT_TAPS`] taps if their
/// measured [`Accuracy`] is within it, else [`DIRECT_TAPS`].
pub fn realise_within<const S: usize, const H: usize>(
    h: &dyn Continuous,
    sample_rate: f64,
    band_low: f64,
    budget: (f64, f64),
) -> Result<Discrete<S, H>, RealiseError> {
    let short = realise_taps(h, sample_rate, band_low, SHORT_DIRECT_TAPS)?;
    if short.accuracy.amplitude <= budget.0 && short.accuracy.phase_deg <= budget.1 {
        return Ok(short);
    }
    realise_taps(h, sample_rate, band_low, DIRECT_TAPS)
}

/// [`realise`] with `taps` direct FIR taps per input (3 ≤ taps ≤ [`DIRECT_TAPS`]).
fn realise_taps<const S: usize, const H: usize>(
    h: &dyn Continuous,
    sample_rate: f64,
    band_low: f64,
    taps: usize,
) -> Result<Discrete<S, H>, RealiseError> {
    let n_in = h.inputs();
    if n_in * TAPS != S || n_in * DIRECT_TAPS != H || !(TAPS..=DIRECT_TAPS).contains(&taps) {
        return Err(RealiseError::Shape { inputs: n_in, sections: S, history: H, taps });
    }
    let dt = 1.0 / sample_rate;
    let poles = h.poles();
    // NaN fails every comparison: `is_finite` first.
    if let Some(p) = poles.iter().find(|p| !p.re.is_finite() || !p.im.is_finite() || p.re >= 0.0) {
        return Err(RealiseError::UnstablePole(*p));
    }
    let (dens, folded, kept) = denominators(&poles, dt, sample_rate);
    let hi = BAND_FRACTION * sample_rate;
    // Fit a little beyond the stated band on both sides so its edges are not the
    // fit's edges.
    let fit_hi = (hi * 1.08).min(0.47 * sample_rate);
    let fit_lo = (band_low * 0.7).max(1e-3);
    let f = grid(fit_lo, fit_hi, &poles, 600);
    let cols = dens.len() * TAPS + taps;
    let rows = 2 * f.len();
    let mut sections: Vec<Section<S>> = dens.iter().map(|&(a1, a2)| Section { a1, a2, b: [0.0; S] }).collect();
    let mut direct = [0.0; H];
    // Basis values per frequency: z^-m / D_k and z^-m.
    let basis = |omega: f64| -> Vec<Complex64> {
        let zi: Vec<Complex64> = (0..taps).map(|m| Complex64::from_polar(1.0, -omega * dt * m as f64)).collect();
        let mut v = Vec::with_capacity(cols);
        for &(a1, a2) in &dens {
            let d = Complex64::new(1.0, 0.0) + zi[1] * a1 + zi[2] * a2;
            v.extend(zi[..TAPS].iter().map(|z| z / d));
        }
        v.extend(zi.iter().copied());
        v
    };
    // A modal model whose every realised section is one of its modes: one numerator
    // per mode, fitted jointly over the inputs.
    let weights = h.modal_weights().filter(|w| {
        w.len() == poles.len() && w.iter().flatten().all(|c| c.is_finite()) && w.iter().all(|r| r.len() == n_in)
    });
    if let (Some(w), true) = (&weights, kept.len() == dens.len()) {
        let weights: Vec<Vec<f64>> = kept.iter().map(|&k| w[k].clone()).collect();
        let (numerators, fir) = fit_modal(h, &weights, &dens, &f, dt, taps)?;
        for (s, (c, b)) in sections.iter_mut().zip(weights.iter().zip(&numerators)) {
            for (j, c) in c.iter().enumerate() {
                for (m, b) in b.iter().enumerate() {
                    s.b[m * n_in + j] = c * b;
                }
            }
        }
        for (j, taps) in fir.iter().enumerate() {
            for (m, t) in taps.iter().enumerate() {
                direct[m * n_in + j] = *t;
            }
        }
        let modal = Modal { weights, numerators };
        return Ok(finish(h, sections, direct, Some(modal), (poles.len(), folded, taps), dt, band_low, hi));
    }
    let rows_basis: Vec<Vec<Complex64>> = f.iter().map(|fr| basis(std::f64::consts::TAU * fr)).collect();
    let dc_basis = basis(0.0);
    for j in 0..n_in {
        let target: Vec<Complex64> = f.iter().map(|fr| delayed(h, j, std::f64::consts::TAU * fr, dt)).collect();
        let scale = target.iter().map(|t| t.norm()).fold(0.0, f64::max);
        if scale == 0.0 {
            continue; // an input with no path: all taps stay 0
        }
        let mut a = DMatrix::<f64>::zeros(rows, cols);
        let mut b = DVector::<f64>::zeros(rows);
        for (i, (t, bv)) in target.iter().zip(&rows_basis).enumerate() {
            // Relative weighting, floored so that a deep antiresonance does not take
            // over the whole fit.
            let w = 1.0 / t.norm().max(1e-6 * scale);
            for (c, v) in bv.iter().enumerate() {
                a[(2 * i, c)] = v.re * w;
                a[(2 * i + 1, c)] = v.im * w;
            }
            b[2 * i] = t.re * w;
            b[2 * i + 1] = t.im * w;
        }
        // The static response, exact.
        let c: Vec<f64> = dc_basis.iter().map(|v| v.re).collect();
        let x = constrained_lsq(&a, &b, &c, h.response(j, 0.0).re)?;
        for (k, s) in sections.iter_mut().enumerate() {
            for m in 0..TAPS {
                s.b[m * n_in + j] = x[k * TAPS + m];
            }
        }
        for m in 0..taps {
            let c = dens.len() * TAPS + m;
            direct[m * n_in + j] = x[c];
        }
    }
    Ok(finish(h, sections, direct, None, (poles.len(), folded, taps), dt, band_low, hi))
}

/// The realisation with its stepping form and its measured accuracy.
#[allow(clippy::too_many_arguments)]
fn finish<const S: usize, const H: usize>(
    h: &dyn Continuous,
    sections: Vec<Section<S>>,
    direct: [f64; H],
    modal: Option<Modal>,
    (poles, folded, taps): (usize, usize, usize),
    dt: f64,
    band_low: f64,
    hi: f64,
) -> Discrete<S, H> {
    // Only the realised taps: the dot products read no more of the history than they need.
    let run = Runtime::of(&sections, &direct[..taps * (S / TAPS)], modal.as_ref());
    let mut d = Discrete {
        sections,
        direct,
        run,
        taps,
        realised_poles: poles - folded,
        folded_poles: folded,
        accuracy: Accuracy::default(),
        modal,
    };
    d.accuracy = accuracy(&d, h, dt, band_low, hi);
    d
}

/// A modal fit: each section's numerator, each input's FIR taps.
type ModalFit = (Vec<[f64; TAPS]>, Vec<Vec<f64>>);

/// The joint least squares of a modal model: for every section k one numerator β_k
/// (3 taps) shared by the inputs, weighted by c_kj, and for every input j its direct
/// FIR φ_j, so that Σ_k c_kj β_k(z)/a_k(z) + φ_j(z) ≈ H_j(jω) e^{−jωDT} over the grid
/// `f` (Hz), every input's rows weighted by 1/|H_j| as in [`realise`]. The static
/// response is exact as there, in the form the modal structure gives it: each section's
/// numerator has β_k(1) = 0 (its mode's G_k(0) = 0) and each FIR sums to H_j(0) (what
/// the folded modes, if any, leave: 0 for accelerances), so the taps z⁰ are eliminated.
///
/// The direct FIRs enter only their own input's rows, so they are projected out input
/// by input (thin QR of each FIR's columns) and the numerators solved from the stacked
/// projected rows (nalgebra's SVD on unit-norm columns): a 2K-column problem instead of
/// one of 2K + (taps − 1)·inputs columns. Returns the numerators (z⁰, z⁻¹, z⁻²) and each
/// input's `taps` FIR taps.
fn fit_modal(
    h: &dyn Continuous,
    weights: &[Vec<f64>],
    dens: &[(f64, f64)],
    f: &[f64],
    dt: f64,
    taps: usize,
) -> Result<ModalFit, RealiseError> {
    let n_in = h.inputs();
    let nk = 2 * dens.len();
    let nf = taps - 1;
    let one = Complex64::new(1.0, 0.0);
    // Per frequency: the sections' bases (z⁻ᵐ − 1)/a_k(z), m = 1, 2, and the FIR's z⁻ᵐ − 1.
    let bases: Vec<(Vec<Complex64>, Vec<Complex64>)> = f
        .iter()
        .map(|fr| {
            let omega = std::f64::consts::TAU * fr;
            let zi: Vec<Complex64> =
                (0..taps.max(TAPS)).map(|m| Complex64::from_polar(1.0, -omega * dt * m as f64)).collect();
            let sec = dens
                .iter()
                .flat_map(|&(a1, a2)| {
                    let d = one + zi[1] * a1 + zi[2] * a2;
                    [(zi[1] - one) / d, (zi[2] - one) / d]
                })
                .collect();
            (sec, zi[1..taps].iter().map(|z| z - one).collect())
        })
        .collect();
    let rows = 2 * f.len();
    struct Input {
        b: DMatrix<f64>,
        fir: DMatrix<f64>,
        rhs: DVector<f64>,
        static_: f64,
    }
    let mut inputs: Vec<Option<Input>> = vec![];
    // Every section's weight at each input, input by input.
    let columns: Vec<Vec<f64>> = (0..n_in).map(|j| weights.iter().map(|w| w[j]).collect()).collect();
    for (j, column) in columns.iter().enumerate() {
        let target: Vec<Complex64> = f.iter().map(|fr| delayed(h, j, std::f64::consts::TAU * fr, dt)).collect();
        let scale = target.iter().map(|t| t.norm()).fold(0.0, f64::max);
        let static_ = h.response(j, 0.0).re;
        if scale == 0.0 {
            inputs.push(None); // an input with no path
            continue;
        }
        let mut b = DMatrix::<f64>::zeros(rows, nk);
        let mut fir = DMatrix::<f64>::zeros(rows, nf);
        let mut rhs = DVector::<f64>::zeros(rows);
        for (i, (t, (sec, taps))) in target.iter().zip(&bases).enumerate() {
            let w = 1.0 / t.norm().max(1e-6 * scale);
            for (c, v) in sec.iter().enumerate() {
                let v = v * column[c / 2] * w;
                b[(2 * i, c)] = v.re;
                b[(2 * i + 1, c)] = v.im;
            }
            for (c, v) in taps.iter().enumerate() {
                fir[(2 * i, c)] = v.re * w;
                fir[(2 * i + 1, c)] = v.im * w;
            }
            let t = (t - static_) * w;
            rhs[2 * i] = t.re;
            rhs[2 * i + 1] = t.im;
        }
        inputs.push(Some(Input { b, fir, rhs, static_ }));
    }
    // The numerators, from every input's rows with its FIR projected out.
    let mut beta = DVector::<f64>::zeros(nk);
    let used: Vec<&Input> = inputs.iter().flatten().collect();
    if nk > 0 && !used.is_empty() {
        let mut a = DMatrix::<f64>::zeros(rows * used.len(), nk);
        let mut r = DVector::<f64>::zeros(rows * used.len());
        for (u, inp) in used.iter().enumerate() {
            let q = inp.fir.clone().qr().q();
            let qt = q.transpose();
            let pb = &inp.b - &q * (&qt * &inp.b);
            let pr = &inp.rhs - &q * (&qt * &inp.rhs);
            a.view_mut((u * rows, 0), (rows, nk)).copy_from(&pb);
            r.rows_mut(u * rows, rows).copy_from(&pr);
        }
        beta = scaled_lsq(a, &r)?;
    }
    let numerators = (0..dens.len())
        .map(|k| {
            let (b1, b2) = (beta[2 * k], beta[2 * k + 1]);
            [-b1 - b2, b1, b2]
        })
        .collect();
    let mut firs = vec![vec![0.0; taps]; n_in];
    for (taps, inp) in firs.iter_mut().zip(&inputs) {
        let Some(inp) = inp else { continue };
        let phi = scaled_lsq(inp.fir.clone(), &(&inp.rhs - &inp.b * &beta))?;
        taps[1..].copy_from_slice(phi.as_slice());
        taps[0] = inp.static_ - phi.iter().sum::<f64>();
    }
    Ok((numerators, firs))
}

/// Least squares `a x ≈ b` by nalgebra's SVD on unit-norm columns (for the conditioning).
fn scaled_lsq(mut a: DMatrix<f64>, b: &DVector<f64>) -> Result<DVector<f64>, RealiseError> {
    let norms: Vec<f64> = (0..a.ncols()).map(|n| a.column(n).norm().max(1e-300)).collect();
    for (n, v) in norms.iter().enumerate() {
        a.column_mut(n).scale_mut(1.0 / v);
    }
    let mut y = a.svd(true, true).solve(b, 1e-14).map_err(RealiseError::LeastSquares)?;
    for (n, v) in norms.iter().enumerate() {
        y[n] /= v;
    }
    Ok(y)
}

/// Least squares `a x ≈ b` subject to one exact linear constraint `c · x = d`,
/// by eliminating the unknown with the largest |c_k| (the rest by nalgebra's SVD on
/// unit-norm columns, for the conditioning).
fn constrained_lsq(a: &DMatrix<f64>, b: &DVector<f64>, c: &[f64], d: f64) -> Result<DVector<f64>, RealiseError> {
    let cols = a.ncols();
    let k = (0..cols).max_by(|&i, &j| c[i].abs().total_cmp(&c[j].abs())).ok_or(RealiseError::NoUnknowns)?;
    let keep: Vec<usize> = (0..cols).filter(|&i| i != k).collect();
    let mut ar = DMatrix::<f64>::zeros(a.nrows(), keep.len());
    for (n, &i) in keep.iter().enumerate() {
        let col = a.column(i) - a.column(k) * (c[i] / c[k]);
        ar.set_column(n, &col);
    }
    let br = b - a.column(k) * (d / c[k]);
    let norms: Vec<f64> = (0..keep.len()).map(|n| ar.column(n).norm().max(1e-300)).collect();
    for (n, v) in norms.iter().enumerate() {
        ar.column_mut(n).scale_mut(1.0 / v);
    }
    let y = ar.svd(true, true).solve(&br, 1e-14).map_err(RealiseError::LeastSquares)?;
    let mut x = DVector::<f64>::zeros(cols);
    for (n, &i) in keep.iter().enumerate() {
        x[i] = y[n] / norms[n];
    }
    x[k] = (d - keep.iter().map(|&i| c[i] * x[i]).sum::<f64>()) / c[k];
    Ok(x)
}

/// Worst amplitude and phase error of `d` against `h` over [lo, hi] Hz, on a grid
/// denser than the fit's and offset from it. Inputs without a path are skipped.
pub fn accuracy<const S: usize, const H: usize>(
    d: &Discrete<S, H>,
    h: &dyn Continuous,
    dt: f64,
    lo: f64,
    hi: f64,
) -> Accuracy {
    let poles = h.poles();
    let f: Vec<f64> = grid(lo, hi, &poles, 2003).iter().map(|x| (x * 1.000_37).min(hi)).collect();
    let mut acc = Accuracy { amplitude: 0.0, phase_deg: 0.0, band_hz: (lo, hi) };
    for j in 0..h.inputs() {
        let t: Vec<Complex64> = f.iter().map(|fr| delayed(h, j, std::f64::consts::TAU * fr, dt)).collect();
        let scale = t.iter().map(|x| x.norm()).fold(0.0, f64::max);
        if scale == 0.0 {
            continue;
        }
        for (fr, tv) in f.iter().zip(&t) {
            let r = d.response(j, std::f64::consts::TAU * fr, dt) / tv;
            acc.amplitude = acc.amplitude.max((r.norm() - 1.0).abs());
            acc.phase_deg = acc.phase_deg.max(r.arg().abs().to_degrees());
        }
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One accelerance mode: s² / (s² + 2ζωs + ω²).
    struct Mode {
        f: f64,
        zeta: f64,
    }
    impl Continuous for Mode {
        fn poles(&self) -> Vec<Complex64> {
            let w = std::f64::consts::TAU * self.f;
            vec![Complex64::new(-self.zeta * w, w * (1.0 - self.zeta * self.zeta).sqrt())]
        }
        fn inputs(&self) -> usize {
            1
        }
        fn response(&self, _j: usize, omega: f64) -> Complex64 {
            let w = std::f64::consts::TAU * self.f;
            let s = Complex64::new(0.0, omega);
            s * s / (s * s + s * 2.0 * self.zeta * w + w * w)
        }
    }

    #[test]
    fn single_modes_across_the_band_are_matched_and_static_is_zero() {
        for f in [80.0, 700.0, 3000.0, 8000.0, 10500.0, 14000.0] {
            let m = Mode { f, zeta: 0.02 };
            let d: Discrete<3, 16> = realise(&m, 25600.0, 50.0).expect("realise");
            // In-band modes to 0.1 %; a mode above the band (14 kHz, no section) only
            // through the FIR taps, to 1 %.
            let tol = if f < 12000.0 { 0.001 } else { 0.01 };
            assert!(d.accuracy.amplitude < tol && d.accuracy.phase_deg < 100.0 * tol, "{f} Hz: {:?}", d.accuracy);
            assert_eq!(d.folded_poles, usize::from(f > 12000.0));
            assert!(d.response(0, 0.0, 1.0 / 25600.0).norm() < 1e-12, "{f} Hz static");
        }
    }

    /// Two modes seen from two inputs with different participations.
    struct TwoInputs;
    impl Continuous for TwoInputs {
        fn poles(&self) -> Vec<Complex64> {
            [(120.0, 0.02), (2500.0, 0.03), (9000.0, 0.02)]
                .iter()
                .map(|&(f, z): &(f64, f64)| {
                    let w = std::f64::consts::TAU * f;
                    Complex64::new(-z * w, w * (1.0 - z * z).sqrt())
                })
                .collect()
        }
        fn inputs(&self) -> usize {
            2
        }
        fn response(&self, j: usize, omega: f64) -> Complex64 {
            let s = Complex64::new(0.0, omega);
            let part = [[0.3, -0.2], [0.5, 0.4], [-0.1, 0.7]];
            [(120.0, 0.02), (2500.0, 0.03), (9000.0, 0.02)]
                .iter()
                .zip(part)
                .map(|(&(f, z), p): (&(f64, f64), [f64; 2])| {
                    let w = std::f64::consts::TAU * f;
                    p[j] * s * s / (s * s + s * 2.0 * z * w + w * w)
                })
                .sum()
        }
    }

    /// [`TwoInputs`] declared as the modal model it is.
    struct TwoInputsModal;
    impl Continuous for TwoInputsModal {
        fn poles(&self) -> Vec<Complex64> {
            TwoInputs.poles()
        }
        fn inputs(&self) -> usize {
            2
        }
        fn response(&self, j: usize, omega: f64) -> Complex64 {
            TwoInputs.response(j, omega)
        }
        fn modal_weights(&self) -> Option<Vec<Vec<f64>>> {
            Some(vec![vec![0.3, -0.2], vec![0.5, 0.4], vec![-0.1, 0.7]])
        }
    }

    #[test]
    fn the_stepping_form_equals_the_fitted_sections() {
        let d: Discrete<6, 32> = realise(&TwoInputs, 25600.0, 50.0).expect("realise");
        assert!(d.modal.is_none());
        stepping_form_equals_fitted_sections(d);
    }

    /// A modal model gets one numerator per mode, shared by the inputs: it matches its
    /// model as closely as the per-input fit does, and its stepping form (modal forces)
    /// is the fitted sections' transfer function.
    #[test]
    fn a_modal_model_shares_its_numerators_and_steps_as_fitted() {
        let full: Discrete<6, 32> = realise(&TwoInputs, 25600.0, 50.0).expect("realise");
        let d: Discrete<6, 32> = realise(&TwoInputsModal, 25600.0, 50.0).expect("realise");
        let m = d.modal.as_ref().expect("modal form");
        assert_eq!((m.numerators.len(), d.sections.len()), (3, 3));
        for (s, (c, b)) in d.sections.iter().zip(m.weights.iter().zip(&m.numerators)) {
            for (j, c) in c.iter().enumerate() {
                for (t, b) in b.iter().enumerate() {
                    assert_eq!(s.b[t * 2 + j], c * b);
                }
            }
            assert!(b.iter().sum::<f64>().abs() < 1e-12 * b.iter().map(|x| x.abs()).sum::<f64>(), "{b:?}");
        }
        assert!(d.accuracy.amplitude < 1e-3 && d.accuracy.phase_deg < 0.1, "{:?}", d.accuracy);
        assert!(d.accuracy.amplitude < 3.0 * full.accuracy.amplitude, "{:?} {:?}", d.accuracy, full.accuracy);
        for j in 0..2 {
            assert!(d.response(j, 0.0, 1.0 / 25600.0).norm() < 1e-12, "input {j} static");
        }
        // Primed on a static load, it starts at rest (the modal forces' states too).
        let mut p = d.clone();
        let h: [f64; 32] = [1000.0, -400.0].repeat(16).try_into().expect("32");
        p.prime(&h);
        for _ in 0..100 {
            assert!(p.step(&h).abs() < 1e-6);
        }
        stepping_form_equals_fitted_sections(d);
    }

    fn stepping_form_equals_fitted_sections(mut d: Discrete<6, 32>) {
        // The fitted form, stepped directly: w_k = Σ b x − a1 w_k(n−1) − a2 w_k(n−2).
        let mut w = vec![(0.0, 0.0); d.sections.len()];
        let mut hist = [0.0; 32];
        let mut peak: f64 = 0.0;
        let mut worst: f64 = 0.0;
        for n in 0..20_000 {
            let t = n as f64 / 25600.0;
            let x = [
                1000.0 * (std::f64::consts::TAU * 333.0 * t).sin() + 50.0 * (std::f64::consts::TAU * 7100.0 * t).cos(),
                -400.0 + 300.0 * (std::f64::consts::TAU * 2480.0 * t).sin(),
            ];
            hist.copy_within(0..30, 2);
            hist[..2].copy_from_slice(&x);
            if n == 0 {
                hist = [x[0], x[1]].repeat(16).try_into().expect("32");
                d.prime(&hist);
                for (s, w) in d.sections.iter().zip(&mut w) {
                    let u: f64 = s.b.iter().zip(&hist).map(|(b, h)| b * h).sum();
                    let v = u / (1.0 + s.a1 + s.a2);
                    *w = (v, v);
                }
            }
            let mut want: f64 = d.direct.iter().zip(&hist).map(|(b, h)| b * h).sum();
            for (s, w) in d.sections.iter().zip(&mut w) {
                let u: f64 = s.b.iter().zip(&hist).map(|(b, h)| b * h).sum();
                let v = u - s.a1 * w.0 - s.a2 * w.1;
                *w = (v, w.0);
                want += v;
            }
            let got = d.step(&hist);
            peak = peak.max(want.abs());
            worst = worst.max((got - want).abs());
        }
        assert!(peak > 1.0 && worst < 1e-11 * peak, "worst {worst:e} on a peak of {peak}");
    }

    /// The shorter FIR is taken where it keeps the realisation within the budget, and
    /// then only its taps are fitted and stepped; a budget it misses gets the full FIR.
    #[test]
    fn the_short_fir_is_taken_only_within_its_budget() {
        let m = Mode { f: 3000.0, zeta: 0.02 };
        let short: Discrete<3, 16> = realise_within(&m, 25600.0, 50.0, (1e-3, 0.1)).expect("short");
        assert_eq!(short.taps, SHORT_DIRECT_TAPS);
        assert!(short.accuracy.amplitude <= 1e-3 && short.accuracy.phase_deg <= 0.1, "{:?}", short.accuracy);
        assert!(short.direct[SHORT_DIRECT_TAPS..].iter().all(|&x| x == 0.0));
        assert!(short.direct[SHORT_DIRECT_TAPS - 1] != 0.0, "the last tap is fitted");
        let full: Discrete<3, 16> = realise(&m, 25600.0, 50.0).expect("full");
        let strict: Discrete<3, 16> =
            realise_within(&m, 25600.0, 50.0, (0.5 * short.accuracy.amplitude, 1.0)).expect("strict");
        assert_eq!((strict.taps, full.taps), (DIRECT_TAPS, DIRECT_TAPS));
        assert_eq!(strict, full);
        assert!(full.accuracy.amplitude < short.accuracy.amplitude, "{:?} {:?}", full.accuracy, short.accuracy);
        // Stepped with its 12 taps, per input and as a modal model (a budget that
        // all meet; TwoInputs with 12 taps misses the 0.1 % one).
        let any = (1.0, 90.0);
        for modal in [false, true] {
            let d: Discrete<6, 32> = match modal {
                false => realise_within(&TwoInputs, 25600.0, 50.0, any),
                true => realise_within(&TwoInputsModal, 25600.0, 50.0, any),
            }
            .expect("two inputs");
            assert_eq!((d.taps, d.modal.is_some()), (SHORT_DIRECT_TAPS, modal), "{:?}", d.accuracy);
            stepping_form_equals_fitted_sections(d);
        }
    }

    #[test]
    fn a_constant_input_after_priming_gives_the_static_output() {
        let m = Mode { f: 500.0, zeta: 0.03 };
        let mut d: Discrete<3, 16> = realise(&m, 25600.0, 50.0).expect("realise");
        let h = [1000.0; 16];
        d.prime(&h);
        for _ in 0..100 {
            assert!(d.step(&h).abs() < 1e-5);
        }
    }
}
