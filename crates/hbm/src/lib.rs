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

// Index loops here follow the subscripts of the equations (harmonic k, channel j,
// sample n) across several arrays at once; iterator chains would hide that.
#![allow(clippy::needless_range_loop)]

pub mod aft;
pub mod continuation;
pub mod floquet;
pub mod gear;
pub mod newton;
pub mod nltv;
pub mod oscillator;
pub mod subharmonic;
pub mod system;
