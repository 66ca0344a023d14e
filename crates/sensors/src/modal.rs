//! Modal transfer path: a housing's modes (from FE or experimental modal analysis)
//! between the six bearing force components and one sensor.
//!
//! With mass-normalised mode shapes, the accelerance from input j to the sensor is
//!
//! ```text
//! H_j(s) = Σ_k  o_k · i_kj · s² / (s² + 2 ζ_k ω_k s + ω_k²)
//! ```
//!
//! (e.g. Ewins, *Modal Testing*, 2nd ed., §2.4), where `i_kj` is mode k's shape at
//! bearing input j in that input's direction (1/√kg) and `o_k` its output
//! participation: for an accelerometer the mode shape at the sensor in its measuring
//! direction (1/√kg, so H is in (m/s²)/N); for a microphone the sound pressure per
//! unit modal acceleration (Pa·s²/(m·√kg), so H is in Pa/N: a compact radiator's
//! pressure is proportional to its surface acceleration). Each mode is one second-order
//! section of the band-limited discretisation in [`super::discrete`], with one
//! numerator shared by the inputs ([`Continuous::modal_weights`]): the stepping loop
//! forms the mode's modal force Σ_j i_kj F_j once and filters that.

use rustfft::num_complex::Complex64;

use super::discrete::Continuous;
use super::SpecError;
use super::INPUTS;

/// A modal model of one sensor's transfer path.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ModalPath {
    /// Undamped natural frequency of each mode, Hz.
    pub frequency_hz: Vec<f64>,
    /// Viscous damping ratio of each mode (0 < ζ < 1).
    pub damping_ratio: Vec<f64>,
    /// Mode shape at the six inputs (pinion x, y, z in S1, gear x, y, z in S2), 1/√kg,
    /// one row per mode.
    pub input_participation: Vec<[f64; INPUTS]>,
    /// Output participation per mode: 1/√kg (accelerometer) or Pa·s²/(m·√kg) (microphone).
    pub output_participation: Vec<f64>,
}

impl ModalPath {
    /// Problems with the model, described for the user (the caller names the sensor).
    pub fn validate(&self) -> Result<(), SpecError> {
        let n = self.frequency_hz.len();
        if n == 0 {
            return Err(SpecError::NoModes);
        }
        if self.damping_ratio.len() != n || self.input_participation.len() != n || self.output_participation.len() != n
        {
            return Err(SpecError::ModeCounts {
                frequencies: n,
                damping_ratios: self.damping_ratio.len(),
                input_rows: self.input_participation.len(),
                output_participations: self.output_participation.len(),
            });
        }
        for (k, (&f, &z)) in self.frequency_hz.iter().zip(&self.damping_ratio).enumerate() {
            if !(f.is_finite() && f > 0.0) {
                return Err(SpecError::ModeFrequency { mode: k, hz: f });
            }
            if !(z > 0.0 && z < 1.0) {
                return Err(SpecError::DampingRatio { mode: k, ratio: z });
            }
        }
        let all = self.input_participation.iter().flatten().chain(&self.output_participation);
        if let Some(x) = all.into_iter().find(|x| !x.is_finite()) {
            return Err(SpecError::Participation(*x));
        }
        Ok(())
    }
}

impl Continuous for ModalPath {
    fn poles(&self) -> Vec<Complex64> {
        self.frequency_hz
            .iter()
            .zip(&self.damping_ratio)
            .map(|(f, z)| {
                let w = std::f64::consts::TAU * f;
                Complex64::new(-z * w, w * (1.0 - z * z).sqrt())
            })
            .collect()
    }
    fn inputs(&self) -> usize {
        INPUTS
    }
    /// Mode k's weight at input j: o_k · i_kj (its G_k is the accelerance mode, 0 at s = 0).
    fn modal_weights(&self) -> Option<Vec<Vec<f64>>> {
        let rows = self.input_participation.iter().zip(&self.output_participation);
        Some(rows.map(|(i, o)| i.iter().map(|x| o * x).collect()).collect())
    }
    fn response(&self, j: usize, omega: f64) -> Complex64 {
        let s = Complex64::new(0.0, omega);
        let mut h = Complex64::new(0.0, 0.0);
        for k in 0..self.frequency_hz.len() {
            let w = std::f64::consts::TAU * self.frequency_hz[k];
            let c = self.output_participation[k] * self.input_participation[k][j];
            h += c * s * s / (s * s + s * (2.0 * self.damping_ratio[k] * w) + w * w);
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discrete::{realise, Discrete};

    /// The same path without its modal structure: realised with a numerator per input.
    struct PerInput<'a>(&'a ModalPath);
    impl Continuous for PerInput<'_> {
        fn poles(&self) -> Vec<Complex64> {
            self.0.poles()
        }
        fn inputs(&self) -> usize {
            INPUTS
        }
        fn response(&self, j: usize, omega: f64) -> Complex64 {
            self.0.response(j, omega)
        }
    }

    #[test]
    fn validation_messages() {
        let ok = ModalPath {
            frequency_hz: vec![100.0, 200.0],
            damping_ratio: vec![0.02, 0.03],
            input_participation: vec![[0.1; INPUTS]; 2],
            output_participation: vec![1.0, 1.0],
        };
        assert_eq!(ok.validate(), Ok(()));
        let err = |f: fn(&mut ModalPath)| {
            let mut m = ok.clone();
            f(&mut m);
            m.validate().unwrap_err().to_string()
        };
        assert_eq!(err(|m| m.frequency_hz.clear()), "modal path with no modes");
        assert_eq!(
            err(|m| {
                m.damping_ratio.pop();
            }),
            "2 frequencies but 1 damping ratios, 2 input participation rows and 2 output participations"
        );
        assert_eq!(err(|m| m.frequency_hz[1] = -3.0), "mode 1: frequency -3 Hz must be > 0");
        assert_eq!(err(|m| m.damping_ratio[0] = 1.0), "mode 0: damping ratio 1 must be in (0, 1)");
        assert_eq!(err(|m| m.output_participation[1] = f64::INFINITY), "participation inf is not finite");
    }

    /// The shared numerators match the model as closely as a numerator per input, also
    /// with a mode above 0.45 of the rate (no section: the FIRs carry it) and an input
    /// no mode reaches.
    #[test]
    fn the_modal_realisation_matches_as_the_per_input_one() {
        let m = ModalPath {
            frequency_hz: vec![95.0, 740.0, 3300.0, 9100.0, 14_000.0],
            damping_ratio: vec![0.02, 0.03, 0.015, 0.02, 0.04],
            input_participation: vec![
                [0.2, -0.1, 0.05, 0.3, 0.0, 0.12],
                [0.1, 0.25, -0.2, 0.05, 0.0, 0.3],
                [-0.3, 0.1, 0.15, 0.2, 0.0, -0.05],
                [0.05, 0.2, 0.3, -0.1, 0.0, 0.1],
                [0.1, 0.1, 0.1, 0.1, 0.0, 0.1],
            ],
            output_participation: vec![0.3, -0.2, 0.25, 0.1, 0.2],
        };
        let shared: Discrete<18, 96> = realise(&m, 25600.0, 50.0).expect("modal");
        let each: Discrete<18, 96> = realise(&PerInput(&m), 25600.0, 50.0).expect("per input");
        assert!(shared.modal.is_some() && each.modal.is_none());
        assert_eq!((shared.folded_poles, shared.sections.len()), (1, 4));
        let (a, b) = (shared.accuracy, each.accuracy);
        assert!(a.amplitude < 2e-3 && a.phase_deg < 0.2, "{a:?}");
        assert!(a.amplitude < 2.0 * b.amplitude.max(1e-4) && a.phase_deg < 2.0 * b.phase_deg.max(0.01), "{a:?} {b:?}");
        // No path from input 4: nothing is fitted to it.
        assert!((0..16).all(|t| shared.direct[t * INPUTS + 4] == 0.0));
    }
}
