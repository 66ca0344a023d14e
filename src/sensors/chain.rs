//! The measurement chain after the transfer path: transducer sensitivity, a white
//! noise floor and ADC quantisation, as a test cell's data acquisition would add them.
//!
//! The signal stays in physical units (m/s² or Pa): the noise is added in those units,
//! the transducer turns the sum into volts (`sensitivity`, V per unit), the ADC
//! quantises volts (`adc_bits` over ±`adc_range` V, clipping beyond) and the reading is
//! turned back into units by the nominal sensitivity, as acquisition software does.
//! So the sensitivity matters only through the ADC: its step in units is
//! 2·adc_range / 2^adc_bits / sensitivity.
//!
//! The noise is Gaussian, from SplitMix64 (Steele, Lea & Flood 2014) and Marsaglia's
//! polar method,
//! seeded per sensor: the same parameters give the same signal on every run and every
//! machine. (Written here rather than taken from `rand` because `rand` documents that
//! its seeded generators' streams may change between versions; recordings must
//! reproduce.)

/// The chain's parameters.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ChainSpec {
    /// Transducer sensitivity, V/(m/s²) or V/Pa (> 0).
    pub sensitivity: f64,
    /// RMS of the white noise floor over the band to Nyquist, m/s² or Pa (0: none).
    pub noise_rms: f64,
    /// Seed of the noise.
    pub noise_seed: u64,
    /// ADC resolution, bits (0: no quantisation; at most 32).
    pub adc_bits: u32,
    /// ADC full scale, ± V (> 0).
    pub adc_range: f64,
}

impl Default for ChainSpec {
    fn default() -> Self {
        ChainSpec { sensitivity: 1.0, noise_rms: 0.0, noise_seed: 0, adc_bits: 0, adc_range: 10.0 }
    }
}

impl ChainSpec {
    pub fn validate(&self) -> Result<(), String> {
        if !(self.sensitivity.is_finite() && self.sensitivity > 0.0) {
            return Err(format!("sensitivity {} must be > 0", self.sensitivity));
        }
        if !(self.noise_rms.is_finite() && self.noise_rms >= 0.0) {
            return Err(format!("noise_rms {} must be ≥ 0", self.noise_rms));
        }
        if self.adc_bits > 32 {
            return Err(format!("adc_bits {} must be 0 (none) to 32", self.adc_bits));
        }
        if !(self.adc_range.is_finite() && self.adc_range > 0.0) {
            return Err(format!("adc_range {} V must be > 0", self.adc_range));
        }
        Ok(())
    }
}

/// The chain's running state.
#[derive(Debug, Clone)]
pub struct Chain {
    spec: ChainSpec,
    rng: u64,
    spare: Option<f64>,
    /// ADC step, V (0: no ADC), and its inverse.
    step_v: f64,
    inv_step_v: f64,
    code_max: f64,
}

impl Chain {
    pub fn new(spec: ChainSpec) -> Chain {
        let (step_v, code_max) = if spec.adc_bits > 0 {
            let codes = 2f64.powi(spec.adc_bits as i32);
            (2.0 * spec.adc_range / codes, codes / 2.0 - 1.0)
        } else {
            (0.0, 0.0)
        };
        let inv_step_v = if step_v > 0.0 { 1.0 / step_v } else { 0.0 };
        Chain { spec, rng: spec.noise_seed, spare: None, step_v, inv_step_v, code_max }
    }
    pub fn reset(&mut self) {
        self.rng = self.spec.noise_seed;
        self.spare = None;
    }
    fn next_u64(&mut self) -> u64 {
        self.rng = self.rng.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.rng;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// A uniform deviate in [0, 1), 53 bits.
    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / 9_007_199_254_740_992.0
    }
    /// A standard normal deviate (Marsaglia's polar form of Box–Muller: no sine or
    /// cosine, a quarter of the pairs rejected; both of each pair used).
    fn gauss(&mut self) -> f64 {
        if let Some(g) = self.spare.take() {
            return g;
        }
        loop {
            let u = 2.0 * self.uniform() - 1.0;
            let v = 2.0 * self.uniform() - 1.0;
            let s = u * u + v * v;
            if s > 0.0 && s < 1.0 {
                let m = (-2.0 * s.ln() / s).sqrt();
                self.spare = Some(v * m);
                return u * m;
            }
        }
    }
    /// The reading of a true value `y` (units); `clipped` tells whether the ADC clipped.
    #[inline]
    pub fn apply(&mut self, y: f64) -> (f64, bool) {
        let mut v = y;
        if self.spec.noise_rms > 0.0 {
            v += self.spec.noise_rms * self.gauss();
        }
        if self.step_v > 0.0 {
            // Round to nearest by the 1.5·2⁵² trick: the same as `round` but for halves
            // (to even, as an ADC's dither would not care), without the libm call that
            // baseline x86-64 makes of `round`; exact for |codes| < 2⁵¹ (adc_bits ≤ 32).
            const MAGIC: f64 = 6_755_399_441_055_744.0;
            let x = (v * self.spec.sensitivity * self.inv_step_v).clamp(-1e15, 1e15);
            let code = (x + MAGIC) - MAGIC;
            let clipped = code.abs() > self.code_max;
            let code = code.clamp(-self.code_max - 1.0, self.code_max);
            return (code * self.step_v / self.spec.sensitivity, clipped);
        }
        (v, false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_has_its_rms_and_repeats_with_its_seed() {
        let spec = ChainSpec { noise_rms: 0.3, noise_seed: 7, ..ChainSpec::default() };
        let mut c = Chain::new(spec);
        let x: Vec<f64> = (0..200_000).map(|_| c.apply(0.0).0).collect();
        let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
        assert!((rms - 0.3).abs() < 0.003, "{rms}");
        c.reset();
        assert_eq!(c.apply(0.0).0, x[0]);
        let mut other = Chain::new(ChainSpec { noise_seed: 8, ..spec });
        assert_ne!(other.apply(0.0).0, x[0]);
    }

    #[test]
    fn the_adc_quantises_and_clips_in_volts() {
        // 12 bits over ±5 V at 0.01 V/(m/s²): a step of 10/4096 V = 0.244 m/s².
        let spec = ChainSpec { sensitivity: 0.01, adc_bits: 12, adc_range: 5.0, ..ChainSpec::default() };
        let mut c = Chain::new(spec);
        let q = 10.0 / 4096.0 / 0.01;
        let (v, clip) = c.apply(1.3 * q);
        assert!((v - q).abs() < 1e-12 && !clip);
        let (v, clip) = c.apply(1e4);
        assert!(clip && (v - 2047.0 * q).abs() < 1e-9);
    }
}
