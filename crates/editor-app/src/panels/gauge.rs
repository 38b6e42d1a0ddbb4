//! The specularity gauge (both hysteresis thresholds marked) and the active-basis badge.

use crate::backend::BasisKind;
use egui::{Color32, Stroke, vec2};

/// Badge colour of a basis.
pub fn basis_color(b: BasisKind) -> Color32 {
    match b {
        BasisKind::Full => Color32::from_rgb(230, 140, 40),
        BasisKind::Soft => Color32::from_rgb(70, 150, 230),
    }
}

/// Draw the gauge: a 0..1 bar with the current specularity, the up threshold (soft → full) and the
/// down threshold (full → soft), then the badge.
pub fn gauge(ui: &mut egui::Ui, specularity: f64, thresholds: (f64, f64), active: BasisKind) {
    ui.horizontal(|ui| {
        ui.label("specularity");
        let width = 220.0;
        let (rect, resp) = ui.allocate_exact_size(vec2(width, 22.0), egui::Sense::hover());
        let p = ui.painter_at(rect);
        let bar = rect.shrink2(vec2(0.0, 5.0));
        p.rect_filled(bar, 3.0, Color32::from_gray(45));
        let x_of = |v: f64| bar.left() + bar.width() * v.clamp(0.0, 1.0) as f32;
        let s = specularity.clamp(0.0, 1.0);
        let fill = egui::Rect::from_min_max(bar.min, egui::pos2(x_of(s), bar.max.y));
        p.rect_filled(fill, 3.0, basis_color(active).gamma_multiply(0.8));
        let (up, down) = thresholds;
        for (v, c) in [(up, basis_color(BasisKind::Full)), (down, basis_color(BasisKind::Soft))] {
            let x = x_of(v);
            p.line_segment([egui::pos2(x, rect.top()), egui::pos2(x, rect.bottom())], Stroke::new(2.0, c));
        }
        resp.on_hover_text(format!(
            "specularity {specularity:.3}; switches soft → full above {up:.2}, full → soft below {down:.2}"
        ));
        ui.label(format!("{specularity:.2}"));
        badge(ui, active);
    });
}

/// The active-basis badge.
pub fn badge(ui: &mut egui::Ui, active: BasisKind) {
    let text = egui::RichText::new(active.label().to_uppercase())
        .strong()
        .color(Color32::BLACK)
        .background_color(basis_color(active));
    ui.label(text);
}
