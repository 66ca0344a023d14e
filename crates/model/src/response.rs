//! The steady-state response figures of one operating point, as a sweep and harmonic
//! balance both report them.

/// Steady-state figures of one operating point (a sweep step or a harmonic-balance
/// solution).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SweepPoint {
    /// Mesh frequency, Hz.
    pub mesh_hz: f64,
    /// Mean mesh force, N.
    pub force_mean: f64,
    /// RMS of the mesh force about its mean, N.
    pub force_rms: f64,
    /// Peak-to-peak mesh force, N.
    pub force_pp: f64,
    /// RMS of δd about its mean, m.
    pub dte_rms: f64,
    /// RMS of the pinion bearing force magnitude about its mean, N.
    pub pinion_bearing_rms: f64,
    /// RMS of the gear bearing force magnitude about its mean, N.
    pub gear_bearing_rms: f64,
    /// Fraction of recorded time separated (harmonic balance: of the period's samples).
    pub separated_fraction: f64,
    /// Fraction of recorded time in back-side contact (harmonic balance: of the samples).
    pub back_fraction: f64,
}
