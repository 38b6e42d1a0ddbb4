//! Polar plot of the BRDF in the plane of incidence (BRDF Explorer's main plot): for a fixed θi,
//! the luminance of f(θi, θo) for θo ∈ [−90°, 90°] in that plane, drawn as the curve
//! r(θo)·(sin θo, cos θo); original and edited overlaid, optional log scale.

use brdf_core::BrdfTable;
use egui_plot::{Legend, Line, LineStyle, Plot, PlotPoints};
use glam::DVec3;

/// Luminance weights (Rec. 709).
const LUMA: [f64; 3] = [0.2126, 0.7152, 0.0722];

/// Samples of θo, degrees.
pub const SAMPLES: usize = 181;

/// `(θo in degrees, luminance of f)` for θo from −90° to 90°. Positive θo is on the side of the
/// incident direction's mirror (the specular peak sits at θo = +θi).
pub fn incidence_plane_curve(table: &BrdfTable, theta_in_deg: f64) -> Vec<(f64, f64)> {
    incidence_plane_curve_with(&|wi, wo| table.eval(wi, wo), theta_in_deg)
}

/// A local-frame BRDF evaluator `f(wi_local, wo_local)` → RGB (1/sr).
pub type BrdfEval<'a> = &'a dyn Fn(DVec3, DVec3) -> [f32; 3];

/// As [`incidence_plane_curve`], for any evaluator (an edit evaluated without its table).
pub fn incidence_plane_curve_with(eval: BrdfEval<'_>, theta_in_deg: f64) -> Vec<(f64, f64)> {
    let ti = theta_in_deg.clamp(0.0, 89.9).to_radians();
    let wi = DVec3::new(-ti.sin(), 0.0, ti.cos());
    (0..SAMPLES)
        .map(|k| {
            let to_deg = -90.0 + 180.0 * k as f64 / (SAMPLES - 1) as f64;
            let to = to_deg.to_radians();
            let wo = DVec3::new(to.sin(), 0.0, to.cos());
            let f = eval(wi, wo);
            let y = LUMA[0] * f[0] as f64 + LUMA[1] * f[1] as f64 + LUMA[2] * f[2] as f64;
            (to_deg, y)
        })
        .collect()
}

/// Map a BRDF value to the plotted radius (log: log10(1 + f/10⁻³) so 0 stays 0).
pub fn radius(f: f64, log: bool) -> f64 {
    if log {
        (1.0 + f.max(0.0) / 1e-3).log10()
    } else {
        f.max(0.0)
    }
}

fn to_points(curve: &[(f64, f64)], log: bool) -> Vec<[f64; 2]> {
    curve
        .iter()
        .map(|&(deg, f)| {
            let r = radius(f, log);
            let t = deg.to_radians();
            [r * t.sin(), r * t.cos()]
        })
        .collect()
}

/// Draw the plot.
pub fn polar_plot(
    ui: &mut egui::Ui,
    original: Option<BrdfEval<'_>>,
    edited: Option<BrdfEval<'_>>,
    theta_in_deg: &mut f32,
    log: &mut bool,
    height: f32,
) {
    ui.horizontal(|ui| {
        ui.add(egui::Slider::new(theta_in_deg, 0.0..=85.0).text("θi (deg)"));
        ui.checkbox(log, "log");
    });
    let ti = f64::from(*theta_in_deg);
    let orig = original.map(|f| to_points(&incidence_plane_curve_with(f, ti), *log));
    let edit = edited.map(|f| to_points(&incidence_plane_curve_with(f, ti), *log));
    Plot::new("polar_plot")
        .data_aspect(1.0)
        .height(height)
        .legend(Legend::default())
        .allow_drag(false)
        .show(ui, |plot_ui| {
            if let Some(o) = orig {
                plot_ui.line(
                    Line::new("original", PlotPoints::from(o))
                        .color(egui::Color32::from_gray(170))
                        .style(LineStyle::dashed_loose()),
                );
            }
            if let Some(e) = edit {
                plot_ui.line(
                    Line::new("edited", PlotPoints::from(e))
                        .color(egui::Color32::from_rgb(240, 150, 40)),
                );
            }
            // The incident direction, for reference.
            let t = -ti.to_radians();
            plot_ui.line(
                Line::new(
                    "incident",
                    PlotPoints::from(vec![[0.0, 0.0], [t.sin() * 0.05, t.cos() * 0.05]]),
                )
                .color(egui::Color32::from_rgb(120, 200, 120)),
            );
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::{AnalyticMaterial, tabulate_analytic};
    use brdf_core::Grid;

    #[test]
    fn peak_is_at_the_mirror_direction_and_lambert_is_flat() {
        let m = AnalyticMaterial {
            kd: [0.1; 3],
            ks: 0.5,
            exponent: 300.0,
        };
        let t = tabulate_analytic(&m, Grid::MERL);
        let c = incidence_plane_curve(&t, 30.0);
        let (deg, _) = c
            .iter()
            .copied()
            .fold((0.0, -1.0), |a, b| if b.1 > a.1 { b } else { a });
        assert!((deg - 30.0).abs() <= 1.0, "peak at {deg}");
        let lambert = tabulate_analytic(
            &AnalyticMaterial {
                kd: [0.5; 3],
                ks: 0.0,
                exponent: 1.0,
            },
            Grid::COARSE,
        );
        let c = incidence_plane_curve(&lambert, 20.0);
        let expect = 0.5 / std::f64::consts::PI;
        for &(deg, f) in c.iter().filter(|(deg, _)| deg.abs() <= 60.0) {
            assert!((f - expect).abs() < 1e-6, "θo {deg}: {f}");
        }
        assert_eq!(radius(0.0, true), 0.0);
        assert!(radius(1.0, true) > radius(0.1, true));
    }
}
