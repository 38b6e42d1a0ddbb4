//! Checking a file's fields ([`decode`]), writing them ([`encode`]), and evaluating a material the
//! way Mitsuba 3 and pbrt-v4 do ([`RglEvaluator`]), which is also how a file becomes a table again.

use super::spectrum::spectrum_to_rgb_weights;
use super::tensor::{self, DTYPE_F32, DTYPE_U8, FieldOut, FieldRef};
use super::warp::Warp2D;
use super::{ColourTable, Grid2, RglBrdf, RglFormatError};
use crate::bxdf::Bxdf;
use crate::coords::dirs_from_angles;
use crate::merl::Grid;
use crate::table::{BrdfTable, cell_above_horizon};
use glam::DVec3;
use rayon::prelude::*;
use std::f32::consts::PI;

pub(crate) fn encode(b: &RglBrdf) -> Vec<u8> {
    let n_phi = b.phi_i_rad.len() as u64;
    let n_theta = b.theta_i_rad.len() as u64;
    let n = b.sample_res as u64;
    let [vx, vy] = b.vndf_size.map(|v| v as u64);
    let mut fields = vec![
        FieldOut::f32("theta_i", vec![n_theta], &b.theta_i_rad),
        FieldOut::f32("phi_i", vec![n_phi], &b.phi_i_rad),
        FieldOut::f32("ndf", vec![b.ndf.ny as u64, b.ndf.nx as u64], &b.ndf.values),
        FieldOut::f32(
            "sigma",
            vec![b.sigma.ny as u64, b.sigma.nx as u64],
            &b.sigma.values,
        ),
        FieldOut::f32("vndf", vec![n_phi, n_theta, vy, vx], &b.vndf),
        FieldOut::f32("luminance", vec![n_phi, n_theta, n, n], &b.luminance),
    ];
    match &b.colour {
        ColourTable::Rgb(v) => fields.push(FieldOut::f32("rgb", vec![n_phi, n_theta, 3, n, n], v)),
        ColourTable::Spectral {
            wavelengths_nm,
            values,
        } => {
            let nl = wavelengths_nm.len() as u64;
            fields.push(FieldOut::f32("wavelengths", vec![nl], wavelengths_nm));
            fields.push(FieldOut::f32(
                "spectra",
                vec![n_phi, n_theta, nl, n, n],
                values,
            ));
        }
    }
    fields.push(FieldOut::u8(
        "description",
        b.description.as_bytes().to_vec(),
    ));
    fields.push(FieldOut::u8("jacobian", vec![b.jacobian as u8]));
    tensor::encode(&fields)
}

fn field<'a>(
    fields: &'a [FieldRef<'a>],
    name: &'static str,
) -> Result<&'a FieldRef<'a>, RglFormatError> {
    fields
        .iter()
        .find(|f| f.name == name)
        .ok_or(RglFormatError::MissingField { field: name })
}

fn shape_err(name: &'static str, f: &FieldRef<'_>, expected: String) -> RglFormatError {
    RglFormatError::WrongShape {
        field: name,
        shape: f.shape.clone(),
        expected,
    }
}

/// An `f32` field of the given rank, its values checked finite (and ≥ 0 if `non_negative`).
fn floats(
    fields: &[FieldRef<'_>],
    name: &'static str,
    rank: usize,
    non_negative: bool,
) -> Result<(Vec<usize>, Vec<f32>), RglFormatError> {
    let f = field(fields, name)?;
    if f.dtype != DTYPE_F32 {
        return Err(RglFormatError::WrongDtype {
            field: name,
            code: f.dtype,
            expected: "f32 (code 10)",
        });
    }
    if f.shape.len() != rank || f.shape.contains(&0) {
        return Err(shape_err(name, f, format!("rank {rank}, no zero extent")));
    }
    let values: Vec<f32> = f
        .data
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    for (index, &value) in values.iter().enumerate() {
        let why = if !value.is_finite() {
            "not finite"
        } else if non_negative && value < 0.0 {
            "negative"
        } else {
            continue;
        };
        return Err(RglFormatError::BadValue {
            field: name,
            index,
            value,
            why,
        });
    }
    Ok((f.shape.iter().map(|&d| d as usize).collect(), values))
}

fn bytes_field(fields: &[FieldRef<'_>], name: &'static str) -> Result<Vec<u8>, RglFormatError> {
    let f = field(fields, name)?;
    if f.dtype != DTYPE_U8 {
        return Err(RglFormatError::WrongDtype {
            field: name,
            code: f.dtype,
            expected: "u8 (code 1)",
        });
    }
    if f.shape.len() != 1 {
        return Err(shape_err(name, f, "rank 1".into()));
    }
    Ok(f.data.to_vec())
}

fn check_nodes(
    name: &'static str,
    v: &[f32],
    lo: f32,
    hi: f32,
    range: &'static str,
) -> Result<(), RglFormatError> {
    let inside = v.iter().all(|x| (lo..=hi).contains(x));
    if !inside || v.windows(2).any(|w| w[1] <= w[0]) {
        return Err(RglFormatError::BadNodes { field: name, range });
    }
    Ok(())
}

fn check_mass(name: &'static str, v: &[f32], slice: usize) -> Result<(), RglFormatError> {
    for (i, s) in v.chunks(slice).enumerate() {
        if s.iter().all(|&x| x <= 0.0) {
            return Err(RglFormatError::EmptySlice {
                field: name,
                slice: i,
            });
        }
    }
    Ok(())
}

fn grid2(fields: &[FieldRef<'_>], name: &'static str) -> Result<Grid2, RglFormatError> {
    let (shape, values) = floats(fields, name, 2, true)?;
    if shape[0] < 2 || shape[1] < 2 {
        return Err(shape_err(
            name,
            field(fields, name)?,
            "at least 2 × 2".into(),
        ));
    }
    Ok(Grid2 {
        nx: shape[1],
        ny: shape[0],
        values,
    })
}

pub(crate) fn decode(bytes: &[u8]) -> Result<RglBrdf, RglFormatError> {
    let fields = tensor::parse(bytes)?;
    let (_, theta_i_rad) = floats(&fields, "theta_i", 1, false)?;
    let (_, phi_i_rad) = floats(&fields, "phi_i", 1, false)?;
    if phi_i_rad.len() > 2 {
        return Err(RglFormatError::Anisotropic {
            n_phi: phi_i_rad.len(),
        });
    }
    check_nodes("theta_i", &theta_i_rad, 0.0, PI / 2.0, "[0, π/2]")?;
    check_nodes("phi_i", &phi_i_rad, -2.0 * PI, 2.0 * PI, "[−2π, 2π]")?;
    let ndf = grid2(&fields, "ndf")?;
    let sigma = grid2(&fields, "sigma")?;
    let (nphi, nth) = (phi_i_rad.len(), theta_i_rad.len());
    let (vshape, vndf) = floats(&fields, "vndf", 4, true)?;
    if vshape[..2] != [nphi, nth] || vshape[2] < 2 || vshape[3] < 2 {
        let f = field(&fields, "vndf")?;
        return Err(shape_err("vndf", f, format!("[{nphi}, {nth}, ≥2, ≥2]")));
    }
    check_mass("vndf", &vndf, vshape[2] * vshape[3])?;
    let (lshape, luminance) = floats(&fields, "luminance", 4, true)?;
    let n = lshape[2];
    if lshape[..2] != [nphi, nth] || lshape[3] != n || n < 2 {
        let f = field(&fields, "luminance")?;
        return Err(shape_err(
            "luminance",
            f,
            format!("[{nphi}, {nth}, n, n], n ≥ 2"),
        ));
    }
    check_mass("luminance", &luminance, n * n)?;
    let colour = colour_table(&fields, [nphi, nth, n])?;
    let description = String::from_utf8_lossy(&bytes_field(&fields, "description")?).into_owned();
    let jacobian = bytes_field(&fields, "jacobian")?;
    if jacobian.len() != 1 {
        let f = field(&fields, "jacobian")?;
        return Err(shape_err("jacobian", f, "[1]".into()));
    }
    Ok(RglBrdf {
        description,
        theta_i_rad,
        phi_i_rad,
        ndf,
        sigma,
        vndf,
        vndf_size: [vshape[3], vshape[2]],
        luminance,
        sample_res: n,
        colour,
        jacobian: jacobian[0] != 0,
    })
}

/// `rgb` if present (RGL database files may carry both), else `spectra` with `wavelengths`.
fn colour_table(fields: &[FieldRef<'_>], dims: [usize; 3]) -> Result<ColourTable, RglFormatError> {
    let [nphi, nth, n] = dims;
    let has_rgb = fields.iter().any(|f| f.name == "rgb");
    let name = if has_rgb { "rgb" } else { "spectra" };
    // Colour values may be slightly negative (out-of-gamut spectra); renderers clamp them.
    let (shape, values) = floats(fields, name, 5, false)?;
    let channels = if has_rgb {
        3
    } else {
        let (_, wl) = floats(fields, "wavelengths", 1, false)?;
        check_nodes("wavelengths", &wl, 1.0, 1e5, "(0, 100000] nm")?;
        wl.len()
    };
    if shape != [nphi, nth, channels, n, n] {
        let f = field(fields, name)?;
        return Err(shape_err(
            name,
            f,
            format!("[{nphi}, {nth}, {channels}, {n}, {n}]"),
        ));
    }
    Ok(if has_rgb {
        ColourTable::Rgb(values)
    } else {
        let (_, wavelengths_nm) = floats(fields, "wavelengths", 1, false)?;
        ColourTable::Spectral {
            wavelengths_nm,
            values,
        }
    })
}

/// A material ready to evaluate as Mitsuba 3 and pbrt-v4 do (the colour table turned to RGB by
/// [`spectrum_to_rgb_weights`] when it is spectral: linear, so it commutes with interpolation).
#[derive(Clone, Debug)]
pub struct RglEvaluator {
    ndf: Warp2D,
    sigma: Warp2D,
    vndf: Warp2D,
    rgb: Warp2D,
    jacobian: bool,
    isotropic: bool,
}

pub(crate) fn theta_to_u(theta_rad: f32) -> f32 {
    (theta_rad * (2.0 / PI)).max(0.0).sqrt()
}

pub(crate) fn phi_to_u(phi_rad: f32) -> f32 {
    (phi_rad + PI) * (0.5 / PI)
}

/// Elevation of a unit vector, accurate near the pole (as the renderers compute it).
pub(crate) fn elevation(d: [f32; 3]) -> f32 {
    let dist = (d[0] * d[0] + d[1] * d[1] + (d[2] - 1.0) * (d[2] - 1.0)).sqrt();
    2.0 * (0.5 * dist).clamp(-1.0, 1.0).asin()
}

impl RglEvaluator {
    /// `f(wo, wi)·cos θi` in linear sRGB, as Mitsuba 3's `measured` BSDF `eval` (0 below either
    /// horizon). `wo_local` (towards the viewer) is the direction the tables are parameterised
    /// by: Mitsuba's `si.wi`; `wi_local` (towards the light) is Mitsuba's `wo`. The body keeps
    /// Mitsuba's names.
    pub fn eval_cos(&self, wo_local: DVec3, wi_local: DVec3) -> [f32; 3] {
        let (mitsuba_wi, mitsuba_wo) = (wo_local, wi_local);
        let (Some(wi), Some(wo)) = (mitsuba_wi.try_normalize(), mitsuba_wo.try_normalize()) else {
            return [0.0; 3];
        };
        if wi.z <= 0.0 || wo.z <= 0.0 {
            return [0.0; 3];
        }
        let Some(m) = (wi + wo).try_normalize() else {
            return [0.0; 3];
        };
        let f = |v: DVec3| [v.x as f32, v.y as f32, v.z as f32];
        let (wi, m) = (f(wi), f(m));
        let theta_i = elevation(wi);
        let phi_i = wi[1].atan2(wi[0]);
        let theta_m = elevation(m);
        let phi_m = m[1].atan2(m[0]);
        let u_wi = [theta_to_u(theta_i), phi_to_u(phi_i)];
        let rel = if self.isotropic { phi_m - phi_i } else { phi_m };
        let mut u_m = [theta_to_u(theta_m), phi_to_u(rel)];
        u_m[1] -= u_m[1].floor();
        let params = [phi_i, theta_i];
        let (sample, _) = self.vndf.invert(u_m, &params);
        let mut rgb = [0.0f32; 3];
        for (c, out) in rgb.iter_mut().enumerate() {
            *out = self.rgb.eval(sample, &[phi_i, theta_i, c as f32]);
        }
        if self.jacobian {
            let j = self.ndf.eval(u_m, &params) / (4.0 * self.sigma.eval(u_wi, &params));
            rgb.iter_mut().for_each(|v| *v *= j);
        }
        rgb.map(|v| if v.is_finite() { v.max(0.0) } else { 0.0 })
    }
}

/// The RGL material as a renderer's BRDF (sampled by the cosine-weighted hemisphere).
impl Bxdf for RglEvaluator {
    /// `f(wo, wi)` (1/sr): [`RglEvaluator::eval_cos`] divided by `cos θi`.
    fn eval(&self, wo_local: DVec3, wi_local: DVec3) -> [f32; 3] {
        let cos_i = wi_local.normalize_or_zero().z as f32;
        if cos_i <= 0.0 {
            return [0.0; 3];
        }
        self.eval_cos(wo_local, wi_local).map(|v| v / cos_i)
    }
}

impl RglBrdf {
    /// The evaluator of this material.
    pub fn evaluator(&self) -> RglEvaluator {
        let params = vec![self.phi_i_rad.clone(), self.theta_i_rad.clone()];
        let w0 = |g: &Grid2| Warp2D::new(&g.values, g.nx, g.ny, vec![], false, false);
        let [vx, vy] = self.vndf_size;
        let vndf = Warp2D::new(&self.vndf, vx, vy, params.clone(), true, true);
        let n = self.sample_res;
        let rgb_values = match &self.colour {
            ColourTable::Rgb(v) => v.clone(),
            ColourTable::Spectral {
                wavelengths_nm,
                values,
            } => spectral_to_rgb(wavelengths_nm, values, n * n),
        };
        let mut colour_params = params;
        colour_params.push(vec![0.0, 1.0, 2.0]);
        let rgb = Warp2D::new(&rgb_values, n, n, colour_params, false, false);
        RglEvaluator {
            ndf: w0(&self.ndf),
            sigma: w0(&self.sigma),
            vndf,
            rgb,
            jacobian: self.jacobian,
            isotropic: self.phi_i_rad.len() <= 2,
        }
    }

    /// The material tabulated on `grid` (lower-corner cell angles; cells below the horizon
    /// invalid), for editing like any MERL table.
    pub fn to_table(&self, grid: Grid) -> BrdfTable {
        let eval = self.evaluator();
        let cells: Vec<[f32; 3]> = (0..grid.cell_count())
            .into_par_iter()
            .map(|flat| {
                if !cell_above_horizon(grid, flat, 0.0) {
                    return [-1.0; 3];
                }
                let (wi, wo) = dirs_from_angles(grid.cell_angles(grid.cell(flat)));
                eval.eval(wi, wo)
            })
            .collect();
        BrdfTable::from_rgb_cells(grid, &cells)
    }
}

/// Spectral colour table `[slices, nλ, n²]` → RGB `[slices, 3, n²]`.
fn spectral_to_rgb(wavelengths: &[f32], values: &[f32], plane: usize) -> Vec<f32> {
    let w = spectrum_to_rgb_weights(wavelengths);
    let nl = wavelengths.len();
    let slices = values.len() / (nl * plane);
    let mut out = vec![0.0f32; slices * 3 * plane];
    for s in 0..slices {
        for (j, wj) in w.iter().enumerate() {
            let src = &values[(s * nl + j) * plane..(s * nl + j + 1) * plane];
            for c in 0..3 {
                let dst = &mut out[(s * 3 + c) * plane..(s * 3 + c + 1) * plane];
                for (d, &v) in dst.iter_mut().zip(src) {
                    *d += (wj[c] * v as f64) as f32;
                }
            }
        }
    }
    out
}
