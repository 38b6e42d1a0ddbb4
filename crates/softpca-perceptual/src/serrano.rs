//! Loaders for Serrano et al.'s released data (SIGGRAPH Asia 2016, `serrano2016/` in the data folder):
//!
//! - [`load_rbf_models`]: their 14 trained attribute networks (`serrano2016_rbf_models.json`);
//! - [`load_rbf_reference`]: their networks' outputs on some training inputs (`rbf_reference_values.json`);
//! - [`load_training_matrix`]: the 346 rated BRDFs × (14 attribute means in \[0,1\], pcL/100)
//!   (`serrano2016_training_matrix.csv`);
//! - [`load_raw_surveys`]: the raw crowd answers (`serrano2016_raw_surveys.json`).
//!
//! The file paths ([`softpca_basis::serrano_data::SerranoPaths`]), pcL of the 400 rated BRDFs
//! ([`softpca_basis::serrano_data::load_projections`]) and the one key for the differently spelt
//! material names ([`softpca_basis::serrano_data::normalise_name`],
//! [`softpca_basis::serrano_data::MaterialId`]) live in the basis layer, which reads the
//! coordinates too.
//!
//! Every loader returns a typed [`SerranoError`] naming the file and the problem.

use crate::attributes::{ATTRIBUTE_COUNT, Attribute};
use crate::rbf::RbfNetwork;
use softpca_basis::serrano_data::{MaterialId, SerranoError};
use softpca_basis::serrano_data::{invalid, parse_f64, read_text, split_csv_line};
use std::collections::BTreeMap;
use std::path::Path;

#[derive(serde::Deserialize)]
struct RbfFileNet {
    #[serde(rename = "Centers")]
    centers: Vec<Vec<f64>>,
    betas: Vec<f64>,
    #[serde(rename = "Theta")]
    theta: Vec<f64>,
    #[serde(rename = "numRBFNeurons")]
    num_neurons: usize,
    sigma: f64,
}

#[derive(serde::Deserialize)]
struct RbfFile {
    attributes_order: Vec<String>,
    rbf: BTreeMap<String, RbfFileNet>,
}

/// Loads Serrano's 14 released networks, in [`Attribute::ALL`] order.
pub fn load_rbf_models(path: &Path) -> Result<[RbfNetwork; ATTRIBUTE_COUNT], SerranoError> {
    let text = read_text(path)?;
    let file: RbfFile = serde_json::from_str(&text).map_err(|source| SerranoError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    for name in &file.attributes_order {
        if Attribute::from_name(name).is_none() {
            return Err(invalid(path, format!("unknown attribute `{name}`")));
        }
    }
    let mut nets = Vec::with_capacity(ATTRIBUTE_COUNT);
    for attr in Attribute::ALL {
        let net = file
            .rbf
            .get(attr.key())
            .ok_or_else(|| invalid(path, format!("no network for attribute `{}`", attr.key())))?;
        let n = net.centers.len();
        if n == 0 || n != net.num_neurons || net.betas.len() != n || net.theta.len() != n + 1 {
            return Err(invalid(
                path,
                format!(
                    "`{}`: {} centres, numRBFNeurons {}, {} betas, {} Theta (need n, n, n, n+1)",
                    attr.key(),
                    n,
                    net.num_neurons,
                    net.betas.len(),
                    net.theta.len()
                ),
            ));
        }
        let dim = net.centers[0].len();
        let mut centres = Vec::with_capacity(n * dim);
        for c in &net.centers {
            if c.len() != dim {
                return Err(invalid(
                    path,
                    format!("`{}`: ragged centre rows", attr.key()),
                ));
            }
            centres.extend_from_slice(c);
        }
        let rbf = RbfNetwork::from_parts(dim, 1, centres, net.betas.clone(), net.theta.clone())
            .map_err(|e| invalid(path, format!("`{}`: {e}", attr.key())))?
            .with_sigma(net.sigma);
        nets.push(rbf);
    }
    nets.try_into()
        .map_err(|_| invalid(path, "internal: wrong number of networks"))
}

/// One case of `rbf_reference_values.json`.
#[derive(Clone, Debug, PartialEq)]
pub struct RbfReferenceCase {
    /// Row name (`i_001`, `i_yellowplastic_5PCs`, …).
    pub name: String,
    /// Network input, pcL/100.
    pub x: [f64; 5],
    /// Serrano's network outputs, [`Attribute::ALL`] order.
    pub outputs: [f64; ATTRIBUTE_COUNT],
    /// The training targets (attribute means in \[0,1\]), [`Attribute::ALL`] order.
    pub targets: [f64; ATTRIBUTE_COUNT],
}

#[derive(serde::Deserialize)]
struct RefFileCase {
    name: String,
    #[serde(rename = "x_pcL_over100")]
    x_pcl_over100: Vec<f64>,
    rbf_out: BTreeMap<String, f64>,
    target: BTreeMap<String, f64>,
}

#[derive(serde::Deserialize)]
struct RefFile {
    cases: Vec<RefFileCase>,
}

fn attr_map(
    path: &Path,
    case: &str,
    m: &BTreeMap<String, f64>,
) -> Result<[f64; ATTRIBUTE_COUNT], SerranoError> {
    let mut out = [0.0; ATTRIBUTE_COUNT];
    for a in Attribute::ALL {
        out[a.index()] = *m
            .get(a.key())
            .ok_or_else(|| invalid(path, format!("case `{case}` lacks `{}`", a.key())))?;
    }
    Ok(out)
}

/// Loads `rbf_reference_values.json`.
pub fn load_rbf_reference(path: &Path) -> Result<Vec<RbfReferenceCase>, SerranoError> {
    let text = read_text(path)?;
    let json_err = |source| SerranoError::Json {
        path: path.to_path_buf(),
        source,
    };
    let file: RefFile = serde_json::from_str(&text).map_err(json_err)?;
    let mut out = Vec::with_capacity(file.cases.len());
    for c in file.cases {
        let x: [f64; 5] = c
            .x_pcl_over100
            .as_slice()
            .try_into()
            .map_err(|_| invalid(path, format!("case `{}`: input is not 5-D", c.name)))?;
        out.push(RbfReferenceCase {
            outputs: attr_map(path, &c.name, &c.rbf_out)?,
            targets: attr_map(path, &c.name, &c.target)?,
            name: c.name,
            x,
        });
    }
    if out.is_empty() {
        return Err(invalid(path, "no cases"));
    }
    Ok(out)
}

/// One row of the training matrix.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainingRow {
    /// The name as in the file's `matlab_name` column (`i_001`, `i_yellowplastic_5PCs`).
    pub matlab_name: String,
    /// Which BRDF this is.
    pub id: MaterialId,
    /// The 14 attribute means after outlier removal, rescaled to \[0,1\] as (mean−1)/4.
    pub attributes: [f64; ATTRIBUTE_COUNT],
    /// Serrano's 5 coordinates, pcL/100.
    pub x: [f64; 5],
}

/// Loads `serrano2016_training_matrix.csv` (header: `matlab_name, projection_file`, the 14 attributes
/// in Table 1 order, `pcL1_over100 … pcL5_over100`; columns are found by header name).
pub fn load_training_matrix(path: &Path) -> Result<Vec<TrainingRow>, SerranoError> {
    let text = read_text(path)?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines
        .next()
        .ok_or_else(|| invalid(path, "empty file (no header)"))?;
    let header = split_csv_line(header);
    let col = |name: &str| -> Result<usize, SerranoError> {
        header
            .iter()
            .position(|h| h.trim().eq_ignore_ascii_case(name))
            .ok_or_else(|| invalid(path, format!("header lacks column `{name}`")))
    };
    let name_col = col("matlab_name")?;
    let proj_col = col("projection_file")?;
    let mut attr_cols = [0usize; ATTRIBUTE_COUNT];
    for a in Attribute::ALL {
        attr_cols[a.index()] = col(a.key())?;
    }
    let mut x_cols = [0usize; 5];
    for (k, c) in x_cols.iter_mut().enumerate() {
        *c = col(&format!("pcL{}_over100", k + 1))?;
    }
    let mut rows = Vec::new();
    for (i, line) in lines {
        let lineno = i + 1;
        let f = split_csv_line(line);
        if f.len() != header.len() {
            return Err(SerranoError::Csv {
                path: path.to_path_buf(),
                line: lineno,
                message: format!("{} fields, header has {}", f.len(), header.len()),
            });
        }
        let id = MaterialId::parse(f[proj_col])
            .or_else(|| MaterialId::parse(f[name_col]))
            .ok_or_else(|| SerranoError::Csv {
                path: path.to_path_buf(),
                line: lineno,
                message: format!("cannot tell which material `{}` is", f[name_col]),
            })?;
        let mut attributes = [0.0; ATTRIBUTE_COUNT];
        for a in Attribute::ALL {
            attributes[a.index()] = parse_f64(path, lineno, f[attr_cols[a.index()]], a.key())?;
        }
        let mut x = [0.0; 5];
        for k in 0..5 {
            x[k] = parse_f64(path, lineno, f[x_cols[k]], "pcL/100")?;
        }
        rows.push(TrainingRow {
            matlab_name: f[name_col].trim().to_string(),
            id,
            attributes,
            x,
        });
    }
    if rows.is_empty() {
        return Err(invalid(path, "no data rows"));
    }
    Ok(rows)
}

/// One participant's answers for one image.
#[derive(Clone, Debug, PartialEq)]
pub struct SurveyAnswer {
    /// Participant id as in the file.
    pub participant: String,
    /// The image shown (e.g. `specular-yellow-phenolic_5PCs.png`, `292.png`).
    pub image: String,
    /// Which BRDF the image shows.
    pub id: Option<MaterialId>,
    /// The 14 answers on the 1–5 scale ([`Attribute::ALL`] order); `None` where missing or unparsable.
    pub answers: [Option<u8>; ATTRIBUTE_COUNT],
}

/// Loads `serrano2016_raw_surveys.json`: `{participant: {n: {image, answers: {attr: "1".."5"}}}}`.
pub fn load_raw_surveys(path: &Path) -> Result<Vec<SurveyAnswer>, SerranoError> {
    let text = read_text(path)?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|source| SerranoError::Json {
            path: path.to_path_buf(),
            source,
        })?;
    let parts = v
        .as_object()
        .ok_or_else(|| invalid(path, "top level is not an object"))?;
    let mut out = Vec::new();
    for (participant, items) in parts {
        let items = items.as_object().ok_or_else(|| {
            invalid(
                path,
                format!("participant `{participant}` is not an object"),
            )
        })?;
        for item in items.values() {
            // Besides the rated images each participant has metadata entries (`token`, `listID`).
            let Some(image) = item.get("image").and_then(|i| i.as_str()) else {
                continue;
            };
            let mut answers = [None; ATTRIBUTE_COUNT];
            if let Some(ans) = item.get("answers").and_then(|a| a.as_object()) {
                for a in Attribute::ALL {
                    answers[a.index()] = ans.get(a.key()).and_then(|x| match x {
                        serde_json::Value::String(s) => s.trim().parse::<u8>().ok(),
                        serde_json::Value::Number(n) => {
                            n.as_u64().and_then(|n| u8::try_from(n).ok())
                        }
                        _ => None,
                    });
                    if answers[a.index()].is_some_and(|x| !(1..=5).contains(&x)) {
                        answers[a.index()] = None;
                    }
                }
            }
            out.push(SurveyAnswer {
                participant: participant.clone(),
                image: image.to_string(),
                id: MaterialId::parse(image),
                answers,
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod data_tests {
    use super::*;
    use softpca_basis::serrano_data::{SerranoPaths, load_projections};

    fn serrano_dir() -> Option<SerranoPaths> {
        brdf_core::skip::data_or_skip().map(|d| SerranoPaths::new(&d))
    }

    #[test]
    fn serrano_networks_reproduce_reference_values() {
        let Some(p) = serrano_dir() else { return };
        let nets = load_rbf_models(&p.rbf_models()).unwrap();
        let cases = load_rbf_reference(&p.rbf_reference()).unwrap();
        assert_eq!(cases.len(), 6);
        let mut worst = 0.0f64;
        for c in &cases {
            for a in Attribute::ALL {
                let z = nets[a.index()].predict_scalar(&c.x);
                worst = worst.max((z - c.outputs[a.index()]).abs());
            }
        }
        assert!(worst <= 1e-9, "worst deviation {worst:e}");
        for n in &nets {
            assert_eq!(n.n_centres(), 10);
            assert!((n.betas()[0] - crate::rbf::beta_from_sigma(10.0)).abs() < 1e-15);
        }
    }

    #[test]
    fn training_matrix_and_projections_parse() {
        let Some(p) = serrano_dir() else { return };
        let rows = load_training_matrix(&p.training_matrix()).unwrap();
        assert_eq!(rows.len(), 346);
        assert_eq!(rows.iter().filter(|r| r.id.is_merl()).count(), 82);
        assert!(
            rows.iter()
                .all(|r| r.attributes.iter().all(|a| (0.0..=1.0).contains(a)))
        );
        let proj = load_projections(&p.projections()).unwrap();
        assert_eq!(proj.len(), 400);
        assert_eq!(proj.iter().filter(|r| r.id.is_merl()).count(), 94);
        // The training matrix's coordinates are the projections divided by 100.
        for r in &rows {
            let pr = proj.iter().find(|q| q.id == r.id).unwrap();
            for k in 0..5 {
                assert!((pr.pcl[k] / 100.0 - r.x[k]).abs() < 1e-12);
            }
        }
        // The reference cases are training rows: their targets match.
        let cases = load_rbf_reference(&p.rbf_reference()).unwrap();
        for c in &cases {
            let id = MaterialId::parse(&c.name).unwrap();
            let r = rows.iter().find(|r| r.id == id).unwrap();
            for k in 0..5 {
                assert!((r.x[k] - c.x[k]).abs() < 1e-15);
            }
            for k in 0..ATTRIBUTE_COUNT {
                assert!((r.attributes[k] - c.targets[k]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn raw_surveys_parse() {
        let Some(p) = serrano_dir() else { return };
        let s = load_raw_surveys(&p.raw_surveys()).unwrap();
        assert!(s.len() > 1000, "{}", s.len());
        let answered = s
            .iter()
            .filter(|a| a.answers.iter().all(Option::is_some))
            .count();
        assert!(answered * 10 > s.len() * 9);
    }

    #[test]
    fn corrupt_files_are_typed_errors() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("bad.csv");
        std::fs::write(&f, "matlab_name,projection_file\ni_001,001\n").unwrap();
        assert!(matches!(
            load_training_matrix(&f),
            Err(SerranoError::Invalid { .. })
        ));
        std::fs::write(
            &f,
            "projection_file,pcL1,pcL2,pcL3,pcL4,pcL5\n001,1,2,x,4,5\n",
        )
        .unwrap();
        let e = load_projections(&f).unwrap_err();
        assert!(matches!(e, SerranoError::Csv { line: 2, .. }), "{e}");
        std::fs::write(&f, "{").unwrap();
        assert!(matches!(
            load_rbf_models(&f),
            Err(SerranoError::Json { .. })
        ));
        assert!(matches!(
            load_rbf_models(&dir.path().join("missing.json")),
            Err(SerranoError::Io { .. })
        ));
    }
}
