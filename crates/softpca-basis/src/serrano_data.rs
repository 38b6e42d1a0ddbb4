//! Serrano et al.'s released files (SIGGRAPH Asia 2016, `serrano2016/` in the data folder): their
//! locations ([`SerranoPaths`]), the material names they use ([`MaterialId`], [`normalise_name`]),
//! the typed [`SerranoError`] every loader returns, the CSV helpers the loaders share, and
//! [`load_projections`]: pcL of all 400 rated BRDFs (`serrano2016_projections_Lab_L.csv`), which
//! [`crate::serrano_coords`] aligns the bases with. The loaders of the ratings and networks live
//! with the perceptual stage (`softpca_perceptual::serrano`).
//!
//! MERL materials are named differently in each file (`i_yellowplastic_5PCs`, `yellow-plastic _5PCs`,
//! `yellow-plastic`): [`normalise_name`] maps all of them to one key (lower case, letters and digits
//! only, `i_` prefix and `_5PCs` suffix removed) and [`MaterialId`] tells MERL materials from the
//! synthesised ones (`i_001`, `001`).

use std::path::{Path, PathBuf};

/// Folder of Serrano's data inside the reference data folder.
pub const SERRANO_DIR: &str = "serrano2016";
/// File name of the 14 released networks.
pub const RBF_MODELS_JSON: &str = "serrano2016_rbf_models.json";
/// File name of the networks' reference outputs.
pub const RBF_REFERENCE_JSON: &str = "rbf_reference_values.json";
/// File name of the 346-row training matrix.
pub const TRAINING_MATRIX_CSV: &str = "serrano2016_training_matrix.csv";
/// File name of the 400-row pcL projections.
pub const PROJECTIONS_CSV: &str = "serrano2016_projections_Lab_L.csv";
/// File name of the raw surveys.
pub const RAW_SURVEYS_JSON: &str = "serrano2016_raw_surveys.json";

/// Largest file any loader accepts (the real files are ≤ 1.2 MB): guards against unbounded reads.
pub const MAX_FILE_BYTES: u64 = 64 * 1024 * 1024;

/// Why Serrano's data could not be read.
#[derive(Debug, thiserror::Error)]
pub enum SerranoError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is larger than [`MAX_FILE_BYTES`].
    #[error("{path}: {bytes} bytes is more than the {MAX_FILE_BYTES} accepted")]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size.
        bytes: u64,
    },
    /// The JSON does not parse or has the wrong shape.
    #[error("{path}: invalid JSON: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: serde_json::Error,
    },
    /// A CSV line is malformed.
    #[error("{path}:{line}: {message}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The content is well-formed but inconsistent (missing attribute, wrong sizes, …).
    #[error("{path}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// Which BRDF a row of Serrano's files describes.
#[derive(
    Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub enum MaterialId {
    /// A MERL material, by its normalised key (see [`normalise_name`]), e.g. `yellowplastic`.
    Merl(String),
    /// One of Serrano's synthesised BRDFs, by number (`i_001` → 1).
    Synthesised(u32),
}

impl MaterialId {
    /// Parses any of Serrano's spellings: `i_001`, `001`, `i_yellowplastic_5PCs`, `yellow-plastic _5PCs`.
    pub fn parse(raw: &str) -> Option<MaterialId> {
        let key = normalise_name(raw);
        if key.is_empty() {
            return None;
        }
        if key.bytes().all(|b| b.is_ascii_digit()) {
            return key.parse().ok().map(MaterialId::Synthesised);
        }
        Some(MaterialId::Merl(key))
    }

    /// Whether this is a MERL material.
    pub fn is_merl(&self) -> bool {
        matches!(self, MaterialId::Merl(_))
    }

    /// The MERL name among `merl_names` that this id denotes (comparison on normalised keys).
    pub fn merl_name<'a>(&self, merl_names: &'a [String]) -> Option<&'a str> {
        match self {
            MaterialId::Merl(key) => merl_names
                .iter()
                .find(|n| normalise_name(n) == *key)
                .map(String::as_str),
            MaterialId::Synthesised(_) => None,
        }
    }
}

impl std::fmt::Display for MaterialId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MaterialId::Merl(k) => write!(f, "{k}"),
            MaterialId::Synthesised(n) => write!(f, "{n:03}"),
        }
    }
}

/// One key for every spelling of a material name: lower case, a leading `i_` and a trailing `_5pcs`
/// removed, then only ASCII letters and digits kept. `i_yellowplastic_5PCs`, `yellow-plastic _5PCs`
/// and `yellow-plastic` all give `yellowplastic`; `i_001` and `001` give `001`.
pub fn normalise_name(raw: &str) -> String {
    let mut s = raw.trim().to_ascii_lowercase();
    if let Some(rest) = s.strip_prefix("i_") {
        s = rest.to_string();
    }
    if let Some(rest) = s.strip_suffix("_5pcs") {
        s = rest.to_string();
    }
    if let Some(rest) = s.strip_suffix(".png") {
        s = rest.to_string();
        if let Some(rest) = s.strip_suffix("_5pcs") {
            s = rest.to_string();
        }
    }
    s.chars().filter(|c| c.is_ascii_alphanumeric()).collect()
}

/// Reads a whole file, refusing files over [`MAX_FILE_BYTES`].
pub fn read_text(path: &Path) -> Result<String, SerranoError> {
    let meta = std::fs::metadata(path).map_err(|source| SerranoError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if meta.len() > MAX_FILE_BYTES {
        return Err(SerranoError::TooLarge {
            path: path.to_path_buf(),
            bytes: meta.len(),
        });
    }
    std::fs::read_to_string(path).map_err(|source| SerranoError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// A [`SerranoError::Invalid`] naming `path`.
pub fn invalid(path: &Path, message: impl Into<String>) -> SerranoError {
    SerranoError::Invalid {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// The comma-separated fields of one line (no quoting in these files).
pub fn split_csv_line(line: &str) -> Vec<&str> {
    line.trim_end_matches(['\r', '\n']).split(',').collect()
}

/// A finite number from one CSV field, or a [`SerranoError::Csv`] naming the file, line and field.
pub fn parse_f64(path: &Path, line: usize, field: &str, what: &str) -> Result<f64, SerranoError> {
    let v: f64 = field.trim().parse().map_err(|_| SerranoError::Csv {
        path: path.to_path_buf(),
        line,
        message: format!("{what}: `{field}` is not a number"),
    })?;
    if !v.is_finite() {
        return Err(SerranoError::Csv {
            path: path.to_path_buf(),
            line,
            message: format!("{what}: `{field}` is not finite"),
        });
    }
    Ok(v)
}

/// One row of the projections file.
#[derive(Clone, Debug, PartialEq)]
pub struct ProjectionRow {
    /// The name as in the file (`001`, `yellow-plastic _5PCs`).
    pub name: String,
    /// Which BRDF this is.
    pub id: MaterialId,
    /// Serrano's 5 pcL values (L* units, not divided by 100).
    pub pcl: [f64; 5],
}

/// Loads `serrano2016_projections_Lab_L.csv` (header `projection_file,pcL1,…,pcL5`).
pub fn load_projections(path: &Path) -> Result<Vec<ProjectionRow>, SerranoError> {
    let text = read_text(path)?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines
        .next()
        .ok_or_else(|| invalid(path, "empty file (no header)"))?;
    let header = split_csv_line(header);
    if header.len() != 6 {
        return Err(invalid(
            path,
            format!(
                "header has {} columns, expected 6 (name + 5 pcL)",
                header.len()
            ),
        ));
    }
    let mut rows = Vec::new();
    for (i, line) in lines {
        let lineno = i + 1;
        let f = split_csv_line(line);
        if f.len() != 6 {
            return Err(SerranoError::Csv {
                path: path.to_path_buf(),
                line: lineno,
                message: format!("{} fields, expected 6", f.len()),
            });
        }
        let id = MaterialId::parse(f[0]).ok_or_else(|| SerranoError::Csv {
            path: path.to_path_buf(),
            line: lineno,
            message: format!("cannot tell which material `{}` is", f[0]),
        })?;
        let mut pcl = [0.0; 5];
        for k in 0..5 {
            pcl[k] = parse_f64(path, lineno, f[k + 1], "pcL")?;
        }
        rows.push(ProjectionRow {
            name: f[0].trim().to_string(),
            id,
            pcl,
        });
    }
    if rows.is_empty() {
        return Err(invalid(path, "no data rows"));
    }
    Ok(rows)
}

/// Paths of Serrano's files inside a data folder.
#[derive(Clone, Debug)]
pub struct SerranoPaths {
    /// `serrano2016/` inside the data folder.
    pub dir: PathBuf,
}

impl SerranoPaths {
    /// Serrano's folder inside `data_dir`.
    pub fn new(data_dir: &Path) -> Self {
        SerranoPaths {
            dir: data_dir.join(SERRANO_DIR),
        }
    }
    /// The released networks.
    pub fn rbf_models(&self) -> PathBuf {
        self.dir.join(RBF_MODELS_JSON)
    }
    /// The networks' reference outputs.
    pub fn rbf_reference(&self) -> PathBuf {
        self.dir.join(RBF_REFERENCE_JSON)
    }
    /// The training matrix.
    pub fn training_matrix(&self) -> PathBuf {
        self.dir.join(TRAINING_MATRIX_CSV)
    }
    /// The projections.
    pub fn projections(&self) -> PathBuf {
        self.dir.join(PROJECTIONS_CSV)
    }
    /// The raw surveys.
    pub fn raw_surveys(&self) -> PathBuf {
        self.dir.join(RAW_SURVEYS_JSON)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_normalise_to_one_key() {
        assert_eq!(normalise_name("i_yellowplastic_5PCs"), "yellowplastic");
        assert_eq!(normalise_name("yellow-plastic _5PCs"), "yellowplastic");
        assert_eq!(normalise_name("yellow-plastic"), "yellowplastic");
        assert_eq!(
            normalise_name("specular-yellow-phenolic_5PCs.png"),
            "specularyellowphenolic"
        );
        assert_eq!(MaterialId::parse("i_001"), Some(MaterialId::Synthesised(1)));
        assert_eq!(
            MaterialId::parse("292.png"),
            Some(MaterialId::Synthesised(292))
        );
        let names = vec!["alum-bronze".to_string(), "yellow-plastic".to_string()];
        assert_eq!(
            MaterialId::parse("i_yellowplastic_5PCs")
                .and_then(|m| m.merl_name(&names).map(str::to_string)),
            Some("yellow-plastic".to_string())
        );
    }
}
