//! Saved network weights (`--save-weights`, `--load-weights`): both networks with the input
//! scaling they were learned under, as JSON (numbers in shortest round-trip form, so a
//! loaded network is bit for bit the saved one).

use crate::network::LayerWeights;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The format tag of a weights file.
pub const FORMAT: &str = "hil-nn-weights/1";

/// A weights file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Weights {
    /// Always [`FORMAT`].
    pub format: String,
    /// The scenario whose run learned them.
    pub scenario: String,
    /// Network 1.
    pub nn1: LayerWeights,
    /// Network 2.
    pub nn2: LayerWeights,
}

/// Why weights could not be read, written or used.
#[derive(Debug, thiserror::Error)]
pub enum WeightsError {
    /// The file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
    /// Not a weights file of this format.
    #[error("{}: not a {FORMAT} file: {detail}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What was wrong.
        detail: String,
    },
    /// The weights do not fit this controller's networks.
    #[error("{network}: {detail}")]
    Mismatch {
        /// `nn1` or `nn2`.
        network: &'static str,
        /// Shape or scaling, as saved against as configured.
        detail: String,
    },
}

/// Read a weights file.
pub fn read(path: &Path) -> Result<Weights, WeightsError> {
    let text = std::fs::read_to_string(path).map_err(|source| WeightsError::Io {
        path: path.to_owned(),
        source,
    })?;
    let w: Weights = serde_json::from_str(&text).map_err(|e| WeightsError::Format {
        path: path.to_owned(),
        detail: e.to_string(),
    })?;
    if w.format != FORMAT {
        return Err(WeightsError::Format {
            path: path.to_owned(),
            detail: format!("format {:?}", w.format),
        });
    }
    Ok(w)
}

/// Write a weights file.
pub fn write(path: &Path, w: &Weights) -> Result<(), WeightsError> {
    let io = |source| WeightsError::Io {
        path: path.to_owned(),
        source,
    };
    let text = serde_json::to_string(w).map_err(|e| io(std::io::Error::other(e)))?;
    std::fs::write(path, text + "\n").map_err(io)
}
