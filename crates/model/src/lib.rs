//! The physics library: the hypoid geared rotor model of Cheng & Lim (2003), its solver
//! and its linear analyses. It knows nothing of ROS, files or the command line.
//!
//! - [`params`]: everything the model needs ([`params::ModelParams`]), plain data in SI;
//! - [`geometry`]: the mean-point mesh built from the blank data
//!   ([`geometry::mean_point_mesh`]);
//! - [`mesh`], [`lte`], [`mesh_table`], [`contact_path`], [`spline`]: the loaded mesh
//!   (stiffness, loaded transmission error) and the tables of the time-varying mesh;
//! - [`backlash`], [`bearing`]: contact states and the supports;
//! - [`dynamics`]: the equations of motion ([`dynamics::GearPair`],
//!   [`dynamics::ModelKind`]: NLTV, NLTI, LTI);
//! - [`integrator`]: the hybrid (event-locating) Dormand–Prince integrator;
//! - [`simulator`]: the model as its clients run it ([`simulator::Simulator`]);
//! - [`modal`]: the linear model, its modes and harmonic response;
//! - [`response`]: the steady-state figures of an operating point
//!   ([`response::SweepPoint`]), which sweeps and harmonic balance both report.
//!
//! The parameters normally come from `params/cheng_lim_2003.yaml` through
//! `hypoid_config`, which depends on this crate (not the other way round). The mesh
//! geometry needs only the blank, whose `Default` is Table 1 of the paper:
//!
//! ```
//! use hypoid_model::geometry::{mean_point_mesh, GearBlank};
//!
//! let mesh = mean_point_mesh(&GearBlank::default()).expect("Table 1 blank");
//! let (rm1, rm2) = mesh.mean_radii;
//! println!(
//!     "rm1 {:.2} mm, rm2 {:.2} mm, λ1 {:.2} mm, λ2 {:.2} mm",
//!     rm1 * 1e3,
//!     rm2 * 1e3,
//!     mesh.lambda1() * 1e3,
//!     mesh.lambda2() * 1e3
//! );
//! // rm1 40.48 mm, rm2 145.34 mm, λ1 26.27 mm, λ2 112.97 mm
//! assert!((mesh.lambda2() / mesh.lambda1() - 43.0 / 10.0).abs() < 1e-9);
//! ```
//!
//! A whole model from the paper's gear set (`ModelParams::default()`, equal to the params
//! file's values: `hypoid_config` tests that they agree), its first natural frequency and
//! a short simulation:
//!
//! ```
//! use hypoid_model::dynamics::{GearPair, ModelKind};
//! use hypoid_model::integrator::StepControl;
//! use hypoid_model::modal::{linear_model, modes};
//! use hypoid_model::params::ModelParams;
//! use hypoid_model::simulator::{SimConfig, Simulator};
//!
//! let params = ModelParams::default();
//! let pair = GearPair::new(&params)?;
//! let first = &modes(&linear_model(&pair, &pair.mesh.at_torque(113.0)))[0];
//! println!("mode 1: {:.1} Hz ({})", first.frequency_hz, first.dominant.join("-")); // 206.2 Hz; Table 2: 204.1
//!
//! let control = StepControl::default(); // rtol 1e-6, atol 1e-11, largest step 0.1 ms
//! let speed = 1800.0 * std::f64::consts::TAU / 60.0; // rad/s
//! let cfg = SimConfig { kind: ModelKind::Nlti, torque: 113.0, speed, sample_rate: 25_600.0, control };
//! let mut sim = Simulator::new(pair, cfg)?;
//! let mut peak = 0.0f64;
//! sim.advance(0.02, |s| peak = peak.max(s.mesh_force))?;
//! println!("W0 {:.1} N, peak mesh force {peak:.1} N over 0.02 s", sim.sample_now().static_force);
//! assert!(peak > sim.sample_now().static_force);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! The feature `test-support` adds `mesh_table::test_support`, sample mesh tables for
//! the tests of crates that read table files (`hypoid_config`'s dev-dependency).
#![warn(missing_docs)]

pub mod backlash;
pub mod bearing;
pub mod contact_path;
pub mod dynamics;
pub mod geometry;
pub mod integrator;
pub mod lte;
pub mod mesh;
pub mod mesh_table;
pub mod modal;
pub mod params;
pub mod response;
pub mod simulator;
pub mod spline;
