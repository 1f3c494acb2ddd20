//! nav-sim: a fast 2-D simulator for learning robot navigation.
//!
//! What it is for: ROS occupancy maps, a 512-beam 2-D LiDAR, a unicycle robot and moving
//! pedestrians, stepped as a Gymnasium-like environment ([`env::NavEnv`], and
//! [`vec_env::VecEnv`] for many worlds in parallel), plus SVG pictures of maps and runs.
//! What it is not for: learning. It knows nothing about neural networks or replay buffers.

pub mod arrays;
pub mod collision;
pub mod config;
pub mod crowd;
pub mod crowd_behaviour;
pub mod env;
pub mod family;
pub mod footprint;
pub mod layouts;
pub mod lidar;
pub mod mapgen;
pub mod render;
pub mod replay;
pub mod reward;
pub mod robot;
pub mod ros_map;
pub mod scenario;
pub mod vec_env;
pub mod walls;
pub mod world;
