//! hypoid_dynamics: real-time nonlinear dynamics of a hypoid gear pair (Cheng & Lim,
//! ASME J. Mech. Des. 125, 2003), as a library, a command line and a ROS 2 node.
//!
//! Layers, one way: [`physics`] knows nothing of ROS or files; [`config`] reads
//! parameters and [`mesh_file`] mesh tables; [`analysis`] runs offline studies on the physics; the CLI is a client of all.

pub mod analysis;
pub mod cli;
pub mod config;
pub mod mesh_file;
pub mod physics;
pub mod plot;
pub mod ros;
pub mod sensors;
