//! pia's training windows, built from the run logs `pia-recordings` reads, in the layout
//! of the authors' public human-force dataset (10 Hz; 20 past frames of a 100 × 100 local
//! occupancy grid, human force, SFM force, velocity and distance to the goal; targets the
//! next 10 frames' human force and velocity):
//!
//! - [`WindowConfig`] (serde, every key optional; [`GapPolicy`], split
//!   fractions and seed, topics, eq. 10's sensor parameters, the laser mount).
//! - [`WindowSet::build_from_runs`] reads runs onto a `dt_s` grid from the
//!   first odometry message: per grid time the scan as an occupancy grid in
//!   the base frame, the human force by eq. 10
//!   ([`eq10_human_force_at_c`](pia_forcemodel::eq10_human_force_at_c)),
//!   the environment force rotated into the base frame, odometry's twist,
//!   and the goal's distance and bearing. Gaps (a dropped scan) are dropped
//!   or repaired and counted; [`Splits`] are by volunteer, never by window;
//!   [`Normalisation`] comes from the training split alone.
//! - Frames are stored once (maps bit-packed, 1298 bytes a frame) and shared
//!   by the windows that overlap them: about 1.45 kB per window, 210 MB for
//!   the paper's 246 runs of 60 s. [`WindowSet::fill_batch`] makes the f32
//!   tensors a trainer needs; [`WindowSet::raw_past_force`] and friends
//!   serve baselines without maps.
//! - [`WindowSet::save`] / [`WindowSet::load`]: a folder with
//!   `manifest.json` ([`WindowManifest`]) and `windows.bin` (versioned by
//!   [`LAYOUT_VERSION`], magic, lengths and CRC checked).
//! - [`import_h5`] reads a file of the public dataset (pure-Rust HDF5).
//! - [`build_dir`] and [`import_h5_to_dir`] are the CLI's steps; both
//!   return a [`WindowReport`]. Every failure is a [`WindowError`].

mod frames;
mod h5;
mod pipeline;
mod recompute;
mod sheet;
mod split;
mod store;
mod window_error;
mod window_set;

pub use h5::import_h5;
pub use pia_window::{ConfigError, OdomSample, frame_scalars, rasterise, unpack_grid};
pub use pia_window::{
    GapPolicy, N_PUBLIC_SCALARS, N_SCALARS, SCALAR_FEATURES, Split, TargetFrame, WINDOW_INDEX_BYTES, WindowConfig,
};
pub use pia_window::{InputGroup, InputNormalisation, MIN_STD, Normalisation, input_width};
pub use pipeline::{WindowReport, build_dir, build_from_sheet, build_from_sheet_with_maps, import_h5_to_dir};
pub use sheet::{Sheet, SheetRow};
pub use split::Splits;
pub use store::{
    BINARY_FILE, DATASET_MANIFEST_FILE, INPUTS_FILE, LAYOUT_VERSION, MANIFEST_FILE, MAP_INDEX_DOC, MemoryUse, WindowManifest,
    read_manifest,
};
pub use window_error::WindowError;
pub use window_set::{Batch, Counts, RunSummary, Window, WindowSet};
