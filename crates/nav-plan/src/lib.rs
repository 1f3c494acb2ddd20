//! nav-plan: what a mobile robot needs to find its way, in a simulator or on a real robot.
//!
//! What it is for: the occupancy grid of a map ([`grid`]), an A* planner on a coarse grid of
//! it ([`planner`]), a follower that steers along a planned route ([`route`]), and, for a
//! robot without a map, a memory of its own laser scans with routes planned on it
//! ([`explored`]) and a learned guess of which of its unseen cells are false shortcuts
//! ([`unseen_prior`]), the scans laid out as ROS `sensor_msgs/LaserScan` ([`scan`]). What it
//! is not for: simulation (sensors, robots, pedestrians live in `nav-sim`) or learning.

pub mod explored;
pub mod grid;
pub mod planner;
pub mod route;
pub mod scan;
pub mod unseen_prior;
