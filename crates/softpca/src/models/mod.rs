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

use crate::train::report::TrainingReport;
use serde::{Deserialize, Serialize};
use softpca_basis::basis::{Basis, BasisArrays, BasisKind};
use std::io::Write;
use std::path::Path;

pub(crate) mod cache;
pub(crate) mod error;
mod format;
#[cfg(test)]
mod tests;

pub use cache::{
    CACHE_ENV, CacheKey, CacheLock, MODEL_EXTENSION, cache_dir, cached_model_path, checksum,
    latest_model_in, model_files_newest_first,
};
pub use error::ModelError;
use format::{
    Dtype, FileHeader, SectionDesc, check_meta_sizes, le_f32, le_f64, le_u32, pad8, push_f32,
    push_f64, push_u32,
};
pub use format::{FORMAT_VERSION, MAGIC};

/// What a model file's header says ([`ModelSet::summary`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ModelSummary {
    /// The grid both bases live on.
    pub grid: brdf_core::merl::Grid,
    /// What training found, including where the set came from
    /// ([`TrainingReport::origin`]).
    pub report: TrainingReport,
    /// Whether the file holds the perceptual models (networks, frontiers, hulls).
    pub has_perceptual: bool,
}

/// Bytes before the JSON header: magic, format version, reserved, header length.
const PREFIX_BYTES: usize = 24;

/// Checks the magic and version of a file's first bytes (`total` bytes in all) and returns the
/// JSON header's length.
fn parse_prefix(bytes: &[u8], total: u64, path: &Path) -> Result<u64, ModelError> {
    let p = || path.to_path_buf();
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        if bytes.len() < MAGIC.len() && MAGIC.starts_with(bytes) && !bytes.is_empty() {
            return Err(ModelError::Truncated {
                path: p(),
                expected: PREFIX_BYTES as u64,
                actual: total,
            });
        }
        return Err(ModelError::NotAModelFile { path: p() });
    }
    if bytes.len() < PREFIX_BYTES {
        return Err(ModelError::Truncated {
            path: p(),
            expected: PREFIX_BYTES as u64,
            actual: total,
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
    Ok(u64::from_le_bytes(hl))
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
    pub report: TrainingReport,
    /// Attribute networks, SVM frontiers, convex hulls and navigation models, when trained
    /// ([`softpca_perceptual::train::train_perceptual`]).
    #[serde(default)]
    pub perceptual: Option<softpca_perceptual::models::PerceptualModels>,
}

impl ModelSet {
    /// The two bases and the training materials' coordinates in both: what the perceptual stage
    /// is trained on ([`softpca_perceptual::train::train_perceptual`]).
    pub fn trained_bases(&self) -> softpca_perceptual::train::TrainedBases<'_> {
        softpca_perceptual::train::TrainedBases {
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
        let bytes = self.to_bytes().map_err(|source| ModelError::Serialize {
            path: path.to_path_buf(),
            source,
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
    pub fn to_bytes(&self) -> Result<Vec<u8>, serde_json::Error> {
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
            set: serde_json::to_value(self)?,
        };
        let json = serde_json::to_vec(&header)?;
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

    /// What the file's header says (grid, training report, whether it holds perceptual models),
    /// read without its arrays: a few hundred kilobytes of a ~120 MB MERL-grid file.
    pub fn summary(path: &Path) -> Result<ModelSummary, ModelError> {
        use std::io::Read;
        let io = |source| ModelError::Io {
            path: path.to_path_buf(),
            source,
        };
        let corrupt = |reason: String| ModelError::Corrupt {
            path: path.to_path_buf(),
            reason,
        };
        let mut file = std::fs::File::open(path).map_err(io)?;
        let total = file.metadata().map_err(io)?.len();
        let mut prefix = Vec::with_capacity(PREFIX_BYTES);
        (&mut file)
            .take(PREFIX_BYTES as u64)
            .read_to_end(&mut prefix)
            .map_err(io)?;
        let header_len = parse_prefix(&prefix, total, path)?;
        if (PREFIX_BYTES as u64).saturating_add(header_len) > total {
            return Err(ModelError::Truncated {
                path: path.to_path_buf(),
                expected: (PREFIX_BYTES as u64).saturating_add(header_len),
                actual: total,
            });
        }
        let mut json = vec![0u8; header_len as usize];
        file.read_exact(&mut json).map_err(io)?;
        let header: FileHeader =
            serde_json::from_slice(&json).map_err(|e| corrupt(format!("header: {e}")))?;
        let grid = header
            .bases
            .first()
            .map(|m| m.grid)
            .ok_or_else(|| corrupt("no bases".into()))?;
        let report = match header.set.get("report") {
            Some(v) => serde_json::from_value(v.clone())
                .map_err(|e| corrupt(format!("training report: {e}")))?,
            None => TrainingReport::default(),
        };
        let has_perceptual = header.set.get("perceptual").is_some_and(|v| !v.is_null());
        Ok(ModelSummary {
            grid,
            report,
            has_perceptual,
        })
    }

    /// Parse the file format (`path` only names the file in errors).
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<ModelSet, ModelError> {
        let p = || path.to_path_buf();
        let corrupt = |reason: String| ModelError::Corrupt { path: p(), reason };
        let fixed = PREFIX_BYTES;
        let header_len = parse_prefix(bytes, bytes.len() as u64, path)?;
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
