//! Offline analyses built on the physics library (no I/O here: callers print or write).

pub mod calibration;
pub mod table2;
