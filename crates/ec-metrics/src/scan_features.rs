//! The scan entry points: features, per-beam metrics and one beam's metrics.

use crate::config::{EcConfig, Neighbourhood};
use crate::error::EcError;
use crate::metrics::{BeamMetrics, check_per_beam, split_features};
use crate::scan::ScanView;
use crate::scan_kernel::{BlockSums, LANES, for_each_block};
use crate::step_angles::OffsetAngles;

/// Writes the 2n EC features of `scan` into `out`: `[v_0 .. v_{n-1}, h_0 .. h_{n-1}]`, where
/// direction d uses beam round(d B / n) mod B of the B beams.
///
/// `out` must hold exactly [`EcConfig::feature_len`] numbers. Only the n |N_i| beams of the
/// neighbourhoods are read; nothing is allocated. On error `out` is left untouched.
///
/// ```
/// use ec_metrics::{EcConfig, ScanView, features_from_scan};
///
/// let ranges = [4.0_f32; 512];
/// let scan = ScanView::full_turn(&ranges, 25.0);
/// let mut features = [0.0_f32; 72];
/// features_from_scan(&scan, &EcConfig::paper(), &mut features)?;
/// // A circular room: every window looks the same and all ranges are equal.
/// assert!((features[71] - 7.0_f32.log2()).abs() < 1e-6);
/// # Ok::<(), ec_metrics::EcError>(())
/// ```
pub fn features_from_scan(
    scan: &ScanView<'_>,
    config: &EcConfig,
    out: &mut [f32],
) -> Result<(), EcError> {
    let valid = scan.validate()?;
    let beams = scan.ranges.len();
    config.check_fits(beams, out.len())?;
    let (rates, entropies) = split_features(out);
    let half_width = config.neighbourhood().half_width();
    for_each_block(
        &valid,
        half_width,
        config.direction_beams(beams),
        |done, sums| {
            sums.write_variation_rates(&mut rates[done.clone()]);
            sums.write_entropies(&mut entropies[done]);
        },
    );
    Ok(())
}

/// Writes v_i and h_i of every beam of `scan` into `variation_rates` and `entropies`, which
/// must each hold one number per beam.
pub fn metrics_per_beam(
    scan: &ScanView<'_>,
    neighbourhood: Neighbourhood,
    variation_rates: &mut [f32],
    entropies: &mut [f32],
) -> Result<(), EcError> {
    let valid = scan.validate()?;
    let beams = scan.ranges.len();
    neighbourhood.check_fits(beams)?;
    check_per_beam("variation_rates", variation_rates.len(), beams)?;
    check_per_beam("entropies", entropies.len(), beams)?;
    for_each_block(
        &valid,
        neighbourhood.half_width(),
        0..beams,
        |done, sums| {
            sums.write_variation_rates(&mut variation_rates[done.clone()]);
            sums.write_entropies(&mut entropies[done]);
        },
    );
    Ok(())
}

/// Both metrics of beam `beam` of `scan`, with the vector of Eq. 1 in the scan's frame.
pub fn beam_metrics(
    scan: &ScanView<'_>,
    neighbourhood: Neighbourhood,
    beam: usize,
) -> Result<BeamMetrics, EcError> {
    let valid = scan.validate()?;
    let beams = scan.ranges.len();
    neighbourhood.check_fits(beams)?;
    if beam >= beams {
        return Err(EcError::IndexOutOfRange { index: beam, beams });
    }
    let half_width = neighbourhood.half_width();
    let angles = OffsetAngles::new(valid.angle_increment, half_width);
    let sums = BlockSums::accumulate(&valid, &angles, half_width, &[beam; LANES]);
    let [along, across] = sums.variation_vector(0).map(f64::from);
    let angle = f64::from(valid.angle_min) + beam as f64 * f64::from(valid.angle_increment);
    let (sin, cos) = libm::sincos(angle);
    let variation = [along * cos - across * sin, along * sin + across * cos]
        .map(|component| component.clamp(-f64::from(f32::MAX), f64::from(f32::MAX)) as f32);
    let (mut variation_rate, mut entropy) = ([0.0], [0.0]);
    sums.write_variation_rates(&mut variation_rate);
    sums.write_entropies(&mut entropy);
    Ok(BeamMetrics {
        variation,
        variation_rate: variation_rate[0],
        entropy: entropy[0],
        neighbours: sums.count(0),
    })
}
