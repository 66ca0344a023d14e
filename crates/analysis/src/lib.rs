//! Offline analyses built on the physics library (no I/O here: callers print or write).
//!
//! - [`sweep`]: stepped frequency sweeps (state carried from step to step, so jumps
//!   and hysteresis show), optionally with virtual sensors, and their jumps and
//!   separation bands;
//! - [`spectrum`]: steady-state samples, amplitude spectra over whole mesh cycles and
//!   speed-sweep order maps, of model outputs and sensors;
//! - [`table2`]: Table 2 of the paper and the comparison of our modes with it;
//! - [`calibration`]: the inferred parameters that Table 2 pins down (bending levers, km
//!   per torque);
//! - [`validation`]: the checks against closed forms and the paper (clearance
//!   oscillator, linear chain, forced response, statics, separation);
//! - [`bench`](mod@bench): the timing cases of `hypoid_dynamics bench`.
//!
//! The steady-state figures of a step are [`hypoid_model::response::SweepPoint`]s
//! (re-exported as [`sweep::SweepPoint`]), the same type harmonic balance reports. A
//! short up-sweep at 113 N·m:
//!
//! ```
//! use hypoid_analysis::sweep::{frequencies, sweep, SweepConfig};
//! use hypoid_model::dynamics::GearPair;
//! use hypoid_model::simulator::SimConfig;
//!
//! let map = hypoid_config::default_map();
//! let pair = GearPair::new(&hypoid_config::model_params(&map)?)?;
//! let cfg = SweepConfig {
//!     // the speed is set per step from its mesh frequency
//!     sim: SimConfig {
//!         kind: hypoid_config::model_kind(&map)?,
//!         torque: 113.0,
//!         speed: 100.0,
//!         sample_rate: 1000.0,
//!         control: hypoid_config::step_control(&map)?,
//!     },
//!     mesh_hz: frequencies(900.0, 1100.0, 100.0), // 900, 1000, 1100 Hz
//!     settle_cycles: 100.0,
//!     record_cycles: 20.0,
//!     samples_per_cycle: 32.0,
//!     lte_harmonics: None,
//!     stiffness: None,
//! };
//! for p in sweep(&pair, &cfg, |_step| {})? {
//!     println!("{:6.0} Hz: mesh force RMS {:6.1} N, DTE RMS {:.3e} m", p.mesh_hz, p.force_rms, p.dte_rms);
//! }
//!
//! // Our natural frequencies against Table 2.
//! let worst = hypoid_analysis::table2::compare(&pair).iter().map(|c| c.error_percent.abs()).fold(0.0, f64::max);
//! println!("largest difference from Table 2: {worst:.2} %");
//! assert!(worst < 5.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod bench;
pub mod calibration;
pub mod spectrum;
pub mod sweep;
pub mod table2;
pub mod validation;
