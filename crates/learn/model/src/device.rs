//! Where Burn runs: the choice a command's `--device` makes.

use burn::tensor::Device;

use crate::error::ModelError;

/// A compute device by name (`--device`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum DeviceName {
    /// The CPU: Burn's flex backend and pia's own kernels.
    #[default]
    #[cfg_attr(feature = "clap", value(alias = "flex"))]
    Cpu,
    /// An NVIDIA GPU (a build with the `cuda` feature).
    Cuda,
}

impl DeviceName {
    /// The device.
    ///
    /// # Errors
    /// [`ModelError::Device`] for `cuda` in a build without the `cuda` feature.
    pub fn device(self) -> Result<Device, ModelError> {
        match self {
            DeviceName::Cpu => Ok(Device::flex()),
            #[cfg(feature = "cuda")]
            DeviceName::Cuda => Ok(Device::cuda(0)),
            #[cfg(not(feature = "cuda"))]
            DeviceName::Cuda => Err(ModelError::Device("cuda: this build supports cpu only (build with --features cuda)".into())),
        }
    }
}
