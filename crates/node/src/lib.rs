//! The hypoid_dynamics ROS 2 node: `--ros-args` ([`args`]), its parameters
//! ([`node_params`]), the sans-io engine that turns commands into outputs ([`engine`]),
//! the DDS I/O ([`node`]), the watchdog, the recorder, and the offline re-simulation
//! and replay of bags ([`resim`], [`replay`]).
//!
//! [`node::run`] runs the node until SIGINT or SIGTERM (what `hypoid_dynamics node`
//! calls, with the arguments after `node`):
//!
//! ```no_run
//! let args: Vec<String> = ["--ros-args", "-p", "initial_torque:=113.0"].map(String::from).to_vec();
//! hypoid_node::node::run(&args)?;
//! # Ok::<(), hypoid_node::node::NodeError>(())
//! ```
//!
//! The [`engine::Engine`] does the node's work without DDS or a clock: commands in,
//! ticks at model times, messages out, each with its index in the topic table. The
//! real-time loop and `resim` both drive one. Twenty ticks (20 ms) of the node on the
//! built-in parameters:
//!
//! ```
//! use hypoid_node::engine::{Engine, Input, Out};
//! use hypoid_node::node_params::NodeParams;
//!
//! let p = NodeParams::from_map(&hypoid_config::default_map())?;
//! let pair = hypoid_model::dynamics::GearPair::new(&p.model)?;
//! let sim = hypoid_model::simulator::Simulator::new(pair, p.sim_config())?; // 2000 rpm, 226 N·m
//! let mut engine = Engine::new(sim, p.sample_rate_hz, p.waveform_block, 0.0);
//! engine.apply(Input::Torque(113.0), &p.limits);
//! let topics = hypoid_node::resim::topics("/hypoid_dynamics", &p.sensor_names(), p.scalar_qos);
//! let mut counts = vec![0usize; topics.len()];
//! let mut last_force = 0.0;
//! let period = 1.0 / p.publish_rate_hz;
//! for k in 1..=20 {
//!     engine.tick(k as f64 * period, |out| {
//!         counts[out.topic()] += 1;
//!         if let Out::Mesh(m) = &out {
//!             last_force = m.force;
//!         }
//!     });
//! }
//! for (t, n) in topics.iter().zip(&counts).filter(|(_, &n)| n > 0) {
//!     println!("{n:>3} × {}", t.topic);
//! }
//! println!("mesh force at 20 ms: {last_force:.1} N");
//! assert_eq!(counts[0], 20); // mesh_force once a tick
//! assert_eq!(counts[4], 2); // waveform: 20 ms at 25.6 kHz in blocks of 256 samples (10 ms)
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

pub mod args;
pub mod batch;
pub mod commands;
pub mod engine;
pub mod frames;
pub mod graph;
pub mod node;
pub mod node_params;
pub mod recorder;
pub mod replay;
pub mod resim;
mod rosout;
pub mod stats;
pub mod watchdog;
pub mod wire;
