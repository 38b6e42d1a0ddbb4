//! The lobe plot (BRDF Explorer's plane-of-incidence view, drawn as a graph): for a fixed θi,
//! the luminance of f(θi, θo) for θo ∈ [−90°, 90°] in that plane, against θo; original and
//! edited overlaid, with a title, axis labels in units, and a log scale chosen automatically when
//! a linear one would flatten a curve.

use brdf_core::bxdf::Bxdf;
use brdf_core::table::BrdfTable;
use egui_plot::{Legend, Line, LineStyle, Plot, PlotPoints};
use glam::DVec3;

/// Luminance weights (Rec. 709).
const LUMA: [f64; 3] = [0.2126, 0.7152, 0.0722];

/// Samples of θo, degrees.
pub const SAMPLES: usize = 181;

/// `(θo in degrees, luminance of f)` for θo from −90° to 90°. Positive θo is on the side of the
/// incident direction's mirror (the specular peak sits at θo = +θi).
pub fn incidence_plane_curve(table: &BrdfTable, theta_in_deg: f64) -> Vec<(f64, f64)> {
    incidence_plane_curve_with(&|wi, wo| table.eval(wo, wi), theta_in_deg)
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

/// Floor of the log scale (1/sr): values below are drawn at it.
pub const LOG_FLOOR: f64 = 1e-4;

/// Whether a linear plot would flatten one of `curves` (values, 1/sr): the median of a curve
/// under 3 % of the largest value plotted, i.e. a peak that dwarfs the diffuse floor or an edit
/// far darker than its original.
pub fn would_flatten(curves: &[&[(f64, f64)]]) -> bool {
    let max = curves
        .iter()
        .flat_map(|c| c.iter().map(|p| p.1))
        .fold(0.0f64, f64::max);
    if max <= 0.0 {
        return false;
    }
    curves.iter().any(|c| {
        let mut v: Vec<f64> = c
            .iter()
            .filter(|p| p.0.abs() <= 80.0)
            .map(|p| p.1.max(0.0))
            .collect();
        if v.is_empty() {
            return false;
        }
        v.sort_by(f64::total_cmp);
        v[v.len() / 2] < 0.03 * max
    })
}

fn to_points(curve: &[(f64, f64)], log: bool) -> Vec<[f64; 2]> {
    curve
        .iter()
        .map(|&(deg, f)| {
            let y = if log {
                f.max(LOG_FLOOR).log10()
            } else {
                f.max(0.0)
            };
            [deg, y]
        })
        .collect()
}

fn hover_point(p: &egui_plot::HoverPosition<'_>) -> egui_plot::PlotPoint {
    match p {
        egui_plot::HoverPosition::NearDataPoint { position, .. }
        | egui_plot::HoverPosition::Elsewhere { position } => *position,
    }
}

/// A tick value in plain notation (0.001, 0.5, 20, 3000).
fn plain(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 100.0 {
        format!("{v:.0}")
    } else if v.abs() >= 1.0 {
        format!("{v:.1}")
    } else {
        let digits = (-v.abs().log10() - 1e-9).ceil().max(1.0) as usize;
        format!("{v:.digits$}")
    }
}

/// Draw the lobe plot: the luminance of f in the plane of incidence against the outgoing angle,
/// original dashed and edited solid, on a linear or log scale (`scale`: auto picks log when a
/// linear plot would flatten a curve). `height` is the plot's height in points.
pub fn polar_plot(
    ui: &mut egui::Ui,
    original: Option<BrdfEval<'_>>,
    edited: Option<BrdfEval<'_>>,
    theta_in_deg: &mut f32,
    scale: &mut crate::state::PlotScale,
    height: f32,
) {
    use crate::state::PlotScale;
    let ti = f64::from(*theta_in_deg);
    let orig = original.map(|f| incidence_plane_curve_with(f, ti));
    let edit = edited.map(|f| incidence_plane_curve_with(f, ti));
    let curves: Vec<&[(f64, f64)]> = orig
        .iter()
        .chain(edit.iter())
        .map(|c| c.as_slice())
        .collect();
    let log = match scale {
        PlotScale::Auto => would_flatten(&curves),
        PlotScale::Linear => false,
        PlotScale::Log => true,
    };
    ui.label(
        egui::RichText::new(format!(
            "Reflected light in the plane of incidence (light at θi = {ti:.0}°)"
        ))
        .strong(),
    )
    .on_hover_text(
        "The BRDF's luminance for light arriving at θi, seen from every angle θo in the same \
         plane (negative: back towards the light, positive: the mirror side). The peak is the \
         highlight, the floor the diffuse colour.",
    );
    ui.horizontal(|ui| {
        ui.add(egui::Slider::new(theta_in_deg, 0.0..=85.0).text("θi (°)"))
            .on_hover_text("Angle of the incoming light from the surface normal, degrees");
        egui::ComboBox::new("plot_scale", "scale")
            .selected_text(match scale {
                PlotScale::Auto => {
                    if log {
                        "auto (log)"
                    } else {
                        "auto (linear)"
                    }
                }
                PlotScale::Linear => "linear",
                PlotScale::Log => "log",
            })
            .show_ui(ui, |ui| {
                ui.selectable_value(scale, PlotScale::Auto, "auto");
                ui.selectable_value(scale, PlotScale::Linear, "linear");
                ui.selectable_value(scale, PlotScale::Log, "log");
            })
            .response
            .on_hover_text(
                "Vertical scale. Auto switches to log when a linear plot would flatten a curve \
                 (a strong highlight over a dim diffuse floor).",
            );
    });
    let y_label = if log {
        "luminance of f (1/sr, log)"
    } else {
        "luminance of f (1/sr)"
    };
    let mut plot = Plot::new("lobe_plot")
        .height(height)
        .legend(Legend::default())
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .include_x(-90.0)
        .include_x(90.0)
        .x_axis_label("outgoing angle θo (°)")
        .y_axis_label(y_label)
        .x_axis_formatter(|m, _| format!("{:.0}", m.value));
    if log {
        plot = plot
            .y_axis_formatter(|m, _| plain(10f64.powf(m.value)))
            .y_grid_spacer(egui_plot::uniform_grid_spacer(|_| [1.0, 2.0, 4.0]))
            .label_formatter(|p| {
                let q = hover_point(p);
                Some(format!("θo {:.0}°\nf {} /sr", q.x, plain(10f64.powf(q.y))))
            });
    } else {
        plot = plot.include_y(0.0).label_formatter(|p| {
            let q = hover_point(p);
            Some(format!("θo {:.0}°\nf {} /sr", q.x, plain(q.y)))
        });
    }
    plot.show(ui, |plot_ui| {
        if let Some(o) = &orig {
            plot_ui.line(
                Line::new("original", PlotPoints::from(to_points(o, log)))
                    .color(egui::Color32::from_gray(170))
                    .style(LineStyle::dashed_loose()),
            );
        }
        if let Some(e) = &edit {
            plot_ui.line(
                Line::new("edited", PlotPoints::from(to_points(e, log)))
                    .color(egui::Color32::from_rgb(240, 150, 40)),
            );
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::{AnalyticMaterial, tabulate_analytic};
    use brdf_core::merl::Grid;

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
        // A sharp highlight over a dim floor flattens on a linear scale; a Lambertian does not.
        let glossy = incidence_plane_curve(&t, 30.0);
        assert!(would_flatten(&[&glossy]));
        assert!(!would_flatten(&[&c]));
        // An edit far darker than its original is flattened next to it.
        let dark: Vec<(f64, f64)> = c.iter().map(|&(d, f)| (d, f * 0.01)).collect();
        assert!(would_flatten(&[&c, &dark]));
        assert_eq!(plain(0.001), "0.001");
        assert_eq!(plain(20.0), "20.0");
        assert_eq!(plain(3000.0), "3000");
    }
}
