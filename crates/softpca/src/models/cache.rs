//! The model cache: the checksum and [`CacheKey`] that name a trained set, the cache directory,
//! the path of a set in it, the per-entry lock that keeps two trainings of one key apart, and the
//! newest model file of a folder.

use super::error::ModelError;
use super::format::FORMAT_VERSION;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Environment variable overriding the cache directory.
pub const CACHE_ENV: &str = "SOFTPCA_CACHE";
/// Extension of model files.
pub const MODEL_EXTENSION: &str = "spca";

/// FNV-1a over little-endian 8-byte words (the last partial word zero-padded), then the length.
pub fn checksum(bytes: &[u8]) -> u64 {
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let (words, rest) = bytes.as_chunks::<8>();
    for w in words {
        h = (h ^ u64::from_le_bytes(*w)).wrapping_mul(PRIME);
    }
    if !rest.is_empty() {
        let mut last = [0u8; 8];
        last[..rest.len()].copy_from_slice(rest);
        h = (h ^ u64::from_le_bytes(last)).wrapping_mul(PRIME);
    }
    (h ^ bytes.len() as u64).wrapping_mul(PRIME)
}

/// A hash of everything a trained set depends on (source fingerprint, parameters, format).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct CacheKey(pub u64);

impl CacheKey {
    /// Hash of a description of the inputs (any stable text, e.g. canonical JSON).
    pub fn of(description: &str) -> CacheKey {
        let mut s = format!("softpca-models-v{FORMAT_VERSION}\n");
        s.push_str(description);
        CacheKey(checksum(s.as_bytes()))
    }

    /// Model file name for this key.
    pub fn file_name(&self) -> String {
        format!("models-{:016x}.{MODEL_EXTENSION}", self.0)
    }
}

/// The cache directory: `explicit` if given, else `$SOFTPCA_CACHE`, else the user's cache dir.
pub fn cache_dir(explicit: Option<&Path>) -> Result<PathBuf, ModelError> {
    if let Some(p) = explicit {
        return Ok(p.to_path_buf());
    }
    if let Some(v) = std::env::var_os(CACHE_ENV).filter(|v| !v.is_empty()) {
        return Ok(PathBuf::from(v));
    }
    directories::ProjectDirs::from("", "", "softpca")
        .map(|d| d.cache_dir().to_path_buf())
        .ok_or(ModelError::NoCacheDir { env: CACHE_ENV })
}

/// Path of the model file for `key` in the cache directory.
pub fn cached_model_path(
    explicit_dir: Option<&Path>,
    key: CacheKey,
) -> Result<PathBuf, ModelError> {
    Ok(cache_dir(explicit_dir)?.join(key.file_name()))
}

/// An exclusive advisory lock on one cache entry: the file `<model file>.lock` beside it, locked
/// with the operating system's file lock ([`std::fs::File::lock`]) and released on drop (also when
/// the process dies). Held while an entry is checked, trained and written, so that two processes
/// asking for the same model set at once train it once: the second waits, then loads the first's
/// file. Readers never see a partial file either way (model files are written to a temporary file
/// and renamed, and checked against their checksum on load). The lock file stays (removing it
/// would let a third process lock a different inode).
#[derive(Debug)]
pub struct CacheLock {
    file: Option<std::fs::File>,
    waited: bool,
}

impl CacheLock {
    /// Lock the entry of `model_path`, waiting for another holder to finish. Where no lock can be
    /// taken (read-only folder, a file system without locks) this logs why and goes on unlocked:
    /// the atomic write and the checksum still keep readers safe.
    pub fn acquire(model_path: &Path) -> CacheLock {
        let mut name = model_path.as_os_str().to_os_string();
        name.push(".lock");
        let lock_path = PathBuf::from(name);
        if let Some(dir) = lock_path.parent().filter(|d| !d.as_os_str().is_empty()) {
            let _ = std::fs::create_dir_all(dir);
        }
        let file = match std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
        {
            Ok(f) => f,
            Err(e) => {
                tracing::warn!(
                    "cannot create {}: {e}; going on unlocked",
                    lock_path.display()
                );
                return CacheLock {
                    file: None,
                    waited: false,
                };
            }
        };
        match file.try_lock() {
            Ok(()) => CacheLock {
                file: Some(file),
                waited: false,
            },
            Err(std::fs::TryLockError::WouldBlock) => {
                tracing::info!(
                    "another process holds {}: waiting for it to finish the same models",
                    lock_path.display()
                );
                match file.lock() {
                    Ok(()) => CacheLock {
                        file: Some(file),
                        waited: true,
                    },
                    Err(e) => {
                        tracing::warn!(
                            "cannot lock {}: {e}; going on unlocked",
                            lock_path.display()
                        );
                        CacheLock {
                            file: None,
                            waited: true,
                        }
                    }
                }
            }
            Err(std::fs::TryLockError::Error(e)) => {
                tracing::warn!(
                    "cannot lock {}: {e}; going on unlocked",
                    lock_path.display()
                );
                CacheLock {
                    file: None,
                    waited: false,
                }
            }
        }
    }

    /// Whether the lock is held (false when locking was impossible).
    pub fn is_locked(&self) -> bool {
        self.file.is_some()
    }

    /// Whether another process held the entry when this one asked.
    pub fn waited(&self) -> bool {
        self.waited
    }
}

/// The most recently written model file in a directory (for tools that just want "the models").
pub fn latest_model_in(dir: &Path) -> Option<PathBuf> {
    model_files_newest_first(dir).into_iter().next()
}

/// The model files of a directory, the most recently written first (an unreadable directory has
/// none).
pub fn model_files_newest_first(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<(std::time::SystemTime, PathBuf)> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == MODEL_EXTENSION))
                .filter_map(|p| Some((std::fs::metadata(&p).ok()?.modified().ok()?, p)))
                .collect()
        })
        .unwrap_or_default();
    files.sort_by(|a, b| b.cmp(a));
    files.into_iter().map(|(_, p)| p).collect()
}
