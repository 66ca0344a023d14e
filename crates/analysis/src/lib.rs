//! Offline analyses built on the physics library (no I/O here: callers print or write).

pub mod bench;
pub mod calibration;
pub mod spectrum;
pub mod sweep;
pub mod table2;
pub mod validation;
