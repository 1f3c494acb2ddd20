//! Python bindings of the project, the native part of the `ec_hrl_nav` Python package.
//!
//! What it is for: the EC features on numpy arrays ([`features`]), the simulator's single and
//! vectorised environments with batched numpy arrays in and out ([`env`], [`vector`]), and the
//! shipped policies with their model cards, including a real sensor's scan resampled to a
//! policy's layout ([`policy`], [`resample`]). Everything heavy runs with the GIL released.
//! What it is not for: Gymnasium semantics (spaces, autoreset bookkeeping, `info` dicts) and
//! the numpy forward pass; those live in the pure-Python part under `python/`.

use pyo3::prelude::*;

pub mod env;
pub mod features;
pub mod frame;
pub mod policy;
pub mod resample;
pub mod source;
pub mod vector;

/// The extension module `ec_hrl_nav._native`.
#[pymodule]
#[pyo3(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(features::ec_features_batch, m)?)?;
    m.add_function(wrap_pyfunction!(vector::episode_seed, m)?)?;
    m.add_function(wrap_pyfunction!(source::default_config_json, m)?)?;
    m.add_class::<env::NativeEnv>()?;
    m.add_class::<vector::NativeVecEnv>()?;
    m.add_class::<policy::NativePolicy>()?;
    m.add_class::<policy::NativeNavigator>()?;
    Ok(())
}

/// A `rows x cols` numpy array holding `values` (row-major).
pub(crate) fn array2<T: numpy::Element>(
    py: Python<'_>,
    rows: usize,
    cols: usize,
    values: Vec<T>,
) -> PyResult<Bound<'_, numpy::PyArray2<T>>> {
    let array =
        numpy::ndarray::Array2::from_shape_vec((rows, cols), values).map_err(value_error)?;
    Ok(numpy::PyArray2::from_owned_array(py, array))
}

/// A `ValueError` carrying `problem`'s message.
pub(crate) fn value_error(problem: impl std::fmt::Display) -> PyErr {
    pyo3::exceptions::PyValueError::new_err(problem.to_string())
}
