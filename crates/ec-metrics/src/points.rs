//! The point-set entry points: 2-D or 3-D point sequences, such as one ring of a 3-D LiDAR.
//!
//! Here the points are given, so Eq. 1 is summed as written, in `f64`, and ||P_j|| is the
//! Euclidean norm of each point. Speed matters less than for scans: no vectorised kernel.

use crate::config::{EcConfig, Neighbourhood};
use crate::error::EcError;
use crate::metrics::{WindowMetrics, split_features};
use crate::window::{Topology, Window};

/// Writes the 2n EC features of a point sequence into `out`: `[v_0 .. v_{n-1}, h_0 .. h_{n-1}]`,
/// where direction d uses point round(d B / n) mod B of the B points.
///
/// The points must be ordered as the beams that measured them (for example by azimuth
/// within one ring of a 3-D scan); `topology` says whether the sequence closes on itself.
/// See [`point_metrics`] for points at the origin. A NaN or infinite coordinate in a
/// neighbourhood is an error; `out` may then be partly written.
///
/// ```
/// use ec_metrics::{EcConfig, Topology, features_from_points};
///
/// // One ring of a 3-D scan: 64 points on a circle of radius 3 m, 0.5 m above the sensor.
/// let ring: Vec<[f32; 3]> = (0..64)
///     .map(|j| {
///         let angle = j as f32 * core::f32::consts::TAU / 64.0;
///         [3.0 * angle.cos(), 3.0 * angle.sin(), 0.5]
///     })
///     .collect();
/// let config = EcConfig::new(8, 7)?;
/// let mut features = [0.0_f32; 16];
/// features_from_points(&ring, Topology::Closed, &config, &mut features)?;
/// assert!(features.iter().all(|value| value.is_finite()));
/// # Ok::<(), ec_metrics::EcError>(())
/// ```
pub fn features_from_points<const D: usize>(
    points: &[[f32; D]],
    topology: Topology,
    config: &EcConfig,
    out: &mut [f32],
) -> Result<(), EcError> {
    config.check_fits(points.len(), out.len())?;
    let window = Window::new(points.len(), topology);
    let half_width = config.neighbourhood().half_width();
    let (rates, entropies) = split_features(out);
    let beams = config.direction_beams(points.len());
    for ((rate, entropy), index) in rates.iter_mut().zip(entropies.iter_mut()).zip(beams) {
        let metrics = window_metrics(points, window, half_width, index)?;
        *rate = metrics.variation_rate;
        *entropy = metrics.entropy;
    }
    Ok(())
}

/// Both metrics of point `index` of a point sequence, with the vector of Eq. 1 in the
/// points' frame.
///
/// Points at the origin (||P|| = 0) have a defined, finite answer: a centre point at the
/// origin has no direction, so its variation vector and rate are 0; a neighbour at the
/// origin has p_j = 0 and adds nothing to the entropy (0 log 0 = 0); a neighbourhood
/// entirely at the origin has entropy 0. Results saturate at `f32::MAX`.
pub fn point_metrics<const D: usize>(
    points: &[[f32; D]],
    topology: Topology,
    neighbourhood: Neighbourhood,
    index: usize,
) -> Result<WindowMetrics<D>, EcError> {
    neighbourhood.check_fits(points.len())?;
    if index >= points.len() {
        return Err(EcError::IndexOutOfRange {
            index,
            beams: points.len(),
        });
    }
    let window = Window::new(points.len(), topology);
    window_metrics(points, window, neighbourhood.half_width(), index)
}

/// Point `index` in `f64`, or an error naming it when a coordinate is not finite.
fn finite_point<const D: usize>(points: &[[f32; D]], index: usize) -> Result<[f64; D], EcError> {
    let point = points[index];
    if point.iter().all(|coordinate| coordinate.is_finite()) {
        Ok(point.map(f64::from))
    } else {
        Err(EcError::NonFinitePoint { index })
    }
}

/// Euclidean norm of a point.
fn norm<const D: usize>(point: &[f64; D]) -> f64 {
    libm::sqrt(point.iter().map(|coordinate| coordinate * coordinate).sum())
}

/// A finite `f64` as the nearest `f32` within `+-f32::MAX`.
fn saturate(value: f64) -> f32 {
    value.clamp(-f64::from(f32::MAX), f64::from(f32::MAX)) as f32
}

/// Eq. 1 to 3 for the neighbourhood of k = `half_width` points around `index`.
fn window_metrics<const D: usize>(
    points: &[[f32; D]],
    window: Window,
    half_width: usize,
    index: usize,
) -> Result<WindowMetrics<D>, EcError> {
    let centre = finite_point(points, index)?;
    let centre_norm = norm(&centre);
    let mut difference = [0.0_f64; D];
    let mut count = 1_usize;
    let mut sum = centre_norm;
    let mut sum_norm_log2 = norm_log2(centre_norm);
    for neighbour in window.neighbours(index, half_width) {
        let point = finite_point(points, neighbour)?;
        for (total, (c, p)) in difference.iter_mut().zip(centre.iter().zip(point.iter())) {
            *total += c - p;
        }
        let point_norm = norm(&point);
        count += 1;
        sum += point_norm;
        sum_norm_log2 += norm_log2(point_norm);
    }
    let scale = count as f64 * centre_norm;
    let (variation, variation_rate) = if centre_norm > 0.0 {
        (
            difference.map(|component| saturate(component / scale)),
            saturate(norm(&difference) / scale),
        )
    } else {
        ([0.0; D], 0.0)
    };
    // h = -sum p_j log2 p_j with p_j = r_j / S equals log2 S - (sum r_j log2 r_j) / S.
    let entropy = if sum > 0.0 {
        let h = libm::log2(sum) - sum_norm_log2 / sum;
        h.clamp(0.0, libm::log2(count as f64)) as f32
    } else {
        0.0
    };
    Ok(WindowMetrics {
        variation,
        variation_rate,
        entropy,
        neighbours: count,
    })
}

/// r log2 r, with 0 log2 0 = 0.
fn norm_log2(r: f64) -> f64 {
    if r > 0.0 { r * libm::log2(r) } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_at_the_origin_have_finite_metrics() {
        let points = [[0.0_f32, 0.0]; 7];
        let metrics = point_metrics(&points, Topology::Closed, Neighbourhood::PAPER, 3).unwrap();
        assert_eq!(metrics.variation, [0.0, 0.0]);
        assert_eq!(metrics.variation_rate, 0.0);
        assert_eq!(metrics.entropy, 0.0);

        // One neighbour at the origin: it adds no entropy, the others share it evenly.
        let points = [[1.0_f32, 0.0], [0.0, 0.0], [1.0, 0.0]];
        let one = Neighbourhood::new(3).unwrap();
        let metrics = point_metrics(&points, Topology::Closed, one, 0).unwrap();
        assert!((metrics.entropy - 1.0).abs() < 1e-7);
        // Sum of (P_0 - P_j) = (1, 0) - (0, 0) + (1, 0) - (1, 0) = (1, 0); |N| = 3, ||P_0|| = 1.
        assert!((metrics.variation[0] - 1.0 / 3.0).abs() < 1e-7);
        assert_eq!(metrics.variation[1], 0.0);
    }

    #[test]
    fn non_finite_points_are_errors() {
        let mut points = [[1.0_f32, 2.0, 3.0]; 9];
        points[5][2] = f32::NAN;
        let error = point_metrics(&points, Topology::Open, Neighbourhood::PAPER, 3).unwrap_err();
        assert_eq!(error, EcError::NonFinitePoint { index: 5 });
        // Point 5 lies outside the neighbourhood of point 0 in an open sequence.
        assert!(point_metrics(&points, Topology::Open, Neighbourhood::PAPER, 0).is_ok());
    }

    #[test]
    fn huge_coordinates_saturate() {
        let points = [[f32::MAX, f32::MAX], [1e-30, 0.0], [-f32::MAX, f32::MAX]];
        let one = Neighbourhood::new(3).unwrap();
        let metrics = point_metrics(&points, Topology::Closed, one, 1).unwrap();
        assert_eq!(metrics.variation_rate, f32::MAX);
        assert!(metrics.variation.iter().all(|c| c.is_finite()));
        assert!(metrics.entropy.is_finite());
    }
}
