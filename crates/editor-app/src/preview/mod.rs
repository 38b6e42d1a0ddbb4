//! The lit-sphere preview: GPU side in [`sphere`] (+ `sphere.wgsl`, whose structs [`uniforms`]
//! mirrors; layouts, pipelines and bind groups in `bindings`), environment maps in
//! [`envmap`] and how they light the sphere in [`env_light`], and the egui widget that places a sphere and turns drags into light directions.

mod bindings;
pub mod env_light;
pub mod envmap;
pub mod pathtrace;
pub mod sphere;
pub mod uniforms;

use sphere::{Slot, SphereCallback};
use uniforms::SphereUniforms;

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

/// How a sphere is drawn: by the GPU preview (its uniforms) or as a path-traced image.
#[derive(Clone, Debug)]
pub enum SphereImage {
    /// The GPU preview with these uniforms (boxed: they are 1.2 kB, a texture id 16 bytes).
    Gpu(Box<SphereUniforms>),
    /// A path-traced image (the texture of [`pathtrace::PathTracedPreview`]).
    Traced(egui::TextureId),
}

/// One slot drawn into `rect` (clipped to `clip`): its paint callback, its path-traced image, or
/// a placeholder when there is no GPU renderer.
fn paint_sphere(
    ui: &egui::Ui,
    rect: egui::Rect,
    clip: egui::Rect,
    slot: Slot,
    image: SphereImage,
    gpu_available: bool,
) {
    let uniforms = match image {
        SphereImage::Traced(texture) => {
            ui.painter().with_clip_rect(clip).image(
                texture,
                rect,
                egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
                egui::Color32::WHITE,
            );
            return;
        }
        SphereImage::Gpu(u) => *u,
    };
    if gpu_available {
        let size_px = (rect.width() * ui.ctx().pixels_per_point())
            .round()
            .max(1.0) as u32;
        ui.painter()
            .with_clip_rect(clip)
            .add(egui_wgpu::Callback::new_paint_callback(
                rect,
                SphereCallback {
                    slot,
                    uniforms,
                    size_px,
                },
            ));
    } else {
        let p = ui.painter().with_clip_rect(clip);
        p.rect_filled(rect, 4.0, egui::Color32::from_gray(20));
        p.text(
            rect.center(),
            egui::Align2::CENTER_CENTER,
            "preview needs the wgpu renderer",
            egui::FontId::proportional(12.0),
            egui::Color32::GRAY,
        );
    }
}

fn ndc_of(rect: egui::Rect, pos: egui::Pos2) -> [f32; 2] {
    let half = rect.width() * 0.5;
    [
        (pos.x - rect.center().x) / half,
        -(pos.y - rect.center().y) / half,
    ]
}

/// Draw one sphere of `side` points; returns the response (drag sense) and the drag position in
/// the sphere's NDC (x right, y up) when the pointer is pressed on it.
pub fn sphere_widget(
    ui: &mut egui::Ui,
    side: f32,
    slot: Slot,
    image: SphereImage,
    gpu_available: bool,
) -> (egui::Response, Option<[f32; 2]>) {
    let (rect, response) =
        ui.allocate_exact_size(egui::vec2(side, side), egui::Sense::click_and_drag());
    paint_sphere(ui, rect, rect, slot, image, gpu_available);
    let mut ndc = None;
    if (response.dragged() || response.clicked() || response.is_pointer_button_down_on())
        && let Some(pos) = response.interact_pointer_pos()
    {
        ndc = Some(ndc_of(rect, pos));
    }
    (response, ndc)
}

/// Points either side of the split line that grab it (instead of moving the light).
pub const SPLIT_GRAB: f32 = 8.0;

/// One sphere of `side` points split by a wipe at `split` (fraction of the width from the left):
/// the original (A) left of the line, the edited (B) right of it. Dragging near the line moves
/// it; dragging elsewhere gives the light position as [`sphere_widget`] does.
pub fn split_sphere_widget(
    ui: &mut egui::Ui,
    side: f32,
    images: [SphereImage; 2],
    split: &mut f32,
    gpu_available: bool,
) -> (egui::Response, Option<[f32; 2]>) {
    let (rect, response) =
        ui.allocate_exact_size(egui::vec2(side, side), egui::Sense::click_and_drag());
    *split = split.clamp(0.0, 1.0);
    let line_x = rect.left() + rect.width() * *split;
    let left = egui::Rect::from_min_max(rect.min, egui::pos2(line_x, rect.bottom()));
    let right = egui::Rect::from_min_max(egui::pos2(line_x, rect.top()), rect.max);
    let [a, b] = images;
    paint_sphere(ui, rect, left, Slot::Original, a, gpu_available);
    paint_sphere(ui, rect, right, Slot::Edited, b, gpu_available);
    let grab_id = response.id.with("split_grab");
    let near_line = |p: egui::Pos2| (p.x - line_x).abs() <= SPLIT_GRAB;
    let down = response.is_pointer_button_down_on() || response.dragged();
    if down
        && ui.input(|i| i.pointer.any_pressed())
        && let Some(p) = response.interact_pointer_pos()
    {
        ui.data_mut(|d| d.insert_temp(grab_id, near_line(p)));
    }
    let grabbing = down && ui.data(|d| d.get_temp::<bool>(grab_id).unwrap_or(false));
    let hovering_line = response.hover_pos().is_some_and(near_line);
    if grabbing || hovering_line {
        ui.ctx().set_cursor_icon(egui::CursorIcon::ResizeHorizontal);
    }
    let painter = ui.painter_at(rect);
    let stroke = egui::Stroke::new(
        if grabbing || hovering_line { 3.0 } else { 2.0 },
        egui::Color32::WHITE,
    );
    painter.line_segment(
        [
            egui::pos2(line_x, rect.top()),
            egui::pos2(line_x, rect.bottom()),
        ],
        stroke,
    );
    painter.circle(
        egui::pos2(line_x, rect.center().y),
        6.0,
        egui::Color32::from_gray(40),
        stroke,
    );
    let font = egui::FontId::proportional(12.0);
    painter.text(
        rect.left_top() + egui::vec2(4.0, 2.0),
        egui::Align2::LEFT_TOP,
        "A original",
        font.clone(),
        egui::Color32::WHITE,
    );
    painter.text(
        rect.right_top() + egui::vec2(-4.0, 2.0),
        egui::Align2::RIGHT_TOP,
        "B edited",
        font,
        egui::Color32::WHITE,
    );
    let mut ndc = None;
    if grabbing {
        if let Some(p) = response.interact_pointer_pos() {
            *split = ((p.x - rect.left()) / rect.width()).clamp(0.0, 1.0);
        }
    } else if (down || response.clicked())
        && let Some(pos) = response.interact_pointer_pos()
    {
        ndc = Some(ndc_of(rect, pos));
    }
    (response, ndc)
}

/// The key light's direction as the angles a user reads: θ from the viewing direction and φ
/// counter-clockwise from the right, degrees.
pub fn light_angles_deg(dir: [f32; 3]) -> (f32, f32) {
    let d = glam::Vec3::from(dir).normalize_or(glam::Vec3::Z);
    let theta = d.z.clamp(-1.0, 1.0).acos().to_degrees();
    let mut phi = d.y.atan2(d.x).to_degrees();
    if phi < 0.0 {
        phi += 360.0;
    }
    (theta, phi)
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
        // Readout: the default key light of brdf-core (θ 35°, φ 50° there) reads back.
        let (t, p) = light_angles_deg([0.0, 0.0, 1.0]);
        assert!(t.abs() < 1e-3, "{t} {p}");
        let d = [0.5f32.sqrt(), 0.0, 0.5f32.sqrt()];
        let (t, p) = light_angles_deg(d);
        assert!((t - 45.0).abs() < 1e-3 && p.abs() < 1e-3, "{t} {p}");
        let (_, p) = light_angles_deg([0.0, -0.5, 0.8]);
        assert!((p - 270.0).abs() < 1e-3, "{p}");
    }
}
