//! `ec_features` on a batch of scans: one row of `2 n` features per scan.

use ec_metrics::{EcConfig, ScanView, features_from_scan};
use numpy::{PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::value_error;

/// The EC features of every row of `ranges` (`scans x beams`, C order), `scans x 2n`.
///
/// Errors name the parameter or the row: impossible settings, too few beams, a bad
/// `angle_increment` or `range_max`. Invalid ranges (NaN, infinite, <= 0, > `range_max`)
/// count as `range_max`, as in `ec-metrics`.
pub fn features_of_rows(
    ranges: &[f32],
    beams: usize,
    scan: (f32, f32, f32),
    config: &EcConfig,
) -> Result<Vec<f32>, String> {
    let (angle_min, angle_increment, range_max) = scan;
    if beams == 0 {
        return Err("ranges: a scan needs at least one beam".into());
    }
    let len = config.feature_len();
    let rows = ranges.len() / beams;
    let mut out = vec![0.0; rows * len];
    for (row, (scan, out)) in ranges
        .chunks_exact(beams)
        .zip(out.chunks_exact_mut(len))
        .enumerate()
    {
        let view = ScanView {
            ranges: scan,
            angle_min,
            angle_increment,
            range_max,
        };
        features_from_scan(&view, config, out).map_err(|e| {
            if rows == 1 {
                e.to_string()
            } else {
                format!("scan {row}: {e}")
            }
        })?;
    }
    Ok(out)
}

/// The settings of the paper's EC module, checked.
pub fn ec_config(directions: usize, neighbourhood: usize) -> Result<EcConfig, String> {
    EcConfig::new(directions, neighbourhood).map_err(|e| format!("directions / neighbourhood: {e}"))
}

/// `ec_features` on a 2-D float32 array (the Python wrapper handles 1-D input and dtypes).
#[pyfunction]
#[pyo3(signature = (ranges, angle_min, angle_increment, range_max, directions = 36, neighbourhood = 7))]
pub fn ec_features_batch<'py>(
    py: Python<'py>,
    ranges: PyReadonlyArray2<'py, f32>,
    angle_min: f32,
    angle_increment: f32,
    range_max: f32,
    directions: usize,
    neighbourhood: usize,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let config = ec_config(directions, neighbourhood).map_err(value_error)?;
    let [rows, beams] = [ranges.shape()[0], ranges.shape()[1]];
    let slice = ranges.as_slice().map_err(value_error)?;
    let out = py
        .detach(|| {
            features_of_rows(
                slice,
                beams,
                (angle_min, angle_increment, range_max),
                &config,
            )
        })
        .map_err(value_error)?;
    crate::array2(py, rows, config.feature_len(), out)
}
