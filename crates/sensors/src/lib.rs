//! Virtual NVH sensors: accelerometers and microphones on the housing, driven by the
//! six bearing force components of the model through a transfer path per sensor.
//!
//! Knows nothing of ROS or files (parsers take text and a source name; reading files
//! is `hypoid_config`'s job). Per sensor, one waveform sample in gives one out:
//!
//! ```text
//! bearing forces (6, N) ──transfer path──▶ m/s² or Pa ──chain──▶ reading ──▶ levels
//!                          modal | FRF      (discrete)   noise, ADC       RMS, dB(A), orders
//! ```
//!
//! - [`modal`]: a modal model of the housing (frequencies, damping, participations);
//! - [`frf`]: measured FRFs (UFF 58 or CSV), fitted by [`fit`] (vector fitting) to a
//!   stable rational model;
//! - [`discrete`]: both realised at the waveform rate with exact poles and
//!   least-squares numerators, matched to their continuous model over 50 Hz–0.39 fs
//!   (10 kHz at 25.6 kHz), with a fixed delay of [`discrete::DELAY_SAMPLES`];
//! - [`chain`]: sensitivity, noise floor, ADC; [`weighting`]: A-weighting;
//!   [`orders`]: order tracking on the mesh phase.
//!
//! [`SensorBank::step`] and [`SensorBank::step_block`] allocate nothing and take no
//! lock.
//!
//! The specs usually come from a params file's `sensors.*` keys
//! (`hypoid_config::sensor_specs`). One accelerometer with a one-mode housing, driven by
//! a 600 Hz pinion bearing force at the mesh frequency of 3600 rpm (10 teeth):
//!
//! ```
//! use hypoid_sensors::chain::ChainSpec;
//! use hypoid_sensors::modal::ModalPath;
//! use hypoid_sensors::orders::OrderSpec;
//! use hypoid_sensors::{SensorBank, SensorKind, SensorSpec, TransferPath};
//! use std::f64::consts::TAU;
//!
//! let housing = ModalPath {
//!     frequency_hz: vec![650.0],
//!     damping_ratio: vec![0.05],
//!     input_participation: vec![[0.0, 0.2, 0.0, 0.0, 0.0, 0.0]], // pinion y only, 1/√kg
//!     output_participation: vec![0.3],                           // at the sensor, 1/√kg
//! };
//! let spec = SensorSpec {
//!     name: "acc_pinion".into(),
//!     kind: SensorKind::Accelerometer,
//!     path: TransferPath::Modal(housing),
//!     chain: ChainSpec::default(), // no noise, no ADC
//!     orders: OrderSpec { mesh_orders: vec![1.0, 2.0], shaft_orders: vec![], window_revolutions: 10 },
//!     a_weighting: None,
//! };
//! let (fs, teeth, mesh_hz) = (25_600.0, 10, 600.0);
//! let mut bank = SensorBank::new(&[spec], fs, teeth)?;
//! let mut out = [0.0];
//! for n in 0..fs as usize / 2 {
//!     // 0.5 s: 100 N amplitude on pinion y; the mesh phase advances 2π per mesh cycle
//!     let phase = TAU * mesh_hz * n as f64 / fs;
//!     bank.step(&[0.0, 100.0 * phase.sin(), 0.0, 0.0, 0.0, 0.0], phase, &mut out);
//! }
//! let l = bank.levels(0);
//! println!(
//!     "{}: RMS {:.3} m/s² ({:.1} dB re 1 µm/s²), mesh order 1 {:.3}, order 2 {:.2e} m/s², {} windows",
//!     bank.name(0),
//!     l.rms,
//!     l.level_db,
//!     l.orders[0].rms,
//!     l.orders[1].rms,
//!     l.windows
//! );
//! assert!(l.windows > 0 && (l.orders[0].rms - l.rms).abs() < 0.01 * l.rms);
//! # Ok::<(), hypoid_sensors::SensorError>(())
//! ```

#![warn(missing_docs)]

pub mod chain;
pub mod discrete;
pub mod fit;
pub mod frf;
pub mod modal;
pub mod orders;
pub mod weighting;

use chain::{Chain, ChainSpec};
use discrete::{Accuracy, Avx2Fma, Continuous, Discrete, DIRECT_TAPS, LANES, TAPS};
use modal::ModalPath;
use orders::{OrderLevel, OrderSpec, Run, Tracker, MAX_ORDERS};
use weighting::Weighting;

/// Force inputs of every path: pinion bearing x, y, z (S1), gear bearing x, y, z (S2).
pub const INPUTS: usize = 6;

/// Names of the inputs, in order (also the CSV FRF columns).
pub const INPUT_NAMES: [&str; INPUTS] = ["pinion_x", "pinion_y", "pinion_z", "gear_x", "gear_y", "gear_z"];

/// Newest-first history of the six inputs, as the paths read it.
const HIST: usize = INPUTS * DIRECT_TAPS;

/// Samples the bank steps in one pass of [`SensorBank::step_block`] (longer blocks are
/// taken in pieces of this length). Each sensor runs over the whole piece before the
/// next one starts, so that each block of its sections keeps its numerators, poles and
/// states in registers across the piece ([`Discrete::step_block`]) instead of loading
/// and storing them again for every sample.
pub const BLOCK: usize = 64;

/// A newest-first history of samples of `W` values, with room in front for the
/// blocks to come: a block of `len` samples is written just before the history, so
/// the block and the [`DIRECT_TAPS`] samples before it are one contiguous slice (the
/// layout [`Discrete::step_block`] reads) and nothing is moved per sample. Only when
/// the room is used up are the newest [`DIRECT_TAPS`] samples copied to the end, once
/// every few blocks.
#[derive(Debug, Clone)]
struct Rev<const W: usize> {
    buf: Vec<f64>,
    /// Index (in samples) of the newest sample.
    pos: usize,
}

impl<const W: usize> Rev<W> {
    const SAMPLES: usize = 4 * BLOCK + DIRECT_TAPS;
    fn new() -> Self {
        Rev { buf: vec![0.0; Self::SAMPLES * W], pos: Self::SAMPLES - DIRECT_TAPS }
    }
    /// Every sample of the history equal to `x`.
    fn fill(&mut self, x: &[f64; W]) {
        self.pos = Self::SAMPLES - DIRECT_TAPS;
        for c in self.buf[self.pos * W..].chunks_exact_mut(W) {
            c.copy_from_slice(x);
        }
    }
    /// Room for `len` ≤ [`BLOCK`] new samples in front of the history: sample k of the
    /// block (oldest first) goes to `[(len − 1 − k) · W ..][..W]` of the slice returned.
    fn push(&mut self, len: usize) -> &mut [f64] {
        if self.pos < len {
            let end = Self::SAMPLES - DIRECT_TAPS;
            self.buf.copy_within(self.pos * W..(self.pos + DIRECT_TAPS) * W, end * W);
            self.pos = end;
        }
        self.pos -= len;
        &mut self.buf[self.pos * W..(self.pos + len) * W]
    }
    /// The newest `len` samples and the [`DIRECT_TAPS`] before them, newest first.
    fn view(&self, len: usize) -> &[f64] {
        &self.buf[self.pos * W..(self.pos + len + DIRECT_TAPS) * W]
    }
}

/// The worst error (amplitude as a fraction, phase in degrees) within which a path
/// takes the shorter direct FIR ([`discrete::realise_within`]): a fifth of the 0.5 % /
/// 0.5° that a path must hold to its model from 50 Hz to 10 kHz. 12 taps keep the
/// bench's modal paths within 0.08 % / 0.06° for about 8 % less of the bank's stepping
/// (probe, 10 interleaved runs: 9.28–10.66 against 9.82–11.21 ms per second of signal);
/// a path they do not keep within it gets 16.
pub const SHORT_FIR_BUDGET: (f64, f64) = (1e-3, 0.1);

/// The discrete form of one sensor's path.
type Path = Discrete<{ INPUTS * TAPS }, HIST>;

/// What a sensor measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum SensorKind {
    /// Acceleration, m/s².
    Accelerometer,
    /// Sound pressure, Pa.
    Microphone,
}

impl SensorKind {
    /// SI unit of the quantity: "m/s²" or "Pa".
    pub fn unit(&self) -> &'static str {
        match self {
            SensorKind::Accelerometer => "m/s²",
            SensorKind::Microphone => "Pa",
        }
    }
    /// The kind named `accelerometer` or `microphone` (the `sensors.<name>.kind`
    /// parameter).
    pub fn parse(s: &str) -> Option<SensorKind> {
        match s {
            "accelerometer" => Some(SensorKind::Accelerometer),
            "microphone" => Some(SensorKind::Microphone),
            _ => None,
        }
    }
    /// Reference of `level_db`: 20 µPa for sound pressure; 1 µm/s² for acceleration
    /// (ISO 1683).
    pub fn reference(&self) -> f64 {
        match self {
            SensorKind::Accelerometer => 1e-6,
            SensorKind::Microphone => 20e-6,
        }
    }
}

/// FRF transfer path: the measured data and how to fit it.
#[derive(Debug, Clone, PartialEq)]
pub struct FrfPath {
    /// The measured FRFs.
    pub data: frf::Frf,
    /// Poles of the rational fit (even: complex pairs).
    pub poles: usize,
    /// Largest worst-case relative residual of the fit accepted, fraction.
    pub max_residual: f64,
}

/// The transfer path from the bearing forces to the sensor's quantity.
#[derive(Debug, Clone, PartialEq)]
pub enum TransferPath {
    /// A modal model.
    Modal(ModalPath),
    /// Measured FRFs, fitted by a rational model.
    Frf(FrfPath),
}

/// One sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorSpec {
    /// The sensor's name (non-empty, distinct within a bank).
    pub name: String,
    /// What it measures.
    pub kind: SensorKind,
    /// From the bearing forces to the measured quantity.
    pub path: TransferPath,
    /// The measurement chain after the path.
    pub chain: ChainSpec,
    /// The orders it tracks.
    pub orders: OrderSpec,
    /// Whether to A-weight the reading for `a_weighted_rms` and `level_db` (IEC
    /// 61672-1); `None`: the kind's default, [`SensorSpec::a_weighted`].
    pub a_weighting: Option<bool>,
}

impl SensorSpec {
    /// Whether the sensor is A-weighted: as asked, else for microphones only. The
    /// A-weighting is a weighting of sound pressure; on an acceleration it would be
    /// the ear's response to a vibration, which no standard uses (whole-body and hand-arm
    /// vibration have weightings of their own, ISO 2631-1 and ISO 5349-1), and its
    /// filter costs about a tenth of a sensor's stepping. Without it `a_weighted_rms` is
    /// NaN and `level_db` is unweighted.
    pub fn a_weighted(&self) -> bool {
        self.a_weighting.unwrap_or(self.kind == SensorKind::Microphone)
    }
}

/// A sensor the bank cannot build.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensorError {
    /// A sensor (or the bank: sensor `*`) that cannot be built as given: a name
    /// missing or repeated, the sample rate or pinion teeth out of range, `frf.poles`
    /// out of range.
    #[error("sensor `{sensor}`: {problem}")]
    Invalid {
        /// The sensor's name (`*` for the whole bank).
        sensor: String,
        /// What is wrong.
        problem: String,
    },
    /// A fit that does not reproduce its data, pointing at the worst data line.
    #[error("{source_name}:{line}: sensor `{sensor}`: {problem}")]
    Fit {
        /// The sensor's name.
        sensor: String,
        /// The FRF file ([`frf::Frf::source_name`]).
        source_name: String,
        /// The line of the worst-fitted value (1-based).
        line: usize,
        /// What is wrong.
        problem: String,
    },
    /// A chain, order list or modal path out of range ([`SpecError`]).
    #[error("sensor `{sensor}`: {source}")]
    Spec {
        /// The sensor's name.
        sensor: String,
        /// The problem.
        source: SpecError,
    },
    /// A path or weighting filter that cannot be realised at the rate.
    #[error("sensor `{sensor}`: {source}")]
    Realise {
        /// The sensor's name.
        sensor: String,
        /// The problem.
        source: discrete::RealiseError,
    },
}

/// A part of a [`SensorSpec`] out of range: [`ChainSpec::validate`],
/// [`OrderSpec::validate`], [`modal::ModalPath::validate`]. The messages describe the
/// problem for the user; the caller names the sensor (and the key).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpecError {
    /// [`ChainSpec::sensitivity`] not > 0 (or not finite), V/(m/s²) or V/Pa.
    #[error("sensitivity {0} must be > 0")]
    Sensitivity(f64),
    /// [`ChainSpec::noise_rms`] not ≥ 0 (or not finite), m/s² or Pa.
    #[error("noise_rms {0} must be ≥ 0")]
    NoiseRms(f64),
    /// [`ChainSpec::adc_bits`] above 32.
    #[error("adc_bits {0} must be 0 (none) to 32")]
    AdcBits(u32),
    /// [`ChainSpec::adc_range`] not > 0 (or not finite), V.
    #[error("adc_range {0} V must be > 0")]
    AdcRange(f64),
    /// More than [`MAX_ORDERS`] orders (mesh and shaft orders together).
    #[error("{0} orders: at most {max}", max = MAX_ORDERS)]
    TooManyOrders(usize),
    /// [`OrderSpec::window_revolutions`] outside 1..=1000.
    #[error("window_revolutions {0} must be in 1..=1000")]
    WindowRevolutions(u32),
    /// An order not > 0, or not a whole number of cycles in the window.
    #[error(
        "shaft order {order} must be > 0 and a whole number of cycles in the window of {window_revolutions} pinion \
         revolution(s) (a multiple of 1/{window_revolutions})"
    )]
    ShaftOrder {
        /// The order, in pinion shaft orders (a mesh order times the pinion teeth).
        order: f64,
        /// [`OrderSpec::window_revolutions`].
        window_revolutions: u32,
    },
    /// A modal path without modes.
    #[error("modal path with no modes")]
    NoModes,
    /// A modal path whose lists are not one entry per mode.
    #[error(
        "{frequencies} frequencies but {damping_ratios} damping ratios, {input_rows} input participation rows and \
         {output_participations} output participations"
    )]
    ModeCounts {
        /// Entries of [`ModalPath::frequency_hz`].
        frequencies: usize,
        /// Entries of [`ModalPath::damping_ratio`].
        damping_ratios: usize,
        /// Rows of [`ModalPath::input_participation`].
        input_rows: usize,
        /// Entries of [`ModalPath::output_participation`].
        output_participations: usize,
    },
    /// A mode's natural frequency not > 0 (or not finite).
    #[error("mode {mode}: frequency {hz} Hz must be > 0")]
    ModeFrequency {
        /// The mode's index (0-based).
        mode: usize,
        /// Its frequency, Hz.
        hz: f64,
    },
    /// A mode's damping ratio outside (0, 1).
    #[error("mode {mode}: damping ratio {ratio} must be in (0, 1)")]
    DampingRatio {
        /// The mode's index (0-based).
        mode: usize,
        /// Its damping ratio.
        ratio: f64,
    },
    /// An input or output participation that is not finite.
    #[error("participation {0} is not finite")]
    Participation(f64),
}

/// The latest levels of one sensor, over its last whole order-tracking window.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct SensorLevels {
    /// RMS of the reading, m/s² or Pa.
    pub rms: f64,
    /// RMS of the A-weighted reading (IEC 61672-1), m/s² or Pa; NaN for a sensor
    /// without A-weighting ([`SensorSpec::a_weighted`]: by default accelerometers).
    pub a_weighted_rms: f64,
    /// The level of the A-weighted reading if the sensor has A-weighting (by default
    /// microphones: dB(A)), else of the reading; dB re 20 µPa (microphones) or 1 µm/s²
    /// (accelerometers, ISO 1683). (−300 dB for silence.)
    pub level_db: f64,
    /// The configured orders, `order_count` of them: mesh orders, then shaft orders.
    pub orders: [OrderLevel; MAX_ORDERS],
    /// Number of configured orders: the first `order_count` of `orders` hold them.
    pub order_count: usize,
    /// Index (samples out of `step` since the last reset) of the window's first sample.
    pub window_first_sample: u64,
    /// Samples in the window.
    pub window_samples: u64,
    /// Windows completed since the last reset (0: no levels yet, all fields 0).
    pub windows: u64,
    /// Samples in the window where the ADC clipped.
    pub clipped_samples: u64,
}

/// How well one sensor's realisation matches its model.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PathReport {
    /// Worst error of the discrete path against its continuous model over the band.
    pub discretisation: Accuracy,
    /// FRF paths: worst relative residual |H_realised − H_data| / |H_data| over the
    /// data points in the band, and the fitted poles. Modal paths: 0 and their modes.
    pub fit_residual: f64,
    pub(crate) poles: usize,
    /// Poles above 0.45 of the sample rate, carried by the FIR taps.
    pub folded_poles: usize,
    /// Taps per input of the direct FIR ([`SHORT_FIR_BUDGET`]).
    pub direct_taps: usize,
}

struct Sensor {
    name: String,
    kind: SensorKind,
    path: Path,
    chain: Chain,
    /// The A-weighting filter, if the sensor has one ([`SensorSpec::a_weighting`]).
    weighting: Option<Weighting>,
    /// The readings, for the weighting filter.
    readings: Rev<1>,
    tracker: Tracker,
    report: PathReport,
    levels: SensorLevels,
    /// The previous sample (reading, weighted, clipped), tracked one sample late so
    /// its phase span to the next sample is known.
    prev: (f64, f64, bool),
}

struct Scratch {
    y: [f64; BLOCK],
    v: [f64; BLOCK],
    va: [f64; BLOCK],
    clipped: [bool; BLOCK],
    lanes: [[f64; LANES]; BLOCK],
}

/// A set of sensors stepped together at the waveform rate.
pub struct SensorBank {
    sensors: Vec<Sensor>,
    sample_rate: f64,
    /// The input samples.
    inputs: Rev<INPUTS>,
    /// Per sample of the block: whether its previous sample is tracked, and that
    /// sample's phase from the reference and the phase it spans (rad).
    track: Vec<(bool, f64, f64)>,
    /// Per sample of the block, the phasors of every distinct order (`phasors.len()`),
    /// times the phase the sample spans (the tracker's weight).
    block_phasors: Vec<(f64, f64)>,
    /// One sensor's block: path outputs, readings, A-weighted readings, clip flags,
    /// and the sections' lanes.
    scratch: Box<Scratch>,
    primed: bool,
    /// Mesh phases of the last D + 2 samples (D the path delay), ring.
    phases: [f64; discrete::DELAY_SAMPLES + 2],
    samples: u64,
    reference_phase: f64,
    /// Phasors of the distinct shaft orders of all sensors at the tracked sample.
    phasors: Vec<(f64, f64)>,
    /// Every order is a whole multiple `powers[i]` of 1/`base` shaft orders (`base` the
    /// least common multiple of the windows' revolutions): its phasor is a power of one
    /// sine and cosine per sample, not a sine and cosine of its own.
    base: u32,
    powers: Vec<u64>,
    pinion_teeth: u32,
    /// Step with 256-bit vectors: Some only where the CPU has AVX2 and FMA (see
    /// [`SensorBank::step`]).
    wide: Option<Avx2Fma>,
}

fn invalid(name: &str, problem: impl std::fmt::Display) -> SensorError {
    SensorError::Invalid { sensor: name.to_string(), problem: problem.to_string() }
}

fn spec(name: &str, source: SpecError) -> SensorError {
    SensorError::Spec { sensor: name.to_string(), source }
}

fn realise(name: &str, source: discrete::RealiseError) -> SensorError {
    SensorError::Realise { sensor: name.to_string(), source }
}

impl SensorBank {
    /// The sensors of `specs`, stepped at `sample_rate_hz` (Hz, ≥ 1000) on a pinion of
    /// `pinion_teeth` teeth (for the mesh orders); each path realised and checked.
    pub fn new(specs: &[SensorSpec], sample_rate_hz: f64, pinion_teeth: u32) -> Result<SensorBank, SensorError> {
        let bank_err = |p: String| invalid("*", p);
        if !(sample_rate_hz.is_finite() && sample_rate_hz >= 1000.0) {
            return Err(bank_err(format!("sample rate {sample_rate_hz} Hz must be ≥ 1000 Hz")));
        }
        if pinion_teeth == 0 {
            return Err(bank_err("pinion_teeth must be ≥ 1".into()));
        }
        let mut orders: Vec<f64> = vec![];
        let mut sensors = Vec::with_capacity(specs.len());
        for (i, s) in specs.iter().enumerate() {
            if s.name.is_empty() || specs[..i].iter().any(|o| o.name == s.name) {
                return Err(invalid(&s.name, "sensor names must be non-empty and distinct"));
            }
            s.chain.validate().map_err(|e| spec(&s.name, e))?;
            s.orders.validate(pinion_teeth).map_err(|e| spec(&s.name, e))?;
            let (path, report) = realise_path(s, sample_rate_hz)?;
            let weighting = match s.a_weighted() {
                true => Some(weighting::a_weighting(sample_rate_hz).map_err(|e| realise(&s.name, e))?),
                false => None,
            };
            let so = s.orders.shaft_orders(pinion_teeth);
            let mut index = vec![];
            for o in &so {
                match orders.iter().position(|x| x == o) {
                    Some(k) => index.push(k),
                    None => {
                        orders.push(*o);
                        index.push(orders.len() - 1);
                    }
                }
            }
            sensors.push(Sensor {
                name: s.name.clone(),
                kind: s.kind,
                path,
                chain: Chain::new(s.chain),
                weighting,
                readings: Rev::new(),
                tracker: Tracker::new(so, index, pinion_teeth, s.orders.window_revolutions),
                report,
                levels: SensorLevels::default(),
                prev: (0.0, 0.0, false),
            });
        }
        let phasors = vec![(1.0, 0.0); orders.len()];
        let gcd = |mut a: u64, mut b: u64| {
            while b != 0 {
                (a, b) = (b, a % b);
            }
            a
        };
        let base = specs
            .iter()
            .map(|s| u64::from(s.orders.window_revolutions))
            .fold(1u64, |l, r| (l / gcd(l, r) * r).min(1 << 20)) as u32;
        // validate() made o·R whole for each sensor's R, so o·base is whole too.
        let powers = orders.iter().map(|o| (o * f64::from(base)).round() as u64).collect();
        Ok(SensorBank {
            sensors,
            sample_rate: sample_rate_hz,
            inputs: Rev::new(),
            track: Vec::with_capacity(BLOCK),
            block_phasors: Vec::with_capacity(BLOCK * orders.len()),
            scratch: Box::new(Scratch {
                y: [0.0; BLOCK],
                v: [0.0; BLOCK],
                va: [0.0; BLOCK],
                clipped: [false; BLOCK],
                lanes: [[0.0; LANES]; BLOCK],
            }),
            primed: false,
            phases: [0.0; discrete::DELAY_SAMPLES + 2],
            samples: 0,
            reference_phase: 0.0,
            phasors,
            base,
            powers,
            pinion_teeth,
            wide: Avx2Fma::detect(),
        })
    }
    /// Number of sensors.
    pub fn len(&self) -> usize {
        self.sensors.len()
    }
    /// Whether the bank has no sensors.
    pub fn is_empty(&self) -> bool {
        self.sensors.is_empty()
    }
    /// Sensor i's name.
    pub fn name(&self, i: usize) -> &str {
        &self.sensors[i].name
    }
    /// Sensor i's kind.
    pub fn kind(&self, i: usize) -> SensorKind {
        self.sensors[i].kind
    }
    /// The sensor named `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.sensors.iter().position(|s| s.name == name)
    }
    /// The sample rate, Hz.
    pub fn sample_rate(&self) -> f64 {
        self.sample_rate
    }
    /// The fixed delay of every sensor signal behind its inputs, samples: the value out
    /// of `step` belongs to the time of the inputs `delay_samples()` calls earlier
    /// (stamp it so). See [`discrete`] for why.
    pub fn delay_samples(&self) -> usize {
        discrete::DELAY_SAMPLES
    }
    /// How well sensor i's realisation matches its model.
    pub fn report(&self, i: usize) -> PathReport {
        self.sensors[i].report
    }
    /// Time for every path to settle from a start, s (the slowest pole's decay to e⁻⁷).
    pub fn settling_time(&self) -> f64 {
        let dt = 1.0 / self.sample_rate;
        let weighting = |s: &Sensor| s.weighting.as_ref().map_or(0.0, |w| w.settling_time(dt));
        self.sensors.iter().map(|s| s.path.settling_time(dt).max(weighting(s))).fold(0.0, f64::max)
    }
    /// One waveform sample in: the six bearing force components (pinion x,y,z in S1
    /// then gear x,y,z in S2, N — Sample.pinion_bearing / gear_bearing) and the mesh
    /// phase (rad); each sensor's value out (out.len() == len()). No allocation, no locks.
    /// The same as [`SensorBank::step_block`] with a block of one sample.
    pub fn step(&mut self, forces: &[f64; 6], mesh_phase: f64, out: &mut [f64]) {
        self.step_block(std::slice::from_ref(forces), std::slice::from_ref(&mesh_phase), out);
    }
    /// A block of waveform samples in (`forces[k]` and `mesh_phase[k]` as in
    /// [`SensorBank::step`]); each sensor's values out, sensor by sensor:
    /// `out[i * forces.len() + k]` is sensor i's value for sample k. The results are bit
    /// for bit those of stepping the samples one by one, whatever the block lengths
    /// (each sample's arithmetic is the same; only the order in which sensors and
    /// samples are visited differs), so a caller may block as suits it. No allocation,
    /// no locks.
    ///
    /// On x86-64 CPUs with AVX2 and FMA (chosen once in `new`) the sections and the
    /// direct FIR run as AVX2 intrinsics, four sections or taps per instruction, and the
    /// rest of the loop is compiled for AVX2 and FMA. The results are bit for bit those
    /// of the baseline build: both take the same fused multiply-adds in the same order
    /// (`f64::mul_add` in the baseline, which there is libm's `fma`: exact, but a call
    /// per product, so the baseline build is the slow one; it serves CPUs without FMA
    /// and the comparison), so only the vector width differs (`tests/sensors.rs`
    /// checks it). Why fused: one instruction and one rounding instead of two per
    /// product; the sections and FIR are about 3/4 multiply-adds.
    pub fn step_block(&mut self, forces: &[[f64; INPUTS]], mesh_phase: &[f64], out: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        if self.wide.is_some() {
            // SAFETY: `wide` holds an `Avx2Fma`, made only where the CPU reports AVX2 and FMA.
            unsafe { self.step_block_avx2(forces, mesh_phase, out) };
            return;
        }
        self.step_block_any(forces, mesh_phase, out);
    }
    /// Use the AVX2 build of [`SensorBank::step`] where the CPU has it (the default) or
    /// not (`false`: the baseline x86-64 build, for comparing the two).
    #[doc(hidden)]
    pub fn set_wide(&mut self, wide: bool) {
        self.wide = if wide { Avx2Fma::detect() } else { None };
    }
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn step_block_avx2(&mut self, forces: &[[f64; INPUTS]], mesh_phase: &[f64], out: &mut [f64]) {
        self.step_block_any(forces, mesh_phase, out);
    }
    #[inline(always)]
    fn step_block_any(&mut self, forces: &[[f64; INPUTS]], mesh_phase: &[f64], out: &mut [f64]) {
        let total = forces.len().min(mesh_phase.len());
        debug_assert_eq!(forces.len(), mesh_phase.len(), "one mesh phase per sample");
        debug_assert_eq!(out.len(), self.sensors.len() * total, "out.len() must be len() × samples");
        let mut start = 0;
        while start < total {
            let len = (total - start).min(BLOCK);
            self.piece(&forces[start..start + len], &mesh_phase[start..start + len], out, total, start);
            start += len;
        }
    }
    /// Step `forces.len()` ≤ [`BLOCK`] samples; sensor i's value for sample k goes to
    /// `out[i * stride + offset + k]`.
    #[inline(always)]
    fn piece(&mut self, forces: &[[f64; INPUTS]], mesh_phase: &[f64], out: &mut [f64], stride: usize, offset: usize) {
        const D: usize = discrete::DELAY_SAMPLES;
        let len = forces.len();
        let first = !self.primed;
        if first {
            self.inputs.fill(&forces[0]);
            let Some(h) = self.inputs.view(0).first_chunk::<HIST>() else { unreachable!("history of {HIST}") };
            for s in &mut self.sensors {
                s.path.prime(h);
            }
            self.reference_phase = mesh_phase[0];
        }
        let room = self.inputs.push(len);
        for (k, f) in forces.iter().enumerate() {
            room[(len - 1 - k) * INPUTS..][..INPUTS].copy_from_slice(f);
        }
        let inputs = self.inputs.view(len);
        // The phase of every sample, and the tracked sample's phasors.
        let ring = self.phases.len() as u64;
        let orders = self.phasors.len();
        self.track.clear();
        self.block_phasors.clear();
        for (k, &phase) in mesh_phase.iter().enumerate() {
            let n = self.samples + k as u64;
            self.phases[(n % ring) as usize] = phase;
            // The value out now belongs to input sample n − D; the one before it
            // (tracked now) to n − D − 1, spanning the phase to n − D.
            let tracked = n > D as u64;
            let (mut rel, mut span) = (0.0, 0.0);
            if tracked {
                let a = self.phases[((n - D as u64 - 1) % ring) as usize];
                let b = self.phases[((n - D as u64) % ring) as usize];
                rel = a - self.reference_phase;
                span = (b - a).abs();
                let shaft = rel / self.pinion_teeth as f64;
                // e^{−jφ/base}, then each order's power of it by squaring.
                let (sn, cs) = (shaft / f64::from(self.base)).sin_cos();
                let root = (cs, -sn);
                for (p, &m) in self.phasors.iter_mut().zip(&self.powers) {
                    *p = cpow(root, m);
                }
            }
            self.track.push((tracked, rel, span));
            // Weighted by the phase the sample spans here, once for every sensor.
            self.block_phasors.extend(self.phasors.iter().map(|&(c, s)| (c * span, s * span)));
        }
        // Every sensor is stepped even if `out` is short, so none falls out of step.
        let z = &mut *self.scratch;
        for (i, s) in self.sensors.iter_mut().enumerate() {
            s.path.step_block(inputs, len, &mut z.y, &mut z.lanes, self.wide);
            for k in 0..len {
                (z.v[k], z.clipped[k]) = s.chain.apply(z.y[k]);
            }
            if let Some(weighting) = &mut s.weighting {
                if first {
                    s.readings.fill(&[z.v[0]]);
                    let Some(h) = s.readings.view(0).first_chunk::<DIRECT_TAPS>() else { unreachable!("history") };
                    weighting.prime(h);
                }
                let room = s.readings.push(len);
                for k in 0..len {
                    room[len - 1 - k] = z.v[k];
                }
                weighting.step_block(s.readings.view(len), len, &mut z.va, &mut z.lanes, self.wide);
            } else {
                // Summed by the tracker but not reported (NaN below).
                z.va[..len].fill(0.0);
            }
            if let Some(o) = out.get_mut(i * stride + offset..) {
                for (o, v) in o.iter_mut().zip(&z.v[..len]) {
                    *o = *v;
                }
            }
            // Sample k tracks the reading before it (k − 1, or the last of the block before).
            let prev = s.prev;
            let (v, va, cl) = (&z.v, &z.va, &z.clipped);
            let reading = |k: usize| if k == 0 { prev } else { (v[k - 1], va[k - 1], cl[k - 1]) };
            let index0 = self.samples.wrapping_sub(1);
            let run = Run { index0, reading, track: &self.track, phasors: &self.block_phasors, stride: orders };
            let done = s.tracker.push_run(run);
            if done > 0 {
                let w = s.tracker.last();
                let a_rms = if s.weighting.is_some() { w.a_rms } else { f64::NAN };
                let base = if s.weighting.is_some() { w.a_rms } else { w.rms };
                s.levels = SensorLevels {
                    rms: w.rms,
                    a_weighted_rms: a_rms,
                    level_db: 20.0 * (base / s.kind.reference()).max(1e-15).log10(),
                    orders: w.orders,
                    order_count: s.tracker.orders.len(),
                    window_first_sample: w.first_sample,
                    window_samples: w.samples,
                    windows: s.levels.windows + u64::from(done),
                    clipped_samples: w.clipped,
                };
            }
            if len > 0 {
                s.prev = (z.v[len - 1], z.va[len - 1], z.clipped[len - 1]);
            }
        }
        self.primed = true;
        self.samples += len as u64;
    }
    /// The latest levels of sensor i (over its last whole order-tracking window).
    pub fn levels(&self, i: usize) -> SensorLevels {
        self.sensors[i].levels
    }
    /// Back to the state before the first sample (the next one primes the filters).
    pub fn reset(&mut self) {
        self.primed = false;
        self.samples = 0;
        self.inputs.fill(&[0.0; INPUTS]);
        for s in &mut self.sensors {
            s.path.reset();
            if let Some(w) = &mut s.weighting {
                w.reset();
            }
            s.chain.reset();
            s.tracker.reset();
            s.levels = SensorLevels::default();
            s.prev = (0.0, 0.0, false);
            s.readings.fill(&[0.0]);
        }
    }
}

/// z^m by squaring, z = (re, im).
#[inline]
fn cpow(mut z: (f64, f64), mut m: u64) -> (f64, f64) {
    let mut r = (1.0, 0.0);
    let mul = |a: (f64, f64), b: (f64, f64)| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
    while m > 0 {
        if m & 1 == 1 {
            r = mul(r, z);
        }
        z = mul(z, z);
        m >>= 1;
    }
    r
}

/// The continuous model of a path (modal, or the FRF's fit) realised at the rate.
fn realise_path(s: &SensorSpec, sample_rate: f64) -> Result<(Path, PathReport), SensorError> {
    match &s.path {
        TransferPath::Modal(m) => {
            m.validate().map_err(|e| spec(&s.name, e))?;
            let d: Path = discrete::realise_within(m, sample_rate, discrete::BAND_LOW_HZ, SHORT_FIR_BUDGET)
                .map_err(|e| realise(&s.name, e))?;
            let report = PathReport {
                discretisation: d.accuracy,
                fit_residual: 0.0,
                poles: m.poles().len(),
                folded_poles: d.folded_poles,
                direct_taps: d.taps,
            };
            Ok((d, report))
        }
        TransferPath::Frf(f) => fit::realise_frf(&s.name, f, sample_rate),
    }
}
