//! Offline analyses built on the physics library (no I/O here: callers print or write).

pub mod calibration;
pub mod table2;
pub mod sweep;
pub mod validation;
pub mod bench;
