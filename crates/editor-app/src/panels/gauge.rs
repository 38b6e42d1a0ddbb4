//! The specularity gauge, on a log scale with both hysteresis thresholds marked, and the
//! active-basis badge.

use egui::{Color32, Stroke, vec2};
use softpca::BasisKind;

/// Badge colour of a basis.
pub fn basis_color(b: BasisKind) -> Color32 {
    match b {
        BasisKind::Full => Color32::from_rgb(230, 140, 40),
        BasisKind::Soft => Color32::from_rgb(70, 150, 230),
    }
}

/// The gauge's range, log10 of specularity: 10⁻³ … 10³ (diffuse materials sit near 10⁻²,
/// chrome near 600).
pub const LOG_RANGE: (f64, f64) = (-3.0, 3.0);

/// Position of a specularity on the gauge, in [0, 1] (log scale, clamped).
pub fn gauge_fraction(specularity: f64) -> f64 {
    let l = specularity.max(1e-12).log10();
    ((l - LOG_RANGE.0) / (LOG_RANGE.1 - LOG_RANGE.0)).clamp(0.0, 1.0)
}

/// The gauge's tooltip, in plain words.
pub fn gauge_tooltip(specularity: f64, thresholds: (f64, f64)) -> String {
    let (up, down) = thresholds;
    format!(
        "Specularity {specularity:.3} (how concentrated the reflected light is; log scale from \
         0.001 to 1000). Above {up:.2} (orange mark) the edit works in the full PCA basis, \
         built from all materials; below {down:.2} (blue mark) it works in the soft basis, \
         built from diffuse materials, which represents matte ones better. In between it stays \
         where it is."
    )
}

/// Draw the gauge: a log-scale bar with the current specularity, the up threshold (soft to
/// full) and the down threshold (full to soft), then the value and the badge.
pub fn gauge(ui: &mut egui::Ui, specularity: f64, thresholds: (f64, f64), active: BasisKind) {
    ui.horizontal(|ui| {
        ui.label("specularity")
            .on_hover_text(gauge_tooltip(specularity, thresholds));
        // Badge and value right-aligned first, so they always fit; the bar takes the rest.
        ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
            ui.add_space(ui.spacing().scroll.bar_width);
            badge(ui, active);
            ui.label(format!("{specularity:.2}"))
                .on_hover_text(gauge_tooltip(specularity, thresholds));
            let width = (ui.available_width() - ui.spacing().item_spacing.x).clamp(40.0, 420.0);
            ui.with_layout(egui::Layout::left_to_right(egui::Align::Center), |ui| {
                bar(ui, width, specularity, thresholds, active);
            });
        });
    });
}

/// The gauge's bar, `width` points: log scale, fill to the value, decade ticks, thresholds.
fn bar(ui: &mut egui::Ui, width: f32, specularity: f64, thresholds: (f64, f64), active: BasisKind) {
    {
        let (rect, resp) = ui.allocate_exact_size(vec2(width, 22.0), egui::Sense::hover());
        let p = ui.painter_at(rect);
        let bar = rect.shrink2(vec2(0.0, 6.0));
        p.rect_filled(bar, 3.0, Color32::from_gray(45));
        let x_of = |v: f64| bar.left() + bar.width() * gauge_fraction(v) as f32;
        let fill = egui::Rect::from_min_max(bar.min, egui::pos2(x_of(specularity), bar.max.y));
        p.rect_filled(fill, 3.0, basis_color(active).gamma_multiply(0.8));
        // Decade ticks.
        for d in (LOG_RANGE.0 as i32)..=(LOG_RANGE.1 as i32) {
            let x = x_of(10f64.powi(d));
            p.line_segment(
                [egui::pos2(x, bar.bottom()), egui::pos2(x, rect.bottom())],
                Stroke::new(1.0, Color32::from_gray(110)),
            );
        }
        let (up, down) = thresholds;
        for (v, c) in [
            (up, basis_color(BasisKind::Full)),
            (down, basis_color(BasisKind::Soft)),
        ] {
            let x = x_of(v);
            p.line_segment(
                [egui::pos2(x, rect.top()), egui::pos2(x, rect.bottom())],
                Stroke::new(2.0, c),
            );
        }
        resp.on_hover_text(gauge_tooltip(specularity, thresholds));
    }
}

/// The active-basis badge.
pub fn badge(ui: &mut egui::Ui, active: BasisKind) {
    let text = egui::RichText::new(active.label().to_uppercase())
        .strong()
        .color(Color32::BLACK)
        .background_color(basis_color(active));
    ui.label(text).on_hover_text(match active {
        BasisKind::Full => {
            "Editing in the full PCA basis: a space built from all 100 measured materials, good \
             at glossy and metallic ones"
        }
        BasisKind::Soft => {
            "Editing in the soft PCA basis: a space built from the diffuse materials only, \
             which keeps matte materials' detail"
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_gauge_orders_values_and_spans_the_examples() {
        assert_eq!(gauge_fraction(1e-3), 0.0);
        assert_eq!(gauge_fraction(1e3), 1.0);
        assert!((gauge_fraction(1.0) - 0.5).abs() < 1e-12);
        // Chrome (≈ 600) and the thresholds (0.40 / 0.35) are far apart but both on the bar.
        let (c, up, down) = (
            gauge_fraction(598.6),
            gauge_fraction(0.4),
            gauge_fraction(0.35),
        );
        assert!(c < 1.0 && c > 0.9 && up > down && up - down > 0.005);
    }
}
