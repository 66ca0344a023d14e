//! The physics library: the hypoid geared rotor model of Cheng & Lim (2003), its solver
//! and its linear analyses. It knows nothing of ROS, files or the command line.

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
