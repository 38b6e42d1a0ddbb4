//! The model set (both bases, and later the attribute networks, SVMs and hulls) and its file.
//!
//! # File format (version [`FORMAT_VERSION`])
//! ```text
//! magic  "SOFTPCA\0"                     8 bytes
//! format version                         u32 LE
//! reserved (0)                           u32 LE
//! header length H                        u64 LE
//! header                                 H bytes of UTF-8 JSON (see below)
//! padding to a multiple of 8
//! sections                               little-endian arrays, each padded to 8 bytes
//! checksum                               u64 LE, FNV-1a over 8-byte words of all bytes before it
//! ```
//! The JSON header holds the format version, both bases' metadata ([`softpca_basis::basis::BasisMeta`]: grid,
//! K, η, materials, sign alignment, most significant direction, specularity threshold, …), the table
//! of sections (name, type, length, offset) and the serde form of the rest of the [`ModelSet`].
//! Fields added to [`ModelSet`] later must carry `#[serde(default)]`, so older files still load.
//!
//! The loader rejects a file that is not a model file, of another version, truncated or corrupt
//! with a typed [`ModelError`] naming the file.
//!
//! # Cache
//! Trained sets live in a cache directory outside git: the `--cache`-style argument if given, else
//! `$SOFTPCA_CACHE`, else the user's cache dir (`directories`: e.g. `~/.cache/softpca`). File names
//! carry a hash of the training inputs ([`CacheKey`]), so re-running training with unchanged inputs
//! reuses the file. A [`CacheLock`] per entry makes concurrent processes train an entry once.

use brdf_core::Grid;
use serde::{Deserialize, Serialize};
use softpca_basis::basis::{Basis, BasisArrays, BasisKind, BasisMeta};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Version of the model file format. 2: hulls from the pure-Rust Quickhull (facet order and
/// content differ from version 1's Qhull facets).
pub const FORMAT_VERSION: u32 = 2;
/// First 8 bytes of every model file.
pub const MAGIC: &[u8; 8] = b"SOFTPCA\0";
/// Environment variable overriding the cache directory.
pub const CACHE_ENV: &str = "SOFTPCA_CACHE";
/// Extension of model files.
pub const MODEL_EXTENSION: &str = "spca";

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
    /// No cache directory could be determined.
    #[error("no cache directory: set {CACHE_ENV} or pass a directory")]
    NoCacheDir,
}

/// Both bases of the paper plus whatever the later stages add (attribute networks, SVMs, hulls:
/// add them as fields with `#[serde(default)]`; they are stored in the JSON header).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ModelSet {
    /// The full basis (all training materials). Stored in binary sections, not in the JSON.
    #[serde(skip)]
    pub full: Basis,
    /// The soft basis (diffuse materials only).
    #[serde(skip)]
    pub soft: Basis,
    /// What training found (specularities, soft members, agreement with Serrano, errors).
    #[serde(default)]
    pub report: crate::train::TrainingReport,
    /// Attribute networks, SVM frontiers, convex hulls and navigation models, when trained
    /// ([`softpca_perceptual::perceptual::train_perceptual`]).
    #[serde(default)]
    pub perceptual: Option<softpca_perceptual::perceptual::PerceptualModels>,
}

impl ModelSet {
    /// The two bases and the training materials' coordinates in both: what the perceptual stage
    /// is trained on ([`softpca_perceptual::perceptual::train_perceptual`]).
    pub fn trained_bases(&self) -> softpca_perceptual::perceptual::TrainedBases<'_> {
        softpca_perceptual::perceptual::TrainedBases {
            bases: softpca_basis::basis::PerBasis::new(&self.full, &self.soft),
            coords: softpca_basis::basis::PerBasis::new(
                &self.report.coords_full,
                &self.report.coords_soft,
            ),
            specularities: &self.report.specularities,
        }
    }

    /// The basis of a kind.
    pub fn basis(&self, kind: BasisKind) -> &Basis {
        match kind {
            BasisKind::Full => &self.full,
            BasisKind::Soft => &self.soft,
        }
    }

    /// Write atomically (temp file in the same directory, then rename).
    pub fn save(&self, path: &Path) -> Result<(), ModelError> {
        let io = |source| ModelError::Io {
            path: path.to_path_buf(),
            source,
        };
        let bytes = self.to_bytes().map_err(|reason| ModelError::Corrupt {
            path: path.to_path_buf(),
            reason,
        })?;
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        std::fs::create_dir_all(dir).map_err(io)?;
        let mut tmp = tempfile::NamedTempFile::new_in(dir).map_err(io)?;
        tmp.write_all(&bytes).map_err(io)?;
        tmp.flush().map_err(io)?;
        tmp.persist(path).map_err(|e| io(e.error))?;
        Ok(())
    }

    /// Read a model file.
    pub fn load(path: &Path) -> Result<ModelSet, ModelError> {
        let bytes = std::fs::read(path).map_err(|source| ModelError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(&bytes, path)
    }

    /// Serialize to the file format.
    pub fn to_bytes(&self) -> Result<Vec<u8>, String> {
        let mut sections: Vec<SectionDesc> = Vec::new();
        let mut data: Vec<u8> = Vec::new();
        for (tag, b) in [("full", &self.full), ("soft", &self.soft)] {
            let a = b.arrays();
            let runs: Vec<u32> = a.runs.iter().flat_map(|r| [r[0], r[1]]).collect();
            push_u32(&mut sections, &mut data, format!("{tag}.runs"), &runs);
            push_f32(&mut sections, &mut data, format!("{tag}.cos"), &a.cos);
            push_f32(&mut sections, &mut data, format!("{tag}.mean"), &a.mean);
            push_f32(&mut sections, &mut data, format!("{tag}.median"), &a.median);
            push_f32(&mut sections, &mut data, format!("{tag}.pcs"), &a.pcs);
            push_f64(
                &mut sections,
                &mut data,
                format!("{tag}.train_coords"),
                &a.train_coords,
            );
        }
        let header = FileHeader {
            format_version: FORMAT_VERSION,
            writer: format!("softpca {}", env!("CARGO_PKG_VERSION")),
            bases: vec![self.full.meta().clone(), self.soft.meta().clone()],
            sections,
            set: serde_json::to_value(self).map_err(|e| e.to_string())?,
        };
        let json = serde_json::to_vec(&header).map_err(|e| e.to_string())?;
        let mut out = Vec::with_capacity(32 + json.len() + data.len());
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&0u32.to_le_bytes());
        out.extend_from_slice(&(json.len() as u64).to_le_bytes());
        out.extend_from_slice(&json);
        pad8(&mut out);
        out.extend_from_slice(&data);
        let h = checksum(&out);
        out.extend_from_slice(&h.to_le_bytes());
        Ok(out)
    }

    /// Parse the file format (`path` only names the file in errors).
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<ModelSet, ModelError> {
        let p = || path.to_path_buf();
        let corrupt = |reason: String| ModelError::Corrupt { path: p(), reason };
        let fixed = 24usize;
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
            if bytes.len() < MAGIC.len() && MAGIC.starts_with(bytes) && !bytes.is_empty() {
                return Err(ModelError::Truncated {
                    path: p(),
                    expected: fixed as u64,
                    actual: bytes.len() as u64,
                });
            }
            return Err(ModelError::NotAModelFile { path: p() });
        }
        if bytes.len() < fixed {
            return Err(ModelError::Truncated {
                path: p(),
                expected: fixed as u64,
                actual: bytes.len() as u64,
            });
        }
        let version = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
        if version != FORMAT_VERSION {
            return Err(ModelError::WrongVersion {
                path: p(),
                found: version,
                expected: FORMAT_VERSION,
            });
        }
        let mut hl = [0u8; 8];
        hl.copy_from_slice(&bytes[16..24]);
        let header_len = u64::from_le_bytes(hl);
        let header_end = (fixed as u64)
            .checked_add(header_len)
            .ok_or_else(|| corrupt("header length overflows".into()))?;
        if header_end > bytes.len() as u64 {
            return Err(ModelError::Truncated {
                path: p(),
                expected: header_end,
                actual: bytes.len() as u64,
            });
        }
        let header_end = header_end as usize;
        let header: FileHeader = serde_json::from_slice(&bytes[fixed..header_end])
            .map_err(|e| corrupt(format!("header: {e}")))?;
        if header.format_version != FORMAT_VERSION {
            return Err(ModelError::WrongVersion {
                path: p(),
                found: header.format_version,
                expected: FORMAT_VERSION,
            });
        }
        let data_start = header_end.div_ceil(8) * 8;
        let mut data_len = 0u64;
        for s in &header.sections {
            let size = s
                .byte_len()
                .ok_or_else(|| corrupt(format!("section {} too large", s.name)))?;
            if s.offset != data_len {
                return Err(corrupt(format!(
                    "section {} at offset {}, expected {data_len}",
                    s.name, s.offset
                )));
            }
            data_len = data_len
                .checked_add(size.div_ceil(8) * 8)
                .ok_or_else(|| corrupt("sections overflow".into()))?;
        }
        let total = (data_start as u64)
            .checked_add(data_len)
            .and_then(|v| v.checked_add(8))
            .ok_or_else(|| corrupt("sections overflow".into()))?;
        if (bytes.len() as u64) < total {
            return Err(ModelError::Truncated {
                path: p(),
                expected: total,
                actual: bytes.len() as u64,
            });
        }
        if (bytes.len() as u64) > total {
            return Err(corrupt(format!(
                "{} trailing bytes",
                bytes.len() as u64 - total
            )));
        }
        let body = &bytes[..bytes.len() - 8];
        let mut tail = [0u8; 8];
        tail.copy_from_slice(&bytes[bytes.len() - 8..]);
        if checksum(body) != u64::from_le_bytes(tail) {
            return Err(corrupt("checksum mismatch".into()));
        }
        let data = &bytes[data_start..bytes.len() - 8];
        let find = |name: &str, dtype: Dtype| -> Result<&[u8], ModelError> {
            let s = header
                .sections
                .iter()
                .find(|s| s.name == name)
                .ok_or_else(|| corrupt(format!("missing section {name}")))?;
            if s.dtype != dtype {
                return Err(corrupt(format!("section {name} has type {:?}", s.dtype)));
            }
            let size = s.byte_len().unwrap_or(0) as usize;
            Ok(&data[s.offset as usize..s.offset as usize + size])
        };
        if header.bases.len() != 2 {
            return Err(corrupt(format!("{} bases, expected 2", header.bases.len())));
        }
        for (tag, meta) in ["full", "soft"].into_iter().zip(header.bases.iter()) {
            check_meta_sizes(tag, meta, &header.sections).map_err(corrupt)?;
        }
        let mut bases = Vec::new();
        for (tag, meta) in ["full", "soft"].into_iter().zip(header.bases.iter()) {
            let runs32 = le_u32(find(&format!("{tag}.runs"), Dtype::U32)?);
            if !runs32.len().is_multiple_of(2) {
                return Err(corrupt(format!("{tag}.runs has odd length")));
            }
            let arrays = BasisArrays {
                runs: runs32.chunks_exact(2).map(|c| [c[0], c[1]]).collect(),
                cos: le_f32(find(&format!("{tag}.cos"), Dtype::F32)?),
                mean: le_f32(find(&format!("{tag}.mean"), Dtype::F32)?),
                median: le_f32(find(&format!("{tag}.median"), Dtype::F32)?),
                pcs: le_f32(find(&format!("{tag}.pcs"), Dtype::F32)?),
                train_coords: le_f64(find(&format!("{tag}.train_coords"), Dtype::F64)?),
            };
            let basis = Basis::from_parts(meta.clone(), arrays)
                .map_err(|e| corrupt(format!("{tag} basis: {e}")))?;
            bases.push(basis);
        }
        let mut set: ModelSet =
            serde_json::from_value(header.set).map_err(|e| corrupt(format!("model set: {e}")))?;
        let mut it = bases.into_iter();
        if let (Some(full), Some(soft)) = (it.next(), it.next()) {
            set.full = full;
            set.soft = soft;
        }
        if set.full.kind() != BasisKind::Full || set.soft.kind() != BasisKind::Soft {
            return Err(corrupt("bases stored in the wrong order".into()));
        }
        Ok(set)
    }
}

/// The sizes a basis' metadata claims, checked against the grid limit and the section table
/// before anything is allocated from them: a header that lies about the grid (more cells than
/// [`brdf_core::io::MAX_CELLS`], or dims whose product overflows), the row count or the number of
/// components is refused here instead of sizing buffers later.
fn check_meta_sizes(tag: &str, meta: &BasisMeta, sections: &[SectionDesc]) -> Result<(), String> {
    let g = meta.grid;
    let cells = Grid::new(g.theta_h_res, g.theta_d_res, g.phi_d_res)
        .map(|g| g.cell_count() as u64)
        .filter(|c| *c <= brdf_core::io::MAX_CELLS)
        .ok_or_else(|| {
            format!(
                "{tag} basis: grid {}×{}×{} is empty or above the {} cells a table may have",
                g.theta_h_res,
                g.theta_d_res,
                g.phi_d_res,
                brdf_core::io::MAX_CELLS
            )
        })?;
    let rows = meta.row_count as u64;
    if rows > cells {
        return Err(format!(
            "{tag} basis: {rows} stored rows on a grid of {cells} cells"
        ));
    }
    let len = |name: &str| {
        sections
            .iter()
            .find(|s| s.name == format!("{tag}.{name}"))
            .map(|s| s.len)
    };
    let k = meta.components as u64;
    let want_pcs = k.checked_mul(rows);
    if want_pcs.is_none() || len("pcs").is_some_and(|l| Some(l) != want_pcs) {
        return Err(format!(
            "{tag} basis: {k} components × {rows} rows do not match the pcs section"
        ));
    }
    let want_coords = (meta.materials.len() as u64)
        .checked_mul(3)
        .and_then(|c| c.checked_mul(k));
    if want_coords.is_none() || len("train_coords").is_some_and(|l| Some(l) != want_coords) {
        return Err(format!(
            "{tag} basis: {} materials × {k} components do not match the train_coords section",
            meta.materials.len()
        ));
    }
    Ok(())
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
enum Dtype {
    U32,
    F32,
    F64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct SectionDesc {
    name: String,
    dtype: Dtype,
    len: u64,
    offset: u64,
}

impl SectionDesc {
    fn byte_len(&self) -> Option<u64> {
        let w = match self.dtype {
            Dtype::U32 | Dtype::F32 => 4,
            Dtype::F64 => 8,
        };
        self.len.checked_mul(w)
    }
}

#[derive(Serialize, Deserialize)]
struct FileHeader {
    format_version: u32,
    writer: String,
    bases: Vec<BasisMeta>,
    sections: Vec<SectionDesc>,
    set: serde_json::Value,
}

fn pad8(v: &mut Vec<u8>) {
    while !v.len().is_multiple_of(8) {
        v.push(0);
    }
}

fn push_u32(s: &mut Vec<SectionDesc>, d: &mut Vec<u8>, name: String, v: &[u32]) {
    s.push(SectionDesc {
        name,
        dtype: Dtype::U32,
        len: v.len() as u64,
        offset: d.len() as u64,
    });
    d.reserve(v.len() * 4 + 8);
    for x in v {
        d.extend_from_slice(&x.to_le_bytes());
    }
    pad8(d);
}

fn push_f32(s: &mut Vec<SectionDesc>, d: &mut Vec<u8>, name: String, v: &[f32]) {
    s.push(SectionDesc {
        name,
        dtype: Dtype::F32,
        len: v.len() as u64,
        offset: d.len() as u64,
    });
    d.reserve(v.len() * 4 + 8);
    for x in v {
        d.extend_from_slice(&x.to_le_bytes());
    }
    pad8(d);
}

fn push_f64(s: &mut Vec<SectionDesc>, d: &mut Vec<u8>, name: String, v: &[f64]) {
    s.push(SectionDesc {
        name,
        dtype: Dtype::F64,
        len: v.len() as u64,
        offset: d.len() as u64,
    });
    d.reserve(v.len() * 8 + 8);
    for x in v {
        d.extend_from_slice(&x.to_le_bytes());
    }
    pad8(d);
}

fn le_u32(b: &[u8]) -> Vec<u32> {
    b.chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

fn le_f32(b: &[u8]) -> Vec<f32> {
    b.chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

fn le_f64(b: &[u8]) -> Vec<f64> {
    b.chunks_exact(8)
        .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
        .collect()
}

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
        .ok_or(ModelError::NoCacheDir)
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
    let rd = std::fs::read_dir(dir).ok()?;
    rd.filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == MODEL_EXTENSION))
        .filter_map(|p| Some((std::fs::metadata(&p).ok()?.modified().ok()?, p)))
        .max_by_key(|(t, _)| *t)
        .map(|(_, p)| p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::train::{TrainParams, train_bases};
    use softpca_basis::testutil::synthetic_set;

    fn small_set() -> ModelSet {
        let tables = synthetic_set(18, Grid::COARSE, 17);
        let params = TrainParams {
            components: 6,
            specularity_threshold: 0.5,
            ..TrainParams::default()
        };
        train_bases(&tables, &params, &mut |_| {}).unwrap()
    }

    #[test]
    fn save_load_round_trip() {
        let set = small_set();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.spca");
        set.save(&path).unwrap();
        let back = ModelSet::load(&path).unwrap();
        assert_eq!(back.full.meta(), set.full.meta());
        assert_eq!(back.soft.meta(), set.soft.meta());
        assert_eq!(back.full.arrays(), set.full.arrays());
        assert_eq!(back.soft.arrays(), set.soft.arrays());
        assert_eq!(back.report, set.report);
        let tables = synthetic_set(2, Grid::COARSE, 3);
        for kind in [BasisKind::Full, BasisKind::Soft] {
            let a = set.basis(kind).project(&tables[1].1).unwrap();
            let b = back.basis(kind).project(&tables[1].1).unwrap();
            assert_eq!(a, b);
            assert_eq!(
                set.basis(kind).reconstruct(&a),
                back.basis(kind).reconstruct(&b)
            );
        }
    }

    #[test]
    fn bad_files_give_typed_errors() {
        let set = small_set();
        let bytes = set.to_bytes().unwrap();
        let p = Path::new("x.spca");
        // Truncated anywhere.
        for cut in [3, 20, 100, bytes.len() / 2, bytes.len() - 1] {
            let r = ModelSet::from_bytes(&bytes[..cut], p);
            assert!(
                matches!(r, Err(ModelError::Truncated { .. })),
                "cut {cut}: {r:?}"
            );
        }
        // One flipped bit in the arrays or the header.
        for pos in [30, bytes.len() / 2, bytes.len() - 20] {
            let mut b = bytes.clone();
            b[pos] ^= 0x10;
            let r = ModelSet::from_bytes(&b, p);
            assert!(
                matches!(r, Err(ModelError::Corrupt { .. })),
                "pos {pos}: {r:?}"
            );
        }
        // Another version.
        let mut b = bytes.clone();
        b[8..12].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
        assert!(matches!(
            ModelSet::from_bytes(&b, p),
            Err(ModelError::WrongVersion { found, .. }) if found == FORMAT_VERSION + 1
        ));
        // Not a model file at all; trailing garbage.
        assert!(matches!(
            ModelSet::from_bytes(b"hello world, not a model", p),
            Err(ModelError::NotAModelFile { .. })
        ));
        let mut b = bytes.clone();
        b.extend_from_slice(&[0; 8]);
        assert!(matches!(
            ModelSet::from_bytes(&b, p),
            Err(ModelError::Corrupt { .. })
        ));
        // Errors name the file.
        let e = ModelSet::from_bytes(&bytes[..50], Path::new("/some/where.spca")).unwrap_err();
        assert!(e.to_string().contains("/some/where.spca"), "{e}");
        // Missing file: I/O error.
        assert!(matches!(
            ModelSet::load(Path::new("/nonexistent/m.spca")),
            Err(ModelError::Io { .. })
        ));
    }

    /// Rebuild a model file with its JSON header changed by `f` (sections unchanged, checksum
    /// recomputed), as a file that lies about its sizes would look.
    fn with_header(bytes: &[u8], f: impl FnOnce(&mut serde_json::Value)) -> Vec<u8> {
        let hl = u64::from_le_bytes(bytes[16..24].try_into().unwrap()) as usize;
        let mut header: serde_json::Value = serde_json::from_slice(&bytes[24..24 + hl]).unwrap();
        f(&mut header);
        let data = &bytes[(24 + hl).div_ceil(8) * 8..bytes.len() - 8];
        let json = serde_json::to_vec(&header).unwrap();
        let mut out = bytes[..16].to_vec();
        out.extend_from_slice(&(json.len() as u64).to_le_bytes());
        out.extend_from_slice(&json);
        pad8(&mut out);
        out.extend_from_slice(data);
        let h = checksum(&out);
        out.extend_from_slice(&h.to_le_bytes());
        out
    }

    #[test]
    fn headers_that_lie_about_sizes_are_refused() {
        let set = small_set();
        let bytes = set.to_bytes().unwrap();
        let p = Path::new("lie.spca");
        // Unchanged, the rebuilt file loads (the helper itself is faithful).
        assert!(ModelSet::from_bytes(&with_header(&bytes, |_| {}), p).is_ok());
        type Lie = Box<dyn Fn(&mut serde_json::Value)>;
        let cases: Vec<(&str, Lie)> = vec![
            // A grid far above the table limit, with the same few runs inside it: loading it
            // would size per-cell maps by the grid.
            (
                "grid",
                Box::new(|h| h["bases"][0]["grid"]["theta_h_res"] = 100_000.into()),
            ),
            // Dims whose product overflows 64 bits.
            (
                "grid",
                Box::new(|h| {
                    for d in ["theta_h_res", "theta_d_res", "phi_d_res"] {
                        h["bases"][1]["grid"][d] = (1u64 << 40).into();
                    }
                }),
            ),
            (
                "grid",
                Box::new(|h| h["bases"][0]["grid"]["phi_d_res"] = 0.into()),
            ),
            // More rows than cells.
            (
                "rows",
                Box::new(|h| h["bases"][1]["row_count"] = (1u64 << 30).into()),
            ),
            // components × rows that wraps around to the real pcs length.
            (
                "components",
                Box::new(|h| {
                    let rows = h["bases"][0]["row_count"].as_u64().unwrap();
                    // k·rows ≡ real length (mod 2^64) only through overflow.
                    h["bases"][0]["components"] = (u64::MAX / rows + 7).into();
                }),
            ),
            (
                "train_coords",
                Box::new(|h| {
                    let m = h["bases"][0]["materials"].as_array().unwrap().clone();
                    let mut more = m.clone();
                    more.extend(m);
                    h["bases"][0]["materials"] = more.into();
                }),
            ),
        ];
        for (what, f) in cases {
            let b = with_header(&bytes, f);
            match ModelSet::from_bytes(&b, p) {
                Err(ModelError::Corrupt { reason, .. }) => {
                    assert!(reason.contains(what), "{what}: {reason}")
                }
                other => panic!("{what}: {other:?}"),
            }
        }
    }

    #[test]
    fn cache_dir_precedence() {
        let explicit = Path::new("/tmp/explicit-cache");
        assert_eq!(cache_dir(Some(explicit)).unwrap(), explicit);
        let k1 = CacheKey::of("a");
        assert_ne!(k1, CacheKey::of("b"));
        assert_eq!(k1, CacheKey::of("a"));
        assert!(k1.file_name().ends_with(".spca"));
    }
}
