//! Property tests (proptest) of the invariants users rely on, on small and coarse grids:
//! MERL encode → decode is the identity on valid tables and keeps invalid cells invalid; lookups
//! are reciprocal on isotropic tables; random edits give finite, non-negative tables with the
//! original mask and an undo that restores the original bit for bit; a model set written and read
//! back is identical; projecting a reconstruction gives back its coefficients, shrunk exactly by the
//! Tikhonov factor `g/(g+η)`.
//!
//! Case counts are low (each property runs 6–64 cases) so the suite stays fast.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use brdf_core::bxdf::Bxdf;
use brdf_core::glam::DVec3;
use brdf_core::io::{encode_merl, read_merl_from_bytes};
use brdf_core::merl::INVALID_VALUE;
use brdf_core::sources::SourceKind;
use brdf_core::{merl::Grid, table::BrdfTable, table::Interpolation, table::TabulateOptions};
use proptest::prelude::*;
use softpca::Attribute;
use softpca::BasisKind;
use softpca::models::ModelSet;
use softpca::setup::Models;
use softpca::{EditOptions, EditSession};
use softpca_basis::{basis::Coefficients, basis::NUM_COORDS};
use std::path::Path;
use std::sync::Arc;

use crate::common::{data_dir, proptest_config};

/// A cell value: zero, the extremes an f32 table can hold, or an ordinary positive number.
fn channel_value() -> impl Strategy<Value = f32> {
    prop_oneof![
        Just(0.0f32),
        Just(f32::MIN_POSITIVE),
        Just(f32::from_bits(1)), // smallest subnormal
        Just(f32::MAX),
        1e-8f32..1e-3,
        0.0f32..2000.0,
    ]
}

/// A small grid and, per cell, `None` (invalid) or an RGB triple.
fn table_strategy() -> impl Strategy<Value = BrdfTable> {
    (1usize..5, 1usize..5, 1usize..9).prop_flat_map(|(a, b, c)| {
        let g = Grid::new(a, b, c).unwrap();
        let cell = prop_oneof![
            1 => Just(None),
            3 => [channel_value(), channel_value(), channel_value()].prop_map(Some),
        ];
        proptest::collection::vec(cell, g.cell_count()).prop_map(move |cells| {
            let mut t = BrdfTable::constant(g, [0.0; 3], None);
            for (flat, c) in cells.into_iter().enumerate() {
                t.set_cell(flat, c);
            }
            t
        })
    })
}

proptest! {
    #![proptest_config(proptest_config(64))]

    #[test]
    fn merl_encode_decode_is_the_identity(t in table_strategy()) {
        let bytes = encode_merl(&t);
        // The layout, read independently: header dims, then −1 in every channel of invalid cells.
        let n = t.grid().cell_count();
        prop_assert_eq!(bytes.len(), 12 + 24 * n);
        let at = |i: usize| f64::from_le_bytes(bytes[12 + 8 * i..20 + 8 * i].try_into().unwrap());
        for flat in 0..n {
            if !t.is_valid(flat) {
                for ch in 0..3 {
                    prop_assert_eq!(at(ch * n + flat), -1.0);
                }
            }
        }
        let back = read_merl_from_bytes(&bytes, Path::new("prop.binary")).unwrap();
        prop_assert_eq!(back.grid(), t.grid());
        for flat in 0..n {
            prop_assert_eq!(back.is_valid(flat), t.is_valid(flat));
        }
        // Bit for bit, valid and invalid cells alike.
        let bits = |t: &BrdfTable| t.values().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        prop_assert_eq!(bits(&back), bits(&t));
        prop_assert!(back.values().iter().all(|v| *v >= 0.0 || *v == INVALID_VALUE));
    }
}

/// A direction in the upper hemisphere from two uniform numbers (θ < 89°).
fn dir(u: f64, v: f64) -> DVec3 {
    let theta = u * 89f64.to_radians();
    let phi = v * std::f64::consts::TAU;
    DVec3::new(
        theta.sin() * phi.cos(),
        theta.sin() * phi.sin(),
        theta.cos(),
    )
}

proptest! {
    #![proptest_config(proptest_config(64))]

    #[test]
    fn lookups_are_reciprocal_on_isotropic_tables(
        t in table_strategy(),
        (a, b, c, d) in (0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0),
    ) {
        let (wi, wo) = (dir(a, b), dir(c, d));
        let (f, r) = (t.lookup(wi, wo), t.lookup(wo, wi));
        let (Some(f), Some(r)) = (f, r) else {
            prop_assert!(f.is_none() && r.is_none());
            return Ok(());
        };
        // The swapped pair has the same Rusinkiewicz angles up to rounding…
        prop_assert!((f.angles.theta_h_rad - r.angles.theta_h_rad).abs() < 1e-12);
        prop_assert!((f.angles.theta_d_rad - r.angles.theta_d_rad).abs() < 1e-9);
        let dphi = (f.angles.phi_d_rad - r.angles.phi_d_rad).abs();
        prop_assert!(dphi < 1e-9 || (dphi - std::f64::consts::PI).abs() < 1e-9, "{dphi}");
        // …so the same cell and the same value (a pair within 1e-9 rad of a cell border may
        // land on either side; that has probability ~1e-8 per case).
        if f.flat_index == r.flat_index {
            prop_assert_eq!(t.eval(wo, wi), t.eval(wi, wo));
        }
        let (x, y) = (
            t.eval_with(wo, wi, Interpolation::Trilinear),
            t.eval_with(wi, wo, Interpolation::Trilinear),
        );
        for k in 0..3 {
            prop_assert!((x[k] - y[k]).abs() <= 1e-5 * x[k].abs().max(y[k].abs()).max(1e-30), "{x:?} {y:?}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Edits on the coarse-grid models.

const GRID: Grid = Grid::COARSE;
const EDIT_MATERIALS: [&str; 4] = [
    "blue-acrylic",
    "beige-fabric",
    "gold-metallic-paint",
    "violet-rubber",
];

fn edit_case() -> impl Strategy<Value = (usize, Vec<(usize, f64)>, f64)> {
    (
        0..EDIT_MATERIALS.len(),
        proptest::collection::vec((0..Attribute::ALL.len(), 0.0f64..=1.0), 1..3),
        prop_oneof![Just(0.0), Just(0.1), 0.0f64..2.0],
    )
}

proptest! {
    #![proptest_config(proptest_config(10))]

    #[test]
    fn random_edits_are_valid_and_undo_is_exact((m, edits, hold) in edit_case()) {
        let Some(models) = coarse_models() else { return Ok(()) };
        let original = coarse_table(EDIT_MATERIALS[m]);
        let options = EditOptions { hold_others: hold, ..EditOptions::default() };
        let mut s = EditSession::new(models.edit.clone(), original.clone(), options).unwrap();
        for &(a, target) in &edits {
            let attribute = Attribute::ALL[a];
            let out = s.edit(attribute, target).unwrap();
            prop_assert!(out.after.iter().all(|v| v.is_finite()));
            let (t, fix) = s.table();
            prop_assert!(fix.scale.is_finite() && fix.scale > 0.0 && fix.scale <= 1.0);
            prop_assert_eq!(t.grid(), original.grid());
            for flat in 0..t.grid().cell_count() {
                prop_assert_eq!(t.is_valid(flat), original.is_valid(flat), "mask at {}", flat);
                if let Some(rgb) = t.cell_rgb(flat) {
                    prop_assert!(rgb.iter().all(|v| v.is_finite() && *v >= 0.0), "{:?} at {}", rgb, flat);
                }
            }
        }
        while s.undo() {}
        let (back, _) = s.table();
        let bits = |t: &BrdfTable| t.values().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        prop_assert!(bits(&back) == bits(&original), "undo did not restore the original bit for bit");
    }
}

// ---------------------------------------------------------------------------------------------
// Model sets and projection.

/// A model set trained on real materials tabulated on a tiny grid (fast), from a random subset.
fn tiny_set(names: &[&str], components: usize) -> ModelSet {
    let src = brdf_core::sources::ReferenceSources::load(&data_dir().unwrap()).unwrap();
    let g = Grid::new(4, 4, 8).unwrap();
    let tables: Vec<(String, BrdfTable)> = names
        .iter()
        .map(|n| {
            let t = src
                .tabulate_with(
                    SourceKind::Nbrdf,
                    n,
                    g,
                    TabulateOptions {
                        horizon_tolerance: 0.01,
                    },
                )
                .unwrap();
            (n.to_string(), t)
        })
        .collect();
    let params = softpca::train::TrainParams {
        components,
        ..softpca::train::TrainParams::default()
    };
    softpca::train::train_bases(&tables, &params, &mut |_| {}).unwrap()
}

proptest! {
    #![proptest_config(proptest_config(6))]

    #[test]
    fn model_sets_read_back_identical(
        pick in proptest::sample::subsequence(crate::properties::SET_POOL.to_vec(), 9..=12),
        components in 5usize..8,
    ) {
        if data_dir().is_none() { return Ok(()); }
        let set = tiny_set(&pick, components);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.spca");
        set.save(&path).unwrap();
        let back = ModelSet::load(&path).unwrap();
        let probe = tiny_probe();
        for kind in [BasisKind::Full, BasisKind::Soft] {
            prop_assert_eq!(back.basis(kind).meta(), set.basis(kind).meta());
            // Same arrays: the same projection and reconstruction, bit for bit.
            let (a, b) = (set.basis(kind).project(&probe).unwrap(), back.basis(kind).project(&probe).unwrap());
            prop_assert_eq!(a, b);
            prop_assert_eq!(set.basis(kind).reconstruct(&a), back.basis(kind).reconstruct(&b));
        }
        prop_assert_eq!(&back.report, &set.report);
        // And the bytes written again are those read.
        prop_assert!(back.to_bytes().unwrap() == std::fs::read(&path).unwrap());
    }
}

/// A material outside the pool, on the tiny grid, to compare two sets' projections with.
fn tiny_probe() -> BrdfTable {
    let src = brdf_core::sources::ReferenceSources::load(&data_dir().unwrap()).unwrap();
    src.tabulate_with(
        SourceKind::Nbrdf,
        "alum-bronze",
        Grid::new(4, 4, 8).unwrap(),
        TabulateOptions {
            horizon_tolerance: 0.01,
        },
    )
    .unwrap()
}

/// Materials the model-set property draws from (diffuse and specular).
pub(crate) const SET_POOL: [&str; 14] = [
    "beige-fabric",
    "blue-fabric",
    "white-fabric",
    "pink-fabric",
    "green-latex",
    "violet-rubber",
    "blue-acrylic",
    "red-plastic",
    "delrin",
    "chrome",
    "gold-metallic-paint",
    "white-diffuse-bball",
    "black-oxidized-steel",
    "yellow-plastic",
];

/// Materials and the basis that represents them well (its reconstruction is not clamped at 0).
const PROJECTION_CASES: [(&str, BasisKind); 5] = [
    ("blue-acrylic", BasisKind::Full),
    ("gold-metallic-paint", BasisKind::Full),
    ("violet-rubber", BasisKind::Full),
    ("beige-fabric", BasisKind::Full),
    ("beige-fabric", BasisKind::Soft),
];

proptest! {
    #![proptest_config(proptest_config(16))]

    #[test]
    fn projecting_a_reconstruction_returns_its_coefficients(
        case in 0..PROJECTION_CASES.len(),
        noise in proptest::array::uniform5(proptest::array::uniform3(-0.1f64..0.1)),
    ) {
        let Some(models) = coarse_models() else { return Ok(()) };
        let (name, kind) = PROJECTION_CASES[case];
        let basis = models.edit.basis(kind);
        // A point near a real material (its projection, each coefficient moved by up to 10%).
        let c0 = basis.project(&coarse_table(name)).unwrap();
        let mut rgb = *c0.rgb();
        for k in 0..NUM_COORDS {
            for ch in 0..3 {
                rgb[k][ch] *= 1.0 + noise[k][ch];
            }
        }
        let c = Coefficients::from_rgb(rgb);
        let recon = basis.reconstruct(&c);
        // Where exp(offset + Σ α Q) < ε the reconstruction is clamped to 0 and is no longer
        // offset + Σ α Q in log space: the identity holds for unclamped reconstructions only.
        let clamped = (0..recon.grid().cell_count())
            .filter_map(|f| recon.cell_rgb(f))
            .filter(|rgb| rgb.contains(&0.0))
            .count();
        prop_assume!(clamped == 0, "{} clamped cells", clamped);
        let back = *basis.project(&recon).unwrap().rgb();
        // Tikhonov projection of offset + Σ α_j Q_j onto orthogonal PCs: α_k · g_k / (g_k + η).
        let meta = basis.meta();
        for k in 0..NUM_COORDS {
            let shrink = meta.pc_gram[k] / (meta.pc_gram[k] + meta.eta);
            for ch in 0..3 {
                let want = rgb[k][ch] * shrink;
                let err = (back[k][ch] - want).abs();
                prop_assert!(
                    err <= 1e-3 * want.abs().max(0.1),
                    "{} {:?} PC{} ch{}: projected {} want {} (α {}, shrink {})",
                    name, kind, k + 1, ch, back[k][ch], want, rgb[k][ch], shrink
                );
            }
        }
    }
}

fn coarse_models() -> Option<&'static Models> {
    crate::common::edit_models(GRID)
}

fn coarse_table(name: &str) -> Arc<BrdfTable> {
    crate::common::reference_table(name, GRID)
}
