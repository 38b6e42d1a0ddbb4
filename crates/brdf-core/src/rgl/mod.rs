//! The RGL measured-material format (Dupuy & Jakob 2018, "An Adaptive Parameterization for
//! Efficient Material Acquisition and Rendering"): what Mitsuba 3's `measured` BSDF and pbrt-v4's
//! `measured` material read, and the format of the RGL material database.
//!
//! A file (a `tensor_file` container, `.bsdf`) stores a BRDF in a parameterisation warped by the
//! material's own visible-normal distribution. For an incidence `ωi` (θi, φi) and a half vector
//! `m` (θm, φm), with `u(θ) = √(2θ/π)` and `u(φ) = (φ + π)/2π` (`φm − φi` for isotropic files):
//!
//! | field | dtype, shape | content |
//! |---|---|---|
//! | `theta_i`, `phi_i` | f32 `[nθ]`, `[nφ]` | incidence nodes (radians); `nφ ≤ 2` means isotropic |
//! | `ndf` | f32 `[ny, nx]` | `D(m)` on the `(u(θm), u(φm))` grid |
//! | `sigma` | f32 `[ny, nx]` | projected area `σ(ωi) = ∫ D(m) max(0, ωi·m) dm` on `(u(θi), u(φi))` |
//! | `vndf` | f32 `[nφ, nθ, ny, nx]` | per incidence, the visible NDF on the `u(m)` grid (a 2-D distribution) |
//! | `luminance` | f32 `[nφ, nθ, n, n]` | per incidence, a 2-D distribution on the VNDF's *sample* domain |
//! | `rgb` or `spectra` + `wavelengths` | f32 `[nφ, nθ, 3 or nλ, n, n]`, f32 `[nλ]` | the colour table on the same sample grid |
//! | `jacobian` | u8 `[1]` | 1: the colour table holds `f·cos θo·4σ(ωi)/D(m)` |
//! | `description` | u8 `[len]` | text |
//!
//! A renderer evaluates `f(ωi, ωo)·cos θo` as: `m = normalize(ωi + ωo)`; `s = vndf⁻¹(u(m))` (the
//! inverse of the VNDF's sample warp, conditioned on θi, φi); the colour table at `s`, times
//! `D(u(m)) / (4σ(u(ωi)))` when `jacobian` is 1. Sampling warps a uniform point by the
//! luminance and then the VNDF distribution. All tables are piecewise bilinear on their nodes and
//! linear between parameter nodes (`warp`).
//!
//! The writer ([`export_rgl`]) builds every table from any [`CellSource`](crate::table::CellSource) (a MERL table, a coarse
//! table, an edit evaluated from its basis): `D` by power iteration on the back-scattering
//! (`ndf`), σ by quadrature of `D`, the VNDF `D(m)·max(0, ωi·m)` in the `u(m)` measure, and the
//! colour table at the nodes of the sample grid, each node's half vector found by the same warp
//! a renderer inverts, so readers reproduce the source exactly at the nodes. Colour is RGB (Mitsuba
//! 3's RGB variants) or spectra upsampled from RGB ([`spectrum`]; Mitsuba 3's spectral variants and
//! pbrt-v4). The reader ([`read_rgl`]) checks every field and turns an isotropic file back into a
//! [`BrdfTable`](crate::table::BrdfTable) on any grid ([`RglBrdf::to_table`]). The format is lossy: between nodes the
//! tables are interpolated in the warped domain, so a round trip keeps the BRDF at the nodes and
//! smooths it between them (most visibly at grazing angles and in the tails of sharp highlights).
//!
//! ```
//! use brdf_core::bxdf::Bxdf;
//! use brdf_core::rgl::{RglColour, RglOptions, export_rgl, read_rgl, write_rgl};
//! use brdf_core::{table::BrdfTable, merl::Grid, glam::DVec3};
//! // A grey Lambertian table (albedo 0.5) exported for Mitsuba's RGB variants and read back.
//! let table = BrdfTable::constant(Grid::COARSE, [0.5 / std::f32::consts::PI; 3], Some(0.0));
//! let options = RglOptions { colour: RglColour::Rgb, ..RglOptions::default() };
//! let dir = tempfile::tempdir()?;
//! let path = dir.path().join("grey.bsdf");
//! write_rgl(&path, &export_rgl(&table, &options, "grey"))?;
//! let f = read_rgl(&path)?.evaluator().eval(DVec3::new(0.3, 0.0, 0.95), DVec3::new(-0.5, 0.2, 0.84));
//! assert!((f[1] - 0.5 / std::f32::consts::PI).abs() < 2e-3, "{f:?}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod spectrum;

mod export;
mod ndf;
mod read;
mod tensor;
mod warp;

pub use export::{RglOptions, export_rgl};
pub use ndf::{TEMPERED_FRACTION, UNIFORM_FRACTION};
pub use read::RglEvaluator;

use crate::io::persist_bytes;
use std::path::{Path, PathBuf};

/// Largest RGL file read (bytes); larger files are refused before they are read.
pub const MAX_FILE_BYTES: u64 = 1 << 30;

/// The colour table of a file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum RglColour {
    /// A field `rgb`: linear sRGB (Mitsuba 3's RGB variants).
    Rgb,
    /// Fields `spectra` and `wavelengths` (Mitsuba 3's spectral variants and pbrt-v4).
    #[default]
    Spectral,
}

/// An isotropic RGL material: the fields of a file, checked.
#[derive(Clone, Debug, PartialEq)]
pub struct RglBrdf {
    description: String,
    theta_i_rad: Vec<f32>,
    phi_i_rad: Vec<f32>,
    /// `ndf`: `[ny, nx]`.
    ndf: Grid2,
    /// `sigma`: `[ny, nx]`.
    sigma: Grid2,
    /// `vndf`: `[nφ, nθ, ny, nx]`, `nx`/`ny` from `vndf_size`.
    vndf: Vec<f32>,
    vndf_size: [usize; 2],
    /// `luminance`: `[nφ, nθ, n, n]`.
    luminance: Vec<f32>,
    sample_res: usize,
    colour: ColourTable,
    jacobian: bool,
}

/// A 2-D table without parameters (`ndf`, `sigma`): `ny` rows of `nx` values.
#[derive(Clone, Debug, PartialEq)]
struct Grid2 {
    nx: usize,
    ny: usize,
    values: Vec<f32>,
}

/// The colour table: `[nφ, nθ, channels, n, n]`.
#[derive(Clone, Debug, PartialEq)]
enum ColourTable {
    Rgb(Vec<f32>),
    Spectral {
        wavelengths_nm: Vec<f32>,
        values: Vec<f32>,
    },
}

/// What is wrong with the bytes of an RGL file.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RglFormatError {
    /// Shorter than the fixed header.
    #[error("too small for a tensor file ({len} bytes; the header alone takes 18)")]
    TooSmall {
        /// Bytes present.
        len: usize,
    },
    /// The first 12 bytes are not `tensor_file\0`.
    #[error("not a tensor file (the first 12 bytes are not \"tensor_file\\0\")")]
    BadMagic,
    /// A version other than 1.0.
    #[error("tensor file version {major}.{minor}; only 1.0 is known")]
    Version {
        /// First version byte.
        major: u8,
        /// Second version byte.
        minor: u8,
    },
    /// The field table ends before its last entry.
    #[error("field table truncated at byte {at}")]
    TruncatedHeader {
        /// Where reading stopped.
        at: usize,
    },
    /// A field of rank above 8.
    #[error("field \"{field}\" has rank {rank} (at most 8)")]
    RankTooLarge {
        /// The field.
        field: String,
        /// Its rank.
        rank: usize,
    },
    /// A dtype code outside 1–11.
    #[error("field \"{field}\" has unknown dtype code {code}")]
    UnknownDtype {
        /// The field.
        field: String,
        /// The code.
        code: u8,
    },
    /// A field's data does not lie inside the file.
    #[error("field \"{field}\": {len} bytes at offset {offset} exceed the file's {file_len}")]
    DataOutOfBounds {
        /// The field.
        field: String,
        /// Its offset.
        offset: u64,
        /// Its length in bytes (`u64::MAX` when the shape's product overflows).
        len: u64,
        /// The file's length.
        file_len: u64,
    },
    /// Two fields with one name.
    #[error("field \"{field}\" appears twice")]
    DuplicateField {
        /// The field.
        field: String,
    },
    /// A required field is absent.
    #[error("missing field \"{field}\"")]
    MissingField {
        /// The field.
        field: &'static str,
    },
    /// A field of the wrong element type.
    #[error("field \"{field}\" has dtype code {code}, expected {expected}")]
    WrongDtype {
        /// The field.
        field: &'static str,
        /// Its code.
        code: u8,
        /// The expected type.
        expected: &'static str,
    },
    /// A field of the wrong shape.
    #[error("field \"{field}\" has shape {shape:?}, expected {expected}")]
    WrongShape {
        /// The field.
        field: &'static str,
        /// Its shape.
        shape: Vec<u64>,
        /// What was expected.
        expected: String,
    },
    /// A NaN or infinite value, or a negative one where the format has densities.
    #[error("field \"{field}\": value {index} is {value} ({why})")]
    BadValue {
        /// The field.
        field: &'static str,
        /// Flat index.
        index: usize,
        /// The value.
        value: f32,
        /// Why it is refused.
        why: &'static str,
    },
    /// Parameter nodes that do not increase, or lie outside their range.
    #[error("field \"{field}\": nodes must increase strictly within {range}")]
    BadNodes {
        /// The field.
        field: &'static str,
        /// The allowed range.
        range: &'static str,
    },
    /// A distribution slice that integrates to zero.
    #[error("field \"{field}\": slice {slice} is zero everywhere (not a distribution)")]
    EmptySlice {
        /// The field.
        field: &'static str,
        /// The slice index.
        slice: usize,
    },
    /// An anisotropic file (`phi_i` with more than 2 nodes).
    #[error("anisotropic material ({n_phi} φi nodes); only isotropic files are read")]
    Anisotropic {
        /// Number of φi nodes.
        n_phi: usize,
    },
}

/// Why an RGL file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum RglError {
    /// An operating-system error.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The file is larger than [`MAX_FILE_BYTES`].
    #[error("{path}: {len} bytes, more than the {max} an RGL file may have")]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its length.
        len: u64,
        /// The limit.
        max: u64,
    },
    /// The contents are not a valid isotropic RGL material.
    #[error("{path}: {problem}")]
    Format {
        /// The file.
        path: PathBuf,
        /// The problem.
        #[source]
        problem: RglFormatError,
    },
}

impl RglBrdf {
    /// The `description` text.
    pub fn description(&self) -> &str {
        &self.description
    }

    /// The θi nodes (radians).
    pub fn theta_i_rad(&self) -> &[f32] {
        &self.theta_i_rad
    }

    /// Which colour table the file holds.
    pub fn colour(&self) -> RglColour {
        match self.colour {
            ColourTable::Rgb(_) => RglColour::Rgb,
            ColourTable::Spectral { .. } => RglColour::Spectral,
        }
    }

    /// Resolution `[nx, ny]` of the VNDF tables.
    pub fn vndf_size(&self) -> [usize; 2] {
        self.vndf_size
    }

    /// Resolution (per side) of the luminance and colour tables.
    pub fn sample_res(&self) -> usize {
        self.sample_res
    }

    /// Whether the colour table is divided by the Jacobian `D/(4σ)`.
    pub fn jacobian(&self) -> bool {
        self.jacobian
    }

    /// The file's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        read::encode(self)
    }
}

/// Write `brdf` to `path` atomically (temporary file, fsync, rename).
pub fn write_rgl(path: &Path, brdf: &RglBrdf) -> Result<(), RglError> {
    persist_bytes(path, &brdf.to_bytes()).map_err(|source| RglError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Read and check an isotropic RGL file.
pub fn read_rgl(path: &Path) -> Result<RglBrdf, RglError> {
    let io = |source| RglError::Io {
        path: path.to_path_buf(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if meta.is_dir() {
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::IsADirectory,
            "is a directory, not an RGL .bsdf file",
        )));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(RglError::TooLarge {
            path: path.to_path_buf(),
            len: meta.len(),
            max: MAX_FILE_BYTES,
        });
    }
    let bytes = std::fs::read(path).map_err(io)?;
    read_rgl_bytes(&bytes).map_err(|problem| RglError::Format {
        path: path.to_path_buf(),
        problem,
    })
}

/// Parse and check the bytes of an isotropic RGL file.
pub fn read_rgl_bytes(bytes: &[u8]) -> Result<RglBrdf, RglFormatError> {
    read::decode(bytes)
}

#[cfg(test)]
mod tests;
