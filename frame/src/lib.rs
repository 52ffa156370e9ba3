//! The frame: what one time step of the 10 Hz grid is, below the recordings.
//!
//! The window contract ([`pia_window`]) says what a window holds; this crate says how
//! a frame is made from messages — the window config ([`WindowConfig`], its gap
//! policy and splits), the frame's scalars ([`frame_scalars`]) and its bit-packed
//! occupancy map ([`rasterise`], [`unpack_grid`]). The recordings crate builds its
//! windows with it and the predictor service its live frames, so serving needs no
//! recording format (no SQLite, zstd, HDF5, CSV or YAML).

#![warn(missing_docs)]

mod config;
mod grid;

pub use config::{GapPolicy, N_PUBLIC_SCALARS, N_SCALARS, SCALAR_FEATURES, Split, WINDOW_INDEX_BYTES, WindowConfig};
pub use grid::{OdomSample, frame_scalars, rasterise, unpack_grid};

/// File name of the copy of a window set's manifest that training writes beside the
/// model (so a server builds frames the way the training windows were built).
pub const DATASET_MANIFEST_FILE: &str = "dataset_manifest.json";

/// A [`WindowConfig`] that does not hold.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// A value is out of range.
    #[error("window config: {field}: {reason}")]
    Invalid {
        /// The field.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Force-model parameters of the config that the force model refuses.
    #[error("window config: {field}: {source}")]
    Params {
        /// The config's field.
        field: &'static str,
        /// What the force model said.
        #[source]
        source: pia_forcemodel::ParamsError,
    },
}
