//! Spectra of the steady-state response (Figs. 9 and 17 of the paper) and speed-sweep
//! order maps (Fig. 18): FFT (rustfft) over a whole number of mesh cycles, so the mesh
//! harmonics fall exactly on bins and need no window.

use rayon::prelude::*;
use rustfft::{num_complex::Complex, FftPlanner};

use hypoid_model::dynamics::GearPair;
use hypoid_model::integrator::SolverError;
use hypoid_model::simulator::{CommandError, Sample, SimConfig, Simulator};
use hypoid_sensors::SensorError;

/// Why a sensor's spectrum ([`sensor_spectrum`], [`sensor_samples`]) could not be taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpectrumError {
    /// The sensor bank cannot be built from the specs at the rate.
    #[error(transparent)]
    Sensors(#[from] SensorError),
    /// The simulator refused its configuration.
    #[error(transparent)]
    Simulator(#[from] CommandError),
    #[error("solver: {0}")]
    Solver(#[from] SolverError),
    /// Fewer samples than asked for came out (a bug).
    #[error("internal: {got} of {want} sensor samples")]
    ShortRecord { got: usize, want: usize },
}

/// Which output to analyse.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Output {
    /// Dynamic mesh force, N.
    MeshForce,
    /// Dynamic transmission error, m.
    Dte,
    /// Magnitude of the pinion bearing force, N.
    PinionBearing,
    /// Magnitude of the gear bearing force, N.
    GearBearing,
}

impl Output {
    pub fn parse(s: &str) -> Option<Output> {
        Some(match s {
            "mesh_force" => Output::MeshForce,
            "dte" => Output::Dte,
            "pinion_bearing" => Output::PinionBearing,
            "gear_bearing" => Output::GearBearing,
            _ => return None,
        })
    }
    pub fn name(self) -> &'static str {
        match self {
            Output::MeshForce => "mesh_force",
            Output::Dte => "dte",
            Output::PinionBearing => "pinion_bearing",
            Output::GearBearing => "gear_bearing",
        }
    }
    pub fn unit(self) -> &'static str {
        match self {
            Output::Dte => "m",
            _ => "N",
        }
    }
    pub fn of(self, s: &Sample) -> f64 {
        let mag = |v: &[f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        match self {
            Output::MeshForce => s.mesh_force,
            Output::Dte => s.dte,
            Output::PinionBearing => mag(&s.pinion_bearing),
            Output::GearBearing => mag(&s.gear_bearing),
        }
    }
}

/// A single-sided amplitude spectrum.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Spectrum {
    pub mesh_hz: f64,
    /// Bin frequencies, Hz.
    pub frequency_hz: Vec<f64>,
    /// Amplitude at each bin (units of the output; the mean at 0 Hz).
    pub amplitude: Vec<f64>,
}

impl Spectrum {
    /// Amplitude at mesh order k (exact bin).
    pub fn at_order(&self, k: f64) -> f64 {
        let df = self.frequency_hz.get(1).copied().unwrap_or(1.0);
        let i = (k * self.mesh_hz / df).round() as usize;
        self.amplitude.get(i).copied().unwrap_or(0.0)
    }
}

/// Amplitude spectrum of uniformly sampled `x` at `rate` Hz.
pub fn amplitude_spectrum(x: &[f64], rate: f64) -> (Vec<f64>, Vec<f64>) {
    let n = x.len();
    let mut buf: Vec<Complex<f64>> = x.iter().map(|v| Complex::new(*v, 0.0)).collect();
    FftPlanner::new().plan_fft_forward(n.max(1)).process(&mut buf);
    let half = n / 2 + 1;
    let f = (0..half).map(|k| k as f64 * rate / n as f64).collect();
    let a = (0..half).map(|k| buf[k].norm() / n as f64 * if k == 0 { 1.0 } else { 2.0 }).collect();
    (f, a)
}

/// Steady-state spectrum at a mesh frequency: settle, then record `cycles` mesh cycles
/// at `per_cycle` samples per cycle.
pub fn steady_spectrum(
    pair: &GearPair,
    sim: SimConfig,
    mesh_hz: f64,
    output: Output,
    settle_cycles: f64,
    cycles: usize,
    per_cycle: usize,
) -> Result<Spectrum, SolverError> {
    let rate = mesh_hz * per_cycle as f64;
    let x: Vec<f64> =
        steady_samples(pair, sim, mesh_hz, settle_cycles, cycles, per_cycle)?.iter().map(|s| output.of(s)).collect();
    let (frequency_hz, amplitude) = amplitude_spectrum(&x, rate);
    Ok(Spectrum { mesh_hz, frequency_hz, amplitude })
}

/// `cycles` whole mesh cycles of steady-state samples, `per_cycle` to a cycle, after
/// `settle_cycles` (rounded up to whole cycles, so the first sample is at mesh phase 0).
pub fn steady_samples(
    pair: &GearPair,
    sim: SimConfig,
    mesh_hz: f64,
    settle_cycles: f64,
    cycles: usize,
    per_cycle: usize,
) -> Result<Vec<hypoid_model::simulator::Sample>, SolverError> {
    let z1 = pair.params.blank.pinion_teeth as f64;
    let rate = mesh_hz * per_cycle as f64;
    let cfg = SimConfig { speed: std::f64::consts::TAU * mesh_hz / z1, sample_rate: rate, ..sim };
    let mut s =
        Simulator::new(pair.clone(), cfg).map_err(|e| SolverError::OutOfRange { t: 0.0, what: e.to_string() })?;
    let t0 = settle_cycles.ceil() / mesh_hz;
    s.advance(t0, |_| {})?;
    let _ = s.set_sample_rate(rate);
    let n = cycles * per_cycle;
    let mut x = Vec::with_capacity(n + 1);
    s.advance(t0 + (n as f64 - 0.5) / rate, |smp| x.push(*smp))?;
    x.truncate(n);
    Ok(x)
}

/// Steady-state spectrum of a virtual sensor at a mesh frequency: the model sampled at
/// a whole number of samples per mesh cycle, at least `min_rate` Hz (the sensors'
/// discretisation holds to 0.39 of the rate), the bank built at that rate and fed from
/// the start, settled for `settle_cycles` or the bank's settling time if longer, then
/// `cycles` mesh cycles recorded with the bank's fixed delay removed (each value goes
/// with the inputs it belongs to).
#[allow(clippy::too_many_arguments)] // the arguments of `steady_spectrum`, plus the sensors
pub fn sensor_spectrum(
    pair: &GearPair,
    sim: SimConfig,
    mesh_hz: f64,
    specs: &[hypoid_sensors::SensorSpec],
    sensor: usize,
    settle_cycles: f64,
    cycles: usize,
    min_rate: f64,
) -> Result<Spectrum, SpectrumError> {
    let per_cycle = (min_rate / mesh_hz).ceil().max(8.0);
    let rate = per_cycle * mesh_hz;
    let x = sensor_samples(pair, sim, mesh_hz, specs, sensor, settle_cycles, cycles * per_cycle as usize, rate)?;
    let (frequency_hz, amplitude) = amplitude_spectrum(&x, rate);
    Ok(Spectrum { mesh_hz, frequency_hz, amplitude })
}

/// `n` steady samples of sensor `sensor` at `rate` Hz (see [`sensor_spectrum`]), after
/// a whole number of settled mesh cycles.
#[allow(clippy::too_many_arguments)]
pub fn sensor_samples(
    pair: &GearPair,
    sim: SimConfig,
    mesh_hz: f64,
    specs: &[hypoid_sensors::SensorSpec],
    sensor: usize,
    settle_cycles: f64,
    n: usize,
    rate: f64,
) -> Result<Vec<f64>, SpectrumError> {
    let z1 = pair.params.blank.pinion_teeth;
    let mut bank = hypoid_sensors::SensorBank::new(specs, rate, z1)?;
    let cfg = SimConfig { speed: std::f64::consts::TAU * mesh_hz / z1 as f64, sample_rate: rate, ..sim };
    let mut s = Simulator::new(pair.clone(), cfg)?;
    let settle = settle_cycles.max(bank.settling_time() * mesh_hz).ceil();
    let first = (settle * rate / mesh_hz).round() as usize + bank.delay_samples();
    let total = first + n;
    let mut out = vec![0.0; bank.len()];
    let mut x = Vec::with_capacity(n);
    let mut k = 0usize;
    s.advance((total as f64 - 0.5) / rate, |smp| {
        bank.step(&smp.bearing_forces(), smp.mesh_phase, &mut out);
        if k >= first && x.len() < n {
            x.push(out[sensor]);
        }
        k += 1;
    })?;
    if x.len() < n {
        return Err(SpectrumError::ShortRecord { got: x.len(), want: n });
    }
    Ok(x)
}

/// The steady mesh load at one mesh frequency (Figs. 8–9): the samples, their mean, the
/// RMS of their dynamic part, their peak-to-peak and the amplitudes of mesh orders 1–8.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshLoad {
    /// [`steady_samples`]: whole mesh cycles, `per_cycle` samples each.
    pub samples: Vec<Sample>,
    pub mean: f64,
    pub rms: f64,
    pub peak_to_peak: f64,
    /// Amplitude at mesh orders 1–8, N (0 above the Nyquist order).
    pub orders: Vec<f64>,
}

/// [`MeshLoad`] of `cycles` whole mesh cycles at `per_cycle` samples per cycle after
/// `settle_cycles`.
pub fn steady_mesh_load(
    pair: &GearPair,
    sim: SimConfig,
    mesh_hz: f64,
    settle_cycles: f64,
    cycles: usize,
    per_cycle: usize,
) -> Result<MeshLoad, SolverError> {
    let samples = steady_samples(pair, sim, mesh_hz, settle_cycles, cycles, per_cycle)?;
    let f: Vec<f64> = samples.iter().map(|s| s.mesh_force).collect();
    let mean = f.iter().sum::<f64>() / f.len() as f64;
    let rms = (f.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / f.len() as f64).sqrt();
    let (lo, hi) = f.iter().fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    let (_, amp) = amplitude_spectrum(&f, mesh_hz * per_cycle as f64);
    let orders = (1..=8).map(|k| amp.get(k * cycles).copied().unwrap_or(0.0)).collect();
    Ok(MeshLoad { samples, mean, rms, peak_to_peak: hi - lo, orders })
}

/// An order map (Fig. 18): at each of the mesh frequencies `mesh_hz`, in parallel, the
/// amplitudes of `output` at the mesh `orders` in its [`steady_spectrum`];
/// `[frequency][order]`.
#[allow(clippy::too_many_arguments)] // the arguments of `steady_spectrum`, plus the orders
pub fn order_map(
    pair: &GearPair,
    sim: SimConfig,
    mesh_hz: &[f64],
    output: Output,
    settle_cycles: f64,
    cycles: usize,
    per_cycle: usize,
    orders: &[f64],
) -> Result<Vec<Vec<f64>>, SolverError> {
    mesh_hz
        .par_iter()
        .map(|&f| {
            let s = steady_spectrum(pair, sim, f, output, settle_cycles, cycles, per_cycle)?;
            Ok(orders.iter().map(|&k| s.at_order(k)).collect())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn amplitude_of_a_tone_on_a_bin() {
        let rate = 1000.0;
        let x: Vec<f64> =
            (0..1000).map(|i| 2.0 + 3.0 * (std::f64::consts::TAU * 50.0 * i as f64 / rate).cos()).collect();
        let (f, a) = amplitude_spectrum(&x, rate);
        assert!((f[50] - 50.0).abs() < 1e-12);
        assert!((a[50] - 3.0).abs() < 1e-9 && (a[0] - 2.0).abs() < 1e-9);
        assert!(a[49] < 1e-9);
    }
}
