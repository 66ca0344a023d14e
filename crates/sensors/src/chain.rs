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
//! The noise is Gaussian, from SplitMix64 (Steele, Lea & Flood 2014) and the ziggurat
//! method (Marsaglia & Tsang 2000, "The Ziggurat Method for Generating Random
//! Variables", J. Stat. Softw. 5(8)), seeded per sensor: the same parameters give the
//! same signal on every run (and across machines as far as their libm's `exp` and `ln`
//! agree: the tables and the rare wedge and tail draws use them, as the polar method's
//! `ln` did). Written here rather than taken from `rand`/`rand_distr` because `rand`
//! documents that its seeded generators' streams may change between versions;
//! recordings must reproduce.
//!
//! The ziggurat rather than Marsaglia's polar method (used before): the polar method
//! takes a logarithm and a square root per pair and rejects a quarter of the pairs, a
//! data-dependent branch; the ziggurat returns after one 64-bit draw, a table look-up,
//! a multiplication and a comparison 98.5 % of the time (256 layers), with `exp` or `ln`
//! only in the rest. As Doornik (2005, "An Improved Ziggurat Method to Generate Normal
//! Random Samples") points out, the original took the layer and the abscissa from the
//! same 32 bits; here the layer is the low 8 bits of a 64-bit draw and the abscissa its
//! high 52, disjoint. The tables are computed once (the layers' recursion of Marsaglia
//! & Tsang with their r and v for 256 layers) and shared by every chain.

use super::SpecError;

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
    /// Parameters out of range, described for the user (the caller names the sensor).
    pub fn validate(&self) -> Result<(), SpecError> {
        if !(self.sensitivity.is_finite() && self.sensitivity > 0.0) {
            return Err(SpecError::Sensitivity(self.sensitivity));
        }
        if !(self.noise_rms.is_finite() && self.noise_rms >= 0.0) {
            return Err(SpecError::NoiseRms(self.noise_rms));
        }
        if self.adc_bits > 32 {
            return Err(SpecError::AdcBits(self.adc_bits));
        }
        if !(self.adc_range.is_finite() && self.adc_range > 0.0) {
            return Err(SpecError::AdcRange(self.adc_range));
        }
        Ok(())
    }
}

/// Layers of the ziggurat.
const LAYERS: usize = 256;
/// Start of the base layer's tail and the area of every layer under e^{−x²/2}, for 256
/// layers (Marsaglia & Tsang 2000).
const ZIG_R: f64 = 3.654_152_885_361_009;
const ZIG_V: f64 = 0.004_928_673_233_99;

/// The ziggurat's layer edges x_i (decreasing from x_0 = v / f(r), x_1 = r, to x_256 =
/// 0) and f(x_i) = e^{−x_i²/2}.
#[derive(Debug)]
struct Ziggurat {
    x: [f64; LAYERS + 1],
    f: [f64; LAYERS + 1],
}

impl Ziggurat {
    fn shared() -> &'static Ziggurat {
        static TABLES: std::sync::OnceLock<Ziggurat> = std::sync::OnceLock::new();
        TABLES.get_or_init(|| {
            let f = |x: f64| (-0.5 * x * x).exp();
            let mut x = [0.0; LAYERS + 1];
            x[0] = ZIG_V / f(ZIG_R);
            x[1] = ZIG_R;
            for i in 2..LAYERS {
                // Layer i − 1 spans [0, x_{i−1}] × [f(x_{i−1}), f(x_i)], area v.
                x[i] = (-2.0 * (ZIG_V / x[i - 1] + f(x[i - 1])).ln()).sqrt();
            }
            x[LAYERS] = 0.0;
            Ziggurat { x, f: x.map(f) }
        })
    }
}

/// The chain's running state.
#[derive(Debug, Clone)]
pub struct Chain {
    spec: ChainSpec,
    rng: u64,
    zig: &'static Ziggurat,
    /// ADC step, V (0: no ADC), and its inverse.
    step_v: f64,
    inv_step_v: f64,
    /// One code in the sensor's units (step_v / sensitivity): a reading is code × this,
    /// a multiplication where a division per sample cost a quarter of `apply` (perf).
    step_units: f64,
    code_max: f64,
}

impl Chain {
    /// The chain of `spec`, its noise at the start of its seed's stream.
    pub(crate) fn new(spec: ChainSpec) -> Chain {
        let (step_v, code_max) = if spec.adc_bits > 0 {
            let codes = 2f64.powi(spec.adc_bits as i32);
            (2.0 * spec.adc_range / codes, codes / 2.0 - 1.0)
        } else {
            (0.0, 0.0)
        };
        let inv_step_v = if step_v > 0.0 { 1.0 / step_v } else { 0.0 };
        let step_units = step_v / spec.sensitivity;
        Chain { spec, rng: spec.noise_seed, zig: Ziggurat::shared(), step_v, inv_step_v, step_units, code_max }
    }
    /// Back to the start of the noise stream.
    pub(crate) fn reset(&mut self) {
        self.rng = self.spec.noise_seed;
    }
    fn next_u64(&mut self) -> u64 {
        self.rng = self.rng.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.rng;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// A uniform deviate in (0, 1], 53 bits (never 0: it goes into logarithms).
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 / 9_007_199_254_740_992.0
    }
    /// A standard normal deviate by the ziggurat (see the module's doc).
    #[inline]
    fn gauss(&mut self) -> f64 {
        let z = self.zig;
        loop {
            let bits = self.next_u64();
            let i = (bits & 0xff) as usize;
            // The high 52 bits, centred: u in (−1, 1), never 0 or ±1.
            let u = ((bits >> 12) as f64 + 0.5) / 2_251_799_813_685_248.0 - 1.0;
            let x = u * z.x[i];
            // Inside the layer's rectangle under the next one's edge: accept.
            if x.abs() < z.x[i + 1] {
                return x;
            }
            if i == 0 {
                // The base layer beyond r: the normal tail (Marsaglia 1964).
                return self.tail(u < 0.0);
            }
            // The wedge: accept if under the curve.
            let y = z.f[i + 1] + (z.f[i] - z.f[i + 1]) * self.uniform();
            if y < (-0.5 * x * x).exp() {
                return x;
            }
        }
    }
    /// A normal deviate beyond ±r (Marsaglia 1964: x = r − ln(u₁)/r, accepted if
    /// −2 ln u₂ > (x − r)²).
    #[cold]
    fn tail(&mut self, negative: bool) -> f64 {
        loop {
            let a = -self.uniform().ln() / ZIG_R;
            let b = -self.uniform().ln();
            if 2.0 * b > a * a {
                return if negative { -(ZIG_R + a) } else { ZIG_R + a };
            }
        }
    }
    /// The reading of a true value `y` (units); `clipped` tells whether the ADC clipped.
    /// Always inlined: called per sample from the bank's AVX2-compiled loop, where a
    /// call of its own cost its register saves on every sample.
    #[inline(always)]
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
            return (code * self.step_units, clipped);
        }
        (v, false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The messages users read (config names the key by the first word).
    #[test]
    fn validation_messages() {
        let bad = |f: fn(&mut ChainSpec)| {
            let mut c = ChainSpec::default();
            f(&mut c);
            c.validate().unwrap_err().to_string()
        };
        assert_eq!(bad(|c| c.sensitivity = 0.0), "sensitivity 0 must be > 0");
        assert_eq!(bad(|c| c.noise_rms = -0.5), "noise_rms -0.5 must be ≥ 0");
        assert_eq!(bad(|c| c.adc_bits = 33), "adc_bits 33 must be 0 (none) to 32");
        assert_eq!(bad(|c| c.adc_range = f64::NAN), "adc_range NaN V must be > 0");
        assert_eq!(ChainSpec::default().validate(), Ok(()));
    }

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
    fn the_ziggurat_has_the_normal_distribution() {
        let z = Ziggurat::shared();
        // Layers decreasing to 0, each of area v (the top one closes at x = 0).
        assert!(z.x.windows(2).all(|w| w[0] > w[1]) && z.x[LAYERS] == 0.0);
        for i in 1..LAYERS {
            let area = z.x[i] * (z.f[i + 1] - z.f[i]);
            assert!((area / ZIG_V - 1.0).abs() < 1e-6, "layer {i}: {area}");
        }
        // Against the normal distribution: the fractions beyond 1, 2, 3 and r (3.654) σ
        // (from erfc), the moments, the sign, over 4 million draws (binomial errors of a
        // fraction p: √(p/n), at most 2.4e-4 here; the bounds are ~5 of them).
        let mut c = Chain::new(ChainSpec { noise_rms: 1.0, noise_seed: 3, ..ChainSpec::default() });
        let n = 4_000_000;
        let (mut m2, mut m4, mut pos) = (0.0, 0.0, 0usize);
        let mut beyond = [0usize; 4];
        let edges = [1.0, 2.0, 3.0, ZIG_R];
        for _ in 0..n {
            let g = c.gauss();
            m2 += g * g;
            m4 += g * g * g * g;
            pos += usize::from(g > 0.0);
            for (b, e) in beyond.iter_mut().zip(edges) {
                *b += usize::from(g.abs() > e);
            }
        }
        let nf = n as f64;
        assert!((m2 / nf - 1.0).abs() < 0.004, "variance {}", m2 / nf);
        assert!((m4 / nf - 3.0).abs() < 0.03, "fourth moment {}", m4 / nf);
        assert!((pos as f64 / nf - 0.5).abs() < 0.0015, "positive {pos}");
        // P(|g| > k) = erfc(k/√2).
        for (b, want) in beyond.iter().zip([
            0.317_310_507_862_914,
            0.045_500_263_896_358,
            0.002_699_796_063_26,
            2.580_324_876_539e-4,
        ]) {
            let got = *b as f64 / nf;
            assert!((got - want).abs() < 5.0 * (want / nf).sqrt() + 1e-6, "{got} against {want}");
        }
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
