//! Choosing the burn device at run time, and the CPU thread count.

use std::fmt;
use std::str::FromStr;

use burn::tensor::Device;
use serde::{Deserialize, Serialize};

use crate::error::{Result, SacError};

/// A burn backend, picked by name (`"flex"`, `"ndarray"`, `"cuda"`, `"wgpu"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DeviceChoice {
    /// burn-flex: pure Rust, SIMD, multi-threaded through rayon (the default).
    #[default]
    Flex,
    /// burn-ndarray (cargo feature `ndarray`).
    Ndarray,
    /// The first CUDA GPU (cargo feature `cuda`).
    Cuda,
    /// The default wgpu adapter (cargo feature `wgpu`).
    Wgpu,
}

impl DeviceChoice {
    /// The name this choice parses from.
    pub fn name(self) -> &'static str {
        match self {
            Self::Flex => "flex",
            Self::Ndarray => "ndarray",
            Self::Cuda => "cuda",
            Self::Wgpu => "wgpu",
        }
    }

    /// The burn device (without autodiff), or an error when the backend is not compiled in.
    pub fn device(self) -> Result<Device> {
        let missing = |feature: &str| {
            Err(SacError::Device(format!(
                "backend `{feature}` is not compiled in: rebuild with `--features {feature}`"
            )))
        };
        match self {
            Self::Flex => Ok(Device::flex()),
            #[cfg(feature = "ndarray")]
            #[allow(deprecated)]
            // kept selectable for comparison with the default backend
            Self::Ndarray => Ok(Device::ndarray()),
            #[cfg(not(feature = "ndarray"))]
            Self::Ndarray => missing("ndarray"),
            #[cfg(feature = "cuda")]
            Self::Cuda => Ok(Device::cuda(0)),
            #[cfg(not(feature = "cuda"))]
            Self::Cuda => missing("cuda"),
            #[cfg(feature = "wgpu")]
            Self::Wgpu => Ok(Device::wgpu(Default::default())),
            #[cfg(not(feature = "wgpu"))]
            Self::Wgpu => missing("wgpu"),
        }
    }
}

impl fmt::Display for DeviceChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for DeviceChoice {
    type Err = SacError;

    fn from_str(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "flex" => Ok(Self::Flex),
            "ndarray" => Ok(Self::Ndarray),
            "cuda" => Ok(Self::Cuda),
            "wgpu" => Ok(Self::Wgpu),
            other => Err(SacError::Device(format!(
                "unknown device `{other}`: expected flex, ndarray, cuda or wgpu"
            ))),
        }
    }
}

/// Run `work` on a pool of `threads` CPU threads, the calling code itself on one of them.
///
/// The CPU backends hand their kernels to rayon. Inside the pool those calls run on the
/// pool's own threads, and with one thread they run inline, without the wake-up of a worker
/// that a call from outside a pool costs on every tensor operation.
pub fn with_cpu_threads<R: Send>(threads: usize, work: impl FnOnce() -> R + Send) -> Result<R> {
    if threads == 0 {
        return Err(SacError::input("threads must be at least 1"));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SacError::Device(format!("cannot start {threads} threads: {e}")))?;
    Ok(pool.install(work))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_names_and_rejects_others() {
        assert_eq!("flex".parse::<DeviceChoice>().unwrap(), DeviceChoice::Flex);
        assert_eq!(
            "NdArray".parse::<DeviceChoice>().unwrap(),
            DeviceChoice::Ndarray
        );
        let err = "tpu".parse::<DeviceChoice>().unwrap_err().to_string();
        assert!(err.contains("tpu") && err.contains("flex"), "{err}");
        assert!(DeviceChoice::Flex.device().is_ok());
        assert_eq!(with_cpu_threads(2, rayon::current_num_threads).unwrap(), 2);
        assert!(with_cpu_threads(0, || ()).is_err());
    }

    #[cfg(not(feature = "cuda"))]
    #[test]
    fn missing_backend_names_the_feature() {
        let err = DeviceChoice::Cuda.device().unwrap_err().to_string();
        assert!(err.contains("--features cuda"), "{err}");
    }
}
