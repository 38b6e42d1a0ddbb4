//! The byte layout of a model file: its version and magic, the table of sections (name, type,
//! length, offset), the JSON header, and the little-endian arrays with their padding. See the
//! format description in [`super`].

use brdf_core::merl::Grid;
use serde::{Deserialize, Serialize};
use softpca_basis::basis::BasisMeta;

/// Version of the model file format. 2: hulls from the pure-Rust Quickhull (facet order and
/// content differ from version 1's Qhull facets).
pub const FORMAT_VERSION: u32 = 2;
/// First 8 bytes of every model file.
pub const MAGIC: &[u8; 8] = b"SOFTPCA\0";

/// The sizes a basis' metadata claims, checked against the grid limit and the section table
/// before anything is allocated from them: a header that lies about the grid (more cells than
/// [`brdf_core::io::MAX_CELLS`], or dims whose product overflows), the row count or the number of
/// components is refused here instead of sizing buffers later.
pub(super) fn check_meta_sizes(
    tag: &str,
    meta: &BasisMeta,
    sections: &[SectionDesc],
) -> Result<(), String> {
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
pub(super) enum Dtype {
    U32,
    F32,
    F64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct SectionDesc {
    pub(super) name: String,
    pub(super) dtype: Dtype,
    pub(super) len: u64,
    pub(super) offset: u64,
}

impl SectionDesc {
    pub(super) fn byte_len(&self) -> Option<u64> {
        let w = match self.dtype {
            Dtype::U32 | Dtype::F32 => 4,
            Dtype::F64 => 8,
        };
        self.len.checked_mul(w)
    }
}

#[derive(Serialize, Deserialize)]
pub(super) struct FileHeader {
    pub(super) format_version: u32,
    pub(super) writer: String,
    pub(super) bases: Vec<BasisMeta>,
    pub(super) sections: Vec<SectionDesc>,
    pub(super) set: serde_json::Value,
}

pub(super) fn pad8(v: &mut Vec<u8>) {
    while !v.len().is_multiple_of(8) {
        v.push(0);
    }
}

pub(super) fn push_u32(s: &mut Vec<SectionDesc>, d: &mut Vec<u8>, name: String, v: &[u32]) {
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

pub(super) fn push_f32(s: &mut Vec<SectionDesc>, d: &mut Vec<u8>, name: String, v: &[f32]) {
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

pub(super) fn push_f64(s: &mut Vec<SectionDesc>, d: &mut Vec<u8>, name: String, v: &[f64]) {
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

pub(super) fn le_u32(b: &[u8]) -> Vec<u32> {
    b.chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

pub(super) fn le_f32(b: &[u8]) -> Vec<f32> {
    b.chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

pub(super) fn le_f64(b: &[u8]) -> Vec<f64> {
    b.chunks_exact(8)
        .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
        .collect()
}
