//! Round trips and corruption checks of the model file and the cache.
use super::*;
use crate::train::{TrainParams, train_bases};
use brdf_core::merl::Grid;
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
