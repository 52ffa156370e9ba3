//! A model bundle: the artifact `pia train` writes and the window config its
//! frames must be built with, loaded in one place for every server.

use std::path::{Path, PathBuf};

use burn::tensor::Device;
use pia_model::{Artifact, ModelError};
use pia_window::{DATASET_MANIFEST_FILE, WindowConfig};
use thiserror::Error;

/// Why a bundle could not be loaded.
#[derive(Debug, Error)]
pub enum BundleError {
    /// No such folder.
    #[error("{}: no such model folder (train one with `pia train`)", .0.display())]
    Missing(PathBuf),
    /// The artifact (weights, config, metadata, linear base) is unusable.
    #[error("loading the model in {}", path.display())]
    Artifact {
        /// The folder.
        path: PathBuf,
        /// What the model crate said.
        #[source]
        source: ModelError,
    },
    /// The dataset manifest beside the model could not be read.
    #[error("the dataset manifest")]
    ManifestIo(#[source] pia_files::FileError),
    /// The dataset manifest is not JSON, or its `config` is not a window config.
    #[error("{}: {what}", path.display())]
    ManifestJson {
        /// The manifest.
        path: PathBuf,
        /// Which part.
        what: &'static str,
        /// What the parser said.
        #[source]
        source: serde_json::Error,
    },
    /// The manifest lacks its `config`, or its window layout is another version.
    #[error("{}: {reason}", path.display())]
    Manifest {
        /// The manifest.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

/// A trained model and the window config of the data it was trained on.
#[derive(Debug)]
pub struct Bundle {
    /// The model.
    pub artifact: Artifact,
    /// How its frames are built (the training windows' config).
    pub window: WindowConfig,
    /// The manifest the config came from; `None` when the folder has none and the
    /// default config is used (an artifact made by hand or by a test): say so.
    pub manifest: Option<PathBuf>,
}

impl Bundle {
    /// Loads the artifact in `dir` (for the window contract's layout) on `device`, and
    /// the `config` of its `dataset_manifest.json` (which `pia train` writes beside it).
    /// A manifest that names another window layout is refused by its version; a folder
    /// without one gets the default config with the targets in their own frames (what a
    /// config that does not say means in an artifact, [`pia_window::from_stored`]) and
    /// [`Bundle::manifest`] `None`.
    ///
    /// # Errors
    /// [`BundleError`] naming the file and what is wrong with it.
    pub fn load(dir: &Path, device: &Device) -> Result<Bundle, BundleError> {
        if !dir.is_dir() {
            return Err(BundleError::Missing(dir.to_owned()));
        }
        let artifact = Artifact::load(dir, pia_window::LAYOUT_VERSION, device)
            .map_err(|source| BundleError::Artifact { path: dir.to_owned(), source })?;
        let path = dir.join(DATASET_MANIFEST_FILE);
        let Some(text) = pia_files::read_text_if_exists(&path, pia_files::Kind::Document).map_err(BundleError::ManifestIo)?
        else {
            let window = WindowConfig { target_frame: pia_window::TargetFrame::Own, ..WindowConfig::default() };
            return Ok(Bundle { artifact, window, manifest: None });
        };
        let value: serde_json::Value = serde_json::from_str(&text).map_err(|source| BundleError::ManifestJson {
            path: path.clone(),
            what: "not JSON",
            source,
        })?;
        if let Some(found) = value.get("layout_version")
            && found.as_u64() != Some(u64::from(pia_window::LAYOUT_VERSION))
        {
            return Err(BundleError::Manifest {
                path,
                reason: format!("window layout {found}; this build reads layout {}", pia_window::LAYOUT_VERSION),
            });
        }
        let config =
            value.get("config").ok_or_else(|| BundleError::Manifest { path: path.clone(), reason: "no `config`".into() })?;
        let window = pia_window::from_stored(config.clone()).map_err(|source| BundleError::ManifestJson {
            path: path.clone(),
            what: "its `config`",
            source,
        })?;
        Ok(Bundle { artifact, window, manifest: Some(path) })
    }
}
