//! Environmental-complexity (EC) metrics of laser scans: the variation rate and the
//! entropy of environment structure of the EC-HRL navigation paper, and the feature vector
//! its high-level policy reads.
//!
//! What this crate is for: turning a 2-D laser scan (or a ring of a 3-D scan) into a few
//! numbers that say how cluttered each direction is, every control step, without
//! allocating. What it is not for: simulating the scan, filtering sensor noise, or
//! learning anything from the features; it knows nothing of robots, maps or policies.
//!
//! # Definitions
//!
//! A scan has ranges r_j at angles theta_j = `angle_min` + j `angle_increment` (the ROS
//! `LaserScan` convention: radians, counter-clockwise, x forward), and points
//! P_j = r_j (cos theta_j, sin theta_j).
//!
//! * **Invalid returns** (NaN, infinite, at most 0, above `range_max`) count as `range_max`.
//! * **Neighbourhood** N_i: beam i and k beams on each side, |N_i| = 2k + 1 (the paper
//!   uses 7, so k = 3). On a full 360 degree scan the indices wrap around. On a partial
//!   field of view the window is cut at the ends of the scan, and |N_i| is then the
//!   number of beams actually used. A scan is a full turn when its beams cover 360 degrees
//!   to within half a beam (see [`ScanView`]).
//! * **Variation rate** (Eq. 1): the vector
//!   `V_i = sum_{j in N_i, j != i} (P_i - P_j) / (|N_i| ||P_i||)` and its Euclidean norm
//!   `v_i = ||V_i||` (the paper writes the vector; its norm is the one number used).
//! * **Entropy** (Eq. 2-3): `p_j = r_j / sum_{k in N_i} r_k`,
//!   `h_i = - sum_{j in N_i} p_j log2 p_j`, so 0 <= h_i <= log2 |N_i|, with the maximum
//!   when all ranges of the window are equal.
//! * **Features** (the input of the paper's EC module): n directions evenly spread over
//!   the scan (the paper: n = 36, so 72 numbers). Direction d uses beam
//!   i = round(d B / n) mod B of a scan of B beams (halves round up), and the output is
//!   `[v_0 .. v_{n-1}, h_0 .. h_{n-1}]`.
//!
//! Both metrics are unchanged when every range is multiplied by the same c > 0.
//!
//! # Entry points
//!
//! * Scans: [`features_from_scan`] (the hot path), [`metrics_per_beam`] and
//!   [`beam_metrics`] (with the vector V_i), all on a [`ScanView`] of `f32` ranges.
//! * Point sequences in 2-D or 3-D (a ring of a 3-D LiDAR is a point sequence):
//!   [`features_from_points`] and [`point_metrics`], with a [`Topology`] saying whether
//!   the sequence closes on itself. Points carry no `range_max`, so a NaN or infinite
//!   coordinate is an error; a point at the origin has a defined answer
//!   (see [`point_metrics`]).
//! * Two consecutive scans: [`temporal_features`], the motion rate and the moving share
//!   of each direction once the robot's own [`EgoMotion`] is taken out (a temporal metric
//!   beside the paper's, see the crate's README), with settings in [`TemporalConfig`].
//!
//! Settings live in [`EcConfig`] ([`EcConfig::paper`]: 36 directions, neighbourhood 7,
//! Table I of the paper); impossible settings are an [`EcError`], never a panic.
//!
//! # Example
//!
//! ```
//! use ec_metrics::{EcConfig, ScanView, features_from_scan};
//!
//! // Once: the paper's settings and an output buffer.
//! let config = EcConfig::paper();
//! let mut features = [0.0_f32; 72];
//!
//! // Every step: a 512-beam scan of a 4 m circular room with a pillar 1 m ahead.
//! let mut ranges = [4.0_f32; 512];
//! ranges[0] = 1.0;
//! ranges[300] = f32::INFINITY; // no return: counts as range_max
//! let scan = ScanView::full_turn(&ranges, 25.0);
//! features_from_scan(&scan, &config, &mut features)?;
//!
//! let (variation, entropy) = features.split_at(36);
//! assert!(variation[0] > 10.0 * variation[1]); // the pillar stands out ahead...
//! assert!(entropy[0] < entropy[1]); // ...and lowers the entropy there
//! assert!((entropy[1] - 7.0_f32.log2()).abs() < 1e-6); // equal ranges: log2 |N_i|
//! # Ok::<(), ec_metrics::EcError>(())
//! ```
//!
//! # Numbers
//!
//! Outputs are always finite: results saturate at `f32::MAX`, ranges are used as
//! fractions of `range_max` kept at or above the smallest normal `f32`, and the entropy is
//! kept in [0, log2 |N_i|]. The scan path works in `f32` in each centre beam's own frame
//! (only sin(m delta) and 1 - cos(m delta) are needed, never the beams' angles) with a
//! vectorisable logarithm; it agrees with a direct `f64` evaluation of the equations to
//! 1e-5 relative or 1e-6 absolute (the golden tests check this). The point path sums
//! Eq. 1 as written, in `f64`.
//!
//! `#![no_std]`, no allocation, and no dependency but `libm`.
#![no_std]
mod config;
mod error;
mod fast_math;
mod metrics;
mod points;
mod scan;
mod scan_features;
mod scan_kernel;
mod step_angles;
mod temporal;
mod window;

pub use config::{EcConfig, Neighbourhood};
pub use error::EcError;
pub use metrics::{BeamMetrics, WindowMetrics};
pub use points::{features_from_points, point_metrics};
pub use scan::ScanView;
pub use scan_features::{beam_metrics, features_from_scan, metrics_per_beam};
pub use temporal::{EgoMotion, TemporalConfig, temporal_features};
pub use window::Topology;
