//! [`ModelError`]: why a model file could not be read or written.

use std::path::PathBuf;

/// Why a model file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// I/O failure.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// The file does not start with the model magic.
    #[error("{path}: not a softpca model file")]
    NotAModelFile {
        /// The file.
        path: PathBuf,
    },
    /// Another format version.
    #[error("{path}: model format version {found}, this build reads version {expected} (retrain)")]
    WrongVersion {
        /// The file.
        path: PathBuf,
        /// Version in the file.
        found: u32,
        /// Version this build reads.
        expected: u32,
    },
    /// The file ends early.
    #[error("{path}: truncated model file ({actual} bytes, at least {expected} needed)")]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Bytes needed.
        expected: u64,
        /// Bytes present.
        actual: u64,
    },
    /// Inconsistent contents.
    #[error("{path}: corrupt model file: {reason}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The set could not be serialised (a value JSON cannot hold).
    #[error("{path}: cannot serialise the model set: {source}")]
    Serialize {
        /// The file being written.
        path: PathBuf,
        /// The error.
        source: serde_json::Error,
    },
    /// No cache directory could be determined.
    #[error("no cache directory: set {env} or pass a directory")]
    NoCacheDir {
        /// The environment variable that names one (`SOFTPCA_CACHE`).
        env: &'static str,
    },
}
