//! Writing a material in the RGL format: every table from a [`CellSource`] (see the module
//! documentation of [`super`] and [`super::ndf`]).

use super::ndf::{TEMPERED_FRACTION, UNIFORM_FRACTION, estimate_ndf, node_theta_rad, sigma};
use super::read::{elevation, phi_to_u, theta_to_u};
use super::spectrum::{basis_spectra, luminance, wavelengths_nm};
use super::warp::Warp2D;
use super::{ColourTable, Grid2, RglBrdf, RglColour};
use crate::coords::lookup_angles;
use crate::table::{CellSource, Interpolation};
use glam::DVec3;
use rayon::prelude::*;
use std::f64::consts::PI;

/// Resolutions and colour of a written file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RglOptions {
    /// θi nodes, uniform on `[0, THETA_I_MAX]` (beyond it renderers use the last node).
    pub theta_i_count: usize,
    /// Nodes per side of the NDF, σ and VNDF tables (on `u(θ) = √(2θ/π)` and `u(φ)`).
    pub vndf_res: usize,
    /// Nodes per side of the luminance and colour tables (the warped sample domain).
    pub sample_res: usize,
    /// RGB or spectral colour table.
    pub colour: RglColour,
    /// How the source is read between its cells (the reference reader's nearest cell, or
    /// trilinear between cell sample points).
    pub interpolation: Interpolation,
    /// Weight of the tempered NDF in the warping distribution (see [`super::TEMPERED_FRACTION`]).
    pub tempered_fraction: f64,
    /// Weight of the uniform distribution in the warping distribution (see
    /// [`super::UNIFORM_FRACTION`]).
    pub uniform_fraction: f64,
}

/// Largest θi node (radians): 88°. MERL-style tables are mostly invalid beyond it.
pub const THETA_I_MAX_RAD: f64 = 88.0 * PI / 180.0;

impl Default for RglOptions {
    /// 32 θi nodes, 64² VNDF, 64² colour nodes, spectral, nearest-cell reading.
    fn default() -> Self {
        RglOptions {
            theta_i_count: 32,
            vndf_res: 64,
            sample_res: 64,
            colour: RglColour::Spectral,
            interpolation: Interpolation::Nearest,
            tempered_fraction: TEMPERED_FRACTION,
            uniform_fraction: UNIFORM_FRACTION,
        }
    }
}

/// Relative floor of the luminance tables (of each slice's mean), so the sampling density
/// stays positive wherever the interpolated colour table is.
const LUMINANCE_FLOOR: f32 = 0.01;

/// The per-slice tables of one θi node.
struct Slice {
    vndf: Vec<f32>,
    rgb: Vec<[f32; 3]>,
    luminance: Vec<f32>,
}

/// Export `source` (any tabulated material) to an isotropic RGL material. Resolutions below 2
/// are raised to 2.
pub fn export_rgl<S: CellSource + ?Sized>(
    source: &S,
    options: &RglOptions,
    description: &str,
) -> RglBrdf {
    let n_theta = options.theta_i_count.max(2);
    let nv = options.vndf_res.max(2);
    let ns = options.sample_res.max(2);
    let value = |wi: DVec3, wo: DVec3| -> [f32; 3] {
        match (lookup_angles(wi, wo), options.interpolation) {
            (Some(a), Interpolation::Trilinear) => source.trilinear_at(a),
            (Some(a), Interpolation::Nearest) => source.nearest_at(a),
            (None, _) => [0.0; 3],
        }
    };
    // NDF from the back-scattering (θd = 0) luminance.
    let retro = |theta: f64| {
        let t = theta.min(89.5_f64.to_radians());
        let k = DVec3::new(t.sin(), 0.0, t.cos());
        luminance(value(k, k)) as f64
    };
    let d = estimate_ndf(
        retro,
        nv,
        [options.tempered_fraction, options.uniform_fraction],
    );
    let ndf_row: Vec<f32> = d.iter().map(|&v| v as f32).collect();
    let ndf = Grid2 {
        nx: nv,
        ny: nv,
        values: (0..nv).flat_map(|_| ndf_row.iter().copied()).collect(),
    };
    let sigma_thetas: Vec<f64> = (0..nv).map(|k| node_theta_rad(k, nv)).collect();
    let sigma_row: Vec<f32> = sigma(&d, &sigma_thetas).iter().map(|&v| v as f32).collect();
    let sigma_grid = Grid2 {
        nx: nv,
        ny: nv,
        values: (0..nv).flat_map(|_| sigma_row.iter().copied()).collect(),
    };
    let ndf_warp = Warp2D::new(&ndf.values, nv, nv, vec![], false, false);
    let sigma_warp = Warp2D::new(&sigma_grid.values, nv, nv, vec![], false, false);
    let theta_i_rad: Vec<f32> = (0..n_theta)
        .map(|k| (THETA_I_MAX_RAD * k as f64 / (n_theta - 1) as f64) as f32)
        .collect();
    let slices: Vec<Slice> = theta_i_rad
        .par_iter()
        .map(|&theta_i| {
            slice(
                theta_i,
                &ndf_row,
                [&ndf_warp, &sigma_warp],
                [nv, ns],
                &value,
            )
        })
        .collect();
    assemble(
        description,
        theta_i_rad,
        [ndf, sigma_grid],
        slices,
        [nv, ns],
        options.colour,
    )
}

/// Half vector of `u_m` (θm from `u_m[0]`, φm from `u_m[1]`, relative to φi = 0).
fn half_vector(u_m: [f32; 2]) -> DVec3 {
    let theta = (u_m[0] as f64).powi(2) * PI / 2.0;
    let phi = (2.0 * u_m[1] as f64 - 1.0) * PI;
    DVec3::new(
        theta.sin() * phi.cos(),
        theta.sin() * phi.sin(),
        theta.cos(),
    )
}

fn slice(
    theta_i: f32,
    ndf_row: &[f32],
    [ndf, sigma]: [&Warp2D; 2],
    [nv, ns]: [usize; 2],
    value: &(dyn Fn(DVec3, DVec3) -> [f32; 3] + Sync),
) -> Slice {
    let t = theta_i as f64;
    let wi = DVec3::new(t.sin(), 0.0, t.cos());
    let mut vndf = vec![0.0f32; nv * nv];
    for iy in 0..nv {
        for ix in 0..nv {
            let u = [ix as f32 / (nv - 1) as f32, iy as f32 / (nv - 1) as f32];
            let m = half_vector(u);
            let theta_m = (u[0] as f64).powi(2) * PI / 2.0;
            // The visible NDF in the u(m) measure: D·max(0, ωi·m)·(dω/du ∝ u·sin θm).
            vndf[iy * nv + ix] =
                (ndf_row[ix] as f64 * wi.dot(m).max(0.0) * u[0] as f64 * theta_m.sin()) as f32;
        }
    }
    let warp = Warp2D::new(&vndf, nv, nv, vec![], true, true);
    let wi32 = [wi.x as f32, wi.y as f32, wi.z as f32];
    let u_wi = [theta_to_u(elevation(wi32)), phi_to_u(0.0)];
    let four_sigma = 4.0 * sigma.eval(u_wi, &[]) as f64;
    let mut rgb = vec![[0.0f32; 3]; ns * ns];
    for jy in 0..ns {
        for jx in 0..ns {
            let s = [jx as f32 / (ns - 1) as f32, jy as f32 / (ns - 1) as f32];
            let (u_m, _) = warp.sample(s, &[]);
            let m = half_vector(u_m);
            let wo = 2.0 * wi.dot(m) * m - wi;
            if wo.z <= 0.0 {
                continue;
            }
            let d = ndf.eval(u_m, &[]) as f64;
            let scale = wo.z * four_sigma / d.max(1e-30);
            rgb[jy * ns + jx] = value(wi, wo).map(|v| (v as f64 * scale) as f32);
        }
    }
    let mut lum: Vec<f32> = rgb.iter().map(|&c| luminance(c).max(0.0)).collect();
    let mean = lum.iter().sum::<f32>() / lum.len() as f32;
    if mean > 0.0 && mean.is_finite() {
        lum.iter_mut().for_each(|v| *v += LUMINANCE_FLOOR * mean);
    } else {
        lum.iter_mut().for_each(|v| *v = 1.0);
    }
    Slice {
        vndf,
        rgb,
        luminance: lum,
    }
}

fn assemble(
    description: &str,
    theta_i_rad: Vec<f32>,
    [ndf, sigma]: [Grid2; 2],
    slices: Vec<Slice>,
    [nv, ns]: [usize; 2],
    colour: RglColour,
) -> RglBrdf {
    let plane = ns * ns;
    let vndf: Vec<f32> = slices.iter().flat_map(|s| s.vndf.iter().copied()).collect();
    let luminance: Vec<f32> = slices
        .iter()
        .flat_map(|s| s.luminance.iter().copied())
        .collect();
    let colour = match colour {
        RglColour::Rgb => ColourTable::Rgb(
            slices
                .iter()
                .flat_map(|s| (0..3).flat_map(move |c| s.rgb.iter().map(move |v| v[c])))
                .collect(),
        ),
        RglColour::Spectral => {
            let basis = basis_spectra();
            let wavelengths_nm = wavelengths_nm();
            let mut values = Vec::with_capacity(slices.len() * wavelengths_nm.len() * plane);
            for s in &slices {
                for j in 0..wavelengths_nm.len() {
                    let b = [basis[0][j], basis[1][j], basis[2][j]];
                    values.extend(s.rgb.iter().map(|v| {
                        (v[0] as f64 * b[0] + v[1] as f64 * b[1] + v[2] as f64 * b[2]) as f32
                    }));
                }
            }
            ColourTable::Spectral {
                wavelengths_nm,
                values,
            }
        }
    };
    RglBrdf {
        description: description.to_string(),
        theta_i_rad,
        phi_i_rad: vec![0.0],
        ndf,
        sigma,
        vndf,
        vndf_size: [nv, nv],
        luminance,
        sample_res: ns,
        colour,
        jacobian: true,
    }
}
