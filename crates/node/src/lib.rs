//! The hypoid_dynamics ROS 2 node: `--ros-args` ([`args`]), its parameters
//! ([`node_params`]), the sans-io engine that turns commands into outputs ([`engine`]),
//! the DDS I/O ([`node`]), the watchdog, the recorder, and the offline re-simulation
//! and replay of bags ([`resim`], [`replay`]).

pub mod args;
pub mod batch;
pub mod commands;
pub mod engine;
pub mod graph;
pub mod node;
pub mod node_params;
pub mod recorder;
pub mod replay;
pub mod resim;
pub mod stats;
pub mod watchdog;
