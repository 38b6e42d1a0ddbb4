//! The lit-sphere preview: GPU side in [`sphere`] (+ `sphere.wgsl`), environment maps in
//! [`envmap`], and the egui widget that places a sphere and turns drags into light directions.

pub mod envmap;
pub mod sphere;

use sphere::{Slot, SphereCallback, SphereUniforms};

/// The light direction (view space, towards the light) that puts the mirror highlight under the
/// pointer: the reflection of the view direction (0, 0, 1) about the sphere normal at `ndc`
/// (clamped to the rim outside the disc).
pub fn light_dir_for_highlight_at(ndc: [f32; 2]) -> [f32; 3] {
    let mut p = glam::Vec2::from(ndc);
    if p.length_squared() > 0.9999 {
        p = p.normalize_or_zero() * 0.99995;
    }
    let n = glam::Vec3::new(p.x, p.y, (1.0 - p.length_squared()).max(0.0).sqrt());
    let v = glam::Vec3::Z;
    let l = (2.0 * n.dot(v) * n - v).normalize_or(glam::Vec3::Z);
    [l.x, l.y, l.z]
}

/// Draw one sphere of `side` points; returns the response (drag sense) and the drag position in
/// the sphere's NDC (x right, y up) when the pointer is pressed on it.
pub fn sphere_widget(
    ui: &mut egui::Ui,
    side: f32,
    slot: Slot,
    uniforms: SphereUniforms,
    gpu_available: bool,
) -> (egui::Response, Option<[f32; 2]>) {
    let (rect, response) =
        ui.allocate_exact_size(egui::vec2(side, side), egui::Sense::click_and_drag());
    if gpu_available {
        ui.painter().add(egui_wgpu::Callback::new_paint_callback(
            rect,
            SphereCallback { slot, uniforms },
        ));
    } else {
        ui.painter()
            .rect_filled(rect, 4.0, egui::Color32::from_gray(20));
        ui.painter().text(
            rect.center(),
            egui::Align2::CENTER_CENTER,
            "preview needs the wgpu renderer",
            egui::FontId::proportional(12.0),
            egui::Color32::GRAY,
        );
    }
    let mut ndc = None;
    if (response.dragged() || response.clicked() || response.is_pointer_button_down_on())
        && let Some(pos) = response.interact_pointer_pos()
    {
        let half = rect.width() * 0.5;
        ndc = Some([
            (pos.x - rect.center().x) / half,
            -(pos.y - rect.center().y) / half,
        ]);
    }
    (response, ndc)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn highlight_follows_the_pointer() {
        // At the centre the light is behind the viewer.
        let l = light_dir_for_highlight_at([0.0, 0.0]);
        assert!((l[2] - 1.0).abs() < 1e-6);
        // Up-right on the sphere: the light comes from up-right, more grazing.
        let l = light_dir_for_highlight_at([0.5, 0.5]);
        assert!(l[0] > 0.0 && l[1] > 0.0 && (l[0] - l[1]).abs() < 1e-6);
        let len = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
        assert!((len - 1.0).abs() < 1e-5);
        // The half vector of that light and the view is the sphere normal there.
        let h = glam::Vec3::from(l) + glam::Vec3::Z;
        let h = h.normalize();
        assert!((h.x - 0.5).abs() < 1e-5 && (h.y - 0.5).abs() < 1e-5);
        // Outside the disc: clamped to the rim, still a unit vector.
        let l = light_dir_for_highlight_at([3.0, 0.0]);
        assert!(l.iter().all(|v| v.is_finite()));
    }
}
