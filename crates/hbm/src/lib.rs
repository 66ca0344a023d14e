//! Periodic steady states by harmonic balance (HB), continued in frequency by
//! pseudo-arclength, with stability from Floquet multipliers.
//!
//! Why written here: no Rust crate does harmonic balance or numerical continuation (the
//! established codes are MATLAB: NLvib, MANLAB, HBSS_Cont). The pieces are the textbook
//! ones (Krack & Gross, *Harmonic Balance for Nonlinear Vibration Problems*, 2019):
//! nalgebra for the dense linear algebra (LU, eigenvalues), rustfft for the AFT.
//!
//! - [`aft`]: Fourier coefficients ⇄ time samples, the AFT Jacobian;
//! - [`system`]: a system whose nonlinearity acts through a few scalar coordinates, its
//!   balance condensed exactly onto them;
//! - [`newton`]: damped Newton at fixed frequency;
//! - [`continuation`]: arc-length continuation, folds;
//! - [`floquet`]: monodromy matrix by the crate's integrator, multipliers, bifurcations;
//! - [`gear`]: the NLTI hypoid pair as such a system, its frequency response;
//! - [`nltv`]: the NLTV pair (phase-dependent mesh) on its 9 coordinates, the
//!   time-varying terms evaluated by AFT with the backlash law;
//! - [`oscillator`]: NLvib's 2-DOF benchmark with a unilateral spring;
//! - [`subharmonic`]: period-k balances, branch switching at period doublings.
//!
//! The hypoid pair's frequency response by continuation, 1000–1100 Hz mesh at 113 N·m
//! (NLTI; the gear pair from `hypoid_config`, a dev-dependency here: the library itself
//! takes a [`hypoid_model::dynamics::GearPair`] however it was built):
//!
//! ```
//! use hypoid_hbm::gear::{CurveSettings, GearHbm};
//! use hypoid_model::dynamics::{GearPair, ModelKind};
//!
//! let pair = GearPair::new(&hypoid_config::default_params()?)?;
//! let hb = GearHbm::new(&pair, ModelKind::Nlti, 113.0)?;
//! let s = CurveSettings { from_hz: 1000.0, to_hz: 1100.0, stability: false, ..CurveSettings::default() };
//! let curve = hb.curve(&s)?;
//! for p in curve.points.iter().step_by(4) {
//!     let r = &p.response; // a hypoid_model::response::SweepPoint, as a time sweep reports it
//!     println!("{:7.1} Hz: mesh force RMS {:6.1} N, separated {:.2}", r.mesh_hz, r.force_rms, r.separated_fraction);
//! }
//! assert!(curve.points.len() > 2 && curve.points.iter().all(|p| p.response.force_rms > 0.0));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]
// Index loops here follow the subscripts of the equations (harmonic k, channel j,
// sample n) across several arrays at once; iterator chains would hide that.
#![allow(clippy::needless_range_loop)]

pub mod aft;
pub mod continuation;
pub mod floquet;
pub mod gear;
mod layer;
pub mod newton;
pub mod nltv;
pub mod oscillator;
pub mod subharmonic;
pub mod system;
