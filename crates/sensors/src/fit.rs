//! Rational fits of measured FRFs by vector fitting (Gustavsen & Semlyen, "Rational
//! approximation of frequency domain responses by vector fitting", IEEE Trans. Power
//! Delivery 14(3), 1999), so that a measured path runs through the same exact-pole
//! discretisation as a modal one ([`super::discrete`]).
//!
//! Why a rational fit rather than an FIR from the IFFT of the data: an accelerance of a
//! lightly damped housing rings for hundreds of milliseconds (a 100 Hz mode at 2 %
//! damping decays by e⁻⁷ in 0.9 s): an FIR holding that is ~20 000 taps per input at
//! 25.6 kHz, 120 000 multiply-adds per sample per sensor, and its windowing smears the
//! resonances; a fit of 20 poles is one 2nd-order section per pole pair, stable by
//! construction (unstable poles are flipped into the left half-plane, as in the paper),
//! causal, and its residual against the data is a number that can be stated and
//! checked. Data that no stable causal model explains (non-causal or corrupt) shows up
//! as a large residual, which is an error pointing at the worst data line.
//!
//! All inputs of a sensor share one set of poles (the housing's modes); the pole
//! identification solves each input's least squares by QR and stacks only the rows of
//! the shared unknowns (the "fast" form of Deschrijver, Mrozowski, Dhaene & De Zutter,
//! IEEE MWCL 18(6), 2008). Rows are weighted by 1/|H| (relative error), with |H|
//! floored at 0.1 % of each input's peak so noise at a deep antiresonance does not rule.
//! Linear algebra is nalgebra's (QR, SVD, eigenvalues); the fitting itself is written
//! here because no maintained Rust crate implements vector fitting (the reference
//! implementations are Gustavsen's MATLAB `vectfit3` and Python ports such as
//! scikit-rf's).

use nalgebra::{DMatrix, DVector};
use rustfft::num_complex::Complex64;

use super::discrete::{self, Continuous};
use super::{FrfPath, PathReport, SensorError, INPUTS, INPUT_NAMES};

/// Iterations of the pole relocation.
const ITERATIONS: usize = 12;
/// Floor of |H| in the weights, as a fraction of the input's peak.
const WEIGHT_FLOOR: f64 = 1e-3;

/// Why [`vector_fit`] found no model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// Fewer than `poles` + 2 frequencies.
    #[error("{frequencies} frequencies are too few for {poles} poles")]
    TooFewFrequencies {
        /// Frequencies of the data.
        frequencies: usize,
        /// Poles asked for.
        poles: usize,
    },
    /// Every input's FRF is zero at every frequency.
    #[error("every FRF is zero")]
    AllZero,
    /// nalgebra's SVD could not solve for the relocated poles (its message).
    #[error("pole identification failed: {0}")]
    PoleIdentification(&'static str),
    /// The relocated poles stopped being finite.
    #[error("pole relocation diverged")]
    PoleRelocationDiverged,
    /// nalgebra's SVD could not solve for the residues (its message).
    #[error("residue identification failed: {0}")]
    ResidueIdentification(&'static str),
}

/// H_j(s) = Σ_k r_kj / (s − p_k) (+ the conjugate term for a complex p_k) + d_j.
#[derive(Debug, Clone, PartialEq)]
pub struct Rational {
    /// One pole of each conjugate pair (Im > 0), or a real pole (Im = 0), rad/s.
    pub poles: Vec<Complex64>,
    /// Residues per pole and input.
    pub residues: Vec<[Complex64; INPUTS]>,
    /// Direct terms per input.
    pub direct: [f64; INPUTS],
}

impl Continuous for Rational {
    fn poles(&self) -> Vec<Complex64> {
        self.poles.clone()
    }
    fn inputs(&self) -> usize {
        INPUTS
    }
    fn response(&self, j: usize, omega: f64) -> Complex64 {
        let s = Complex64::new(0.0, omega);
        let mut h = Complex64::new(self.direct[j], 0.0);
        for (p, r) in self.poles.iter().zip(&self.residues) {
            h += r[j] / (s - p);
            if p.im != 0.0 {
                h += r[j].conj() / (s - p.conj());
            }
        }
        h
    }
}

/// Real basis of the poles at s: per complex pair 1/(s−a) + 1/(s−a*) and
/// j/(s−a) − j/(s−a*); per real pole 1/(s−a).
fn basis(poles: &[Complex64], s: Complex64) -> Vec<Complex64> {
    let j = Complex64::new(0.0, 1.0);
    let mut v = Vec::with_capacity(2 * poles.len());
    for p in poles {
        if p.im != 0.0 {
            let (u, w) = (1.0 / (s - p), 1.0 / (s - p.conj()));
            v.push(u + w);
            v.push(j * u - j * w);
        } else {
            v.push(1.0 / (s - p));
        }
    }
    v
}

/// Pairs and real poles from eigenvalues: one of each pair (Im > 0), stable.
fn poles_of(eig: &[Complex64]) -> Vec<Complex64> {
    let mut out = vec![];
    for e in eig {
        let e = if e.re > 0.0 { Complex64::new(-e.re, e.im) } else { *e };
        if e.im.abs() <= 1e-9 * e.norm().max(1e-300) {
            out.push(Complex64::new(e.re.min(-1e-9), 0.0));
        } else if e.im > 0.0 {
            out.push(e);
        }
    }
    out.sort_by(|a, b| a.im.total_cmp(&b.im));
    out
}

fn real_rows(m: &mut DMatrix<f64>, row: usize, vals: &[Complex64], w: f64) {
    for (c, v) in vals.iter().enumerate() {
        m[(2 * row, c)] = v.re * w;
        m[(2 * row + 1, c)] = v.im * w;
    }
}

/// Vector-fit `h` (per frequency, per input) at `omega` (rad/s) with `n` poles.
pub fn vector_fit(omega: &[f64], h: &[[Complex64; INPUTS]], n: usize) -> Result<Rational, FitError> {
    let nf = omega.len();
    if nf < n + 2 {
        return Err(FitError::TooFewFrequencies { frequencies: nf, poles: n });
    }
    let w0 = omega.iter().copied().fold(0.0, f64::max);
    let s: Vec<Complex64> = omega.iter().map(|w| Complex64::new(0.0, w / w0)).collect();
    let peaks: Vec<f64> = (0..INPUTS).map(|j| h.iter().map(|x| x[j].norm()).fold(0.0, f64::max)).collect();
    let weight = |i: usize, j: usize| 1.0 / h[i][j].norm().max(WEIGHT_FLOOR * peaks[j]);
    let active: Vec<usize> = (0..INPUTS).filter(|&j| peaks[j] > 0.0).collect();
    if active.is_empty() {
        return Err(FitError::AllZero);
    }
    // Starting poles: complex pairs spread over the band, lightly damped (the paper's §4).
    let (lo, hi) = (omega[0] / w0, 1.0);
    let pairs = n / 2;
    let mut poles: Vec<Complex64> = (0..pairs)
        .map(|k| {
            let b = lo + (hi - lo) * (k as f64 + 0.5) / pairs as f64;
            Complex64::new(-b / 100.0, b)
        })
        .collect();
    if n % 2 == 1 {
        poles.push(Complex64::new(-lo.max(1e-3), 0.0));
    }
    for _ in 0..ITERATIONS {
        let phi: Vec<Vec<Complex64>> = s.iter().map(|&si| basis(&poles, si)).collect();
        let np = phi[0].len();
        let mut stacked: Vec<(DMatrix<f64>, DVector<f64>)> = vec![];
        for &j in &active {
            let cols = 2 * np + 1;
            let mut a = DMatrix::<f64>::zeros(2 * nf, cols);
            let mut b = DVector::<f64>::zeros(2 * nf);
            for i in 0..nf {
                let w = weight(i, j);
                let mut row: Vec<Complex64> = phi[i].clone();
                row.push(Complex64::new(1.0, 0.0));
                row.extend(phi[i].iter().map(|p| -h[i][j] * p));
                real_rows(&mut a, i, &row, w);
                b[2 * i] = h[i][j].re * w;
                b[2 * i + 1] = h[i][j].im * w;
            }
            let qr = a.qr();
            let r = qr.r();
            let qtb = qr.q().transpose() * b;
            let r22 = r.view((np + 1, np + 1), (np, np)).into_owned();
            let rhs = qtb.rows(np + 1, np).into_owned();
            stacked.push((r22, rhs));
        }
        let rows = stacked.len() * np;
        let mut a = DMatrix::<f64>::zeros(rows, np);
        let mut b = DVector::<f64>::zeros(rows);
        for (k, (r, q)) in stacked.iter().enumerate() {
            a.view_mut((k * np, 0), (np, np)).copy_from(r);
            b.rows_mut(k * np, np).copy_from(q);
        }
        let ct = a.svd(true, true).solve(&b, 1e-15).map_err(FitError::PoleIdentification)?;
        // Zeros of σ(s) = 1 + Σ c̃ φ: eigenvalues of A − b c̃ᵀ in real form.
        let mut m = DMatrix::<f64>::zeros(np, np);
        let mut bv = DVector::<f64>::zeros(np);
        let mut k = 0;
        for p in &poles {
            if p.im != 0.0 {
                m[(k, k)] = p.re;
                m[(k, k + 1)] = p.im;
                m[(k + 1, k)] = -p.im;
                m[(k + 1, k + 1)] = p.re;
                bv[k] = 2.0;
                k += 2;
            } else {
                m[(k, k)] = p.re;
                bv[k] = 1.0;
                k += 1;
            }
        }
        let z = m - bv * ct.transpose();
        let eig: Vec<Complex64> = z.complex_eigenvalues().iter().copied().collect();
        if eig.iter().any(|e| !e.re.is_finite() || !e.im.is_finite()) {
            return Err(FitError::PoleRelocationDiverged);
        }
        poles = poles_of(&eig);
    }
    // Residues with the poles fixed.
    let phi: Vec<Vec<Complex64>> = s.iter().map(|&si| basis(&poles, si)).collect();
    let np = phi[0].len();
    let mut residues = vec![[Complex64::new(0.0, 0.0); INPUTS]; poles.len()];
    let mut direct = [0.0; INPUTS];
    for &j in &active {
        let mut a = DMatrix::<f64>::zeros(2 * nf, np + 1);
        let mut b = DVector::<f64>::zeros(2 * nf);
        for i in 0..nf {
            let w = weight(i, j);
            let mut row = phi[i].clone();
            row.push(Complex64::new(1.0, 0.0));
            real_rows(&mut a, i, &row, w);
            b[2 * i] = h[i][j].re * w;
            b[2 * i + 1] = h[i][j].im * w;
        }
        let x = a.svd(true, true).solve(&b, 1e-15).map_err(FitError::ResidueIdentification)?;
        let mut k = 0;
        for (pi, p) in poles.iter().enumerate() {
            if p.im != 0.0 {
                residues[pi][j] = Complex64::new(x[k], x[k + 1]);
                k += 2;
            } else {
                residues[pi][j] = Complex64::new(x[k], 0.0);
                k += 1;
            }
        }
        direct[j] = x[np];
    }
    // Back to rad/s: r/(s/w0 − a) = (r w0)/(s − a w0).
    Ok(Rational {
        poles: poles.iter().map(|p| p * w0).collect(),
        residues: residues.iter().map(|r| r.map(|x| x * w0)).collect(),
        direct,
    })
}

/// Fit an FRF path and realise it at `sample_rate`; the residual is measured between
/// the realised discrete path (its delay removed) and the data, at every data point up
/// to the band's top.
pub fn realise_frf(sensor: &str, f: &FrfPath, sample_rate: f64) -> Result<(super::Path, PathReport), SensorError> {
    let d = &f.data;
    let invalid = |p: String| SensorError::Invalid { sensor: sensor.to_string(), problem: p };
    if !(2..=100).contains(&f.poles) {
        return Err(invalid(format!("frf.poles {} must be in 2..=100", f.poles)));
    }
    let omega: Vec<f64> = d.frequency_hz.iter().map(|x| std::f64::consts::TAU * x).collect();
    let model = vector_fit(&omega, &d.values, f.poles).map_err(|e| SensorError::Fit {
        sensor: sensor.to_string(),
        source_name: d.source_name.clone(),
        line: d.lines.first().map(|l| l[0]).unwrap_or(1),
        problem: format!("vector fitting: {e}"),
    })?;
    let band_low = d.frequency_hz.first().copied().unwrap_or(discrete::BAND_LOW_HZ).max(1.0);
    let path: super::Path = discrete::realise_within(&model, sample_rate, band_low, super::SHORT_FIR_BUDGET)
        .map_err(|source| SensorError::Realise { sensor: sensor.to_string(), source })?;
    let top = discrete::BAND_FRACTION * sample_rate;
    let dt = 1.0 / sample_rate;
    let mut worst = (0.0, 0usize, 0usize);
    for j in 0..INPUTS {
        let peak = d.values.iter().map(|x| x[j].norm()).fold(0.0, f64::max);
        if peak == 0.0 {
            continue;
        }
        for (i, fr) in d.frequency_hz.iter().enumerate() {
            if *fr > top {
                break;
            }
            let w = std::f64::consts::TAU * fr;
            let hd = path.response(j, w, dt) * Complex64::from_polar(1.0, w * dt * discrete::DELAY_SAMPLES as f64);
            let e = (hd - d.values[i][j]).norm() / d.values[i][j].norm().max(WEIGHT_FLOOR * peak);
            if e > worst.0 {
                worst = (e, i, j);
            }
        }
    }
    let report = PathReport {
        discretisation: path.accuracy,
        fit_residual: worst.0,
        poles: model.poles.iter().map(|p| if p.im != 0.0 { 2 } else { 1 }).sum(),
        folded_poles: path.folded_poles,
        direct_taps: path.taps,
    };
    if worst.0 > f.max_residual {
        let (e, i, j) = worst;
        return Err(SensorError::Fit {
            sensor: sensor.to_string(),
            source_name: d.source_name.clone(),
            line: d.lines[i][j],
            problem: format!(
                "the FRF of {} at {} Hz is not reproduced by a stable causal model of {} poles: residual {:.3} % > \
                 frf.max_residual {:.3} % (non-causal, noisy or corrupt data, or too few poles)",
                INPUT_NAMES[j],
                d.frequency_hz[i],
                f.poles,
                100.0 * e,
                100.0 * f.max_residual
            ),
        });
    }
    Ok((path, report))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::modal::ModalPath;

    /// FRFs of a known modal model on 20 Hz – 11 kHz.
    pub(crate) fn synthetic() -> (ModalPath, Vec<f64>, Vec<[Complex64; INPUTS]>) {
        let m = ModalPath {
            frequency_hz: vec![180.0, 420.0, 1100.0, 2600.0, 5400.0, 8200.0],
            damping_ratio: vec![0.03, 0.025, 0.02, 0.02, 0.02, 0.02],
            input_participation: (0..6)
                .map(|k| {
                    std::array::from_fn(|j| 0.05 + 0.04 * ((k * 7 + j * 3) % 5) as f64 - 0.06 * ((k + j) % 2) as f64)
                })
                .collect(),
            output_participation: vec![0.1, 0.2, 0.35, 0.15, 0.25, 0.1],
        };
        let f: Vec<f64> = (0..=1098).map(|k| 20.0 + 10.0 * k as f64).collect();
        let h = f.iter().map(|x| std::array::from_fn(|j| m.response(j, std::f64::consts::TAU * x))).collect();
        (m, f, h)
    }

    #[test]
    fn vector_fitting_recovers_a_modal_model() {
        let (m, f, h) = synthetic();
        let omega: Vec<f64> = f.iter().map(|x| std::f64::consts::TAU * x).collect();
        let r = vector_fit(&omega, &h, 12).expect("fit");
        let mut worst: f64 = 0.0;
        for (x, hv) in f.iter().zip(&h) {
            for (j, v) in hv.iter().enumerate() {
                worst = worst.max((r.response(j, std::f64::consts::TAU * x) - v).norm() / v.norm());
            }
        }
        assert!(worst < 1e-6, "worst relative residual {worst}");
        let mut fit_f: Vec<f64> = r.poles.iter().map(|p| p.norm() / std::f64::consts::TAU).collect();
        fit_f.sort_by(f64::total_cmp);
        for (a, b) in fit_f.iter().zip(&m.frequency_hz) {
            assert!((a - b).abs() < 1e-6 * b, "{fit_f:?}");
        }
    }
}
