//! The preview panel: the spheres (side by side, or one split by a draggable wipe), light
//! readout and reset, exposure and the environment controls. Dragging on a sphere moves the key
//! light so the highlight follows the pointer.

use super::Action;
use crate::preview::sphere::Slot;
use crate::preview::uniforms::SphereUniforms;
use crate::preview::{
    SphereImage, light_angles_deg, light_dir_for_highlight_at, sphere_widget, split_sphere_widget,
};
use crate::state::{CompareMode, UiState};

/// What the preview panel draws with.
pub struct PreviewInputs {
    /// Uniforms of the original (A) and edited (B) slots.
    pub uniforms: [SphereUniforms; 2],
    /// A wgpu renderer exists.
    pub gpu: bool,
    /// Sphere side, points.
    pub side: f32,
    /// The environment is still being refined (more samples on the next frames).
    pub refining: bool,
    /// The path-traced images of A and B (when that view is on and both have an estimate).
    pub path_traced: Option<[PathTracedView; 2]>,
}

/// The path-traced image of one sphere.
#[derive(Clone, Copy, Debug)]
pub struct PathTracedView {
    /// Its texture.
    pub texture: egui::TextureId,
    /// Environment samples per pixel so far.
    pub spp: usize,
    /// More samples are coming.
    pub refining: bool,
    /// It shows an earlier state (the scene changed; it restarts when the pointer is released).
    pub stale: bool,
}

/// The caption of a sphere: its name and, path traced, the samples so far ("…" while more are
/// coming); truncated to the sphere's width so A and B keep their places.
fn caption(ui: &mut egui::Ui, label: &str, traced: Option<&PathTracedView>) {
    let Some(v) = traced else {
        ui.add(egui::Label::new(label).truncate());
        return;
    };
    let state = if v.stale {
        " (waiting for the drag to end)"
    } else if v.refining {
        "…"
    } else {
        ""
    };
    ui.add(egui::Label::new(format!("{label} · {} spp{state}", v.spp)).truncate())
        .on_hover_text(format!(
            "Path traced: Monte Carlo rendering on the CPU (importance sampling of the table and \
             of the environment), {} samples per pixel so far{}; refined in the background \
             while you are not dragging",
            v.spp,
            if v.refining { ", more coming" } else { "" }
        ));
}

/// Draw the preview panel; `env_text` is the environment path field's text. Returns the actions
/// and where the spheres were drawn.
pub fn preview_panel(
    ui: &mut egui::Ui,
    inputs: &PreviewInputs,
    s: &mut UiState,
    env_text: &mut String,
) -> (Vec<Action>, Vec<egui::Rect>) {
    let mut actions = Vec::new();
    let mut rects = Vec::new();
    let side = inputs.side;
    let mut drag = None;
    let images: [SphereImage; 2] = Slot::ALL.map(|slot| match &inputs.path_traced {
        Some(v) => SphereImage::Traced(v[slot as usize].texture),
        None => SphereImage::Gpu(Box::new(inputs.uniforms[slot as usize])),
    });
    match s.compare {
        CompareMode::SideBySide => {
            ui.horizontal(|ui| {
                for (slot, label, tip) in [
                    (Slot::Original, "A original", "The material as loaded"),
                    (Slot::Edited, "B edited", "The material after your edits"),
                ] {
                    ui.vertical(|ui| {
                        ui.set_max_width(side);
                        let k = slot as usize;
                        let (r, ndc) = sphere_widget(ui, side, slot, images[k].clone(), inputs.gpu);
                        rects.push(r.rect);
                        r.on_hover_text(format!("{tip}. Drag to move the light."));
                        drag = drag.or(ndc);
                        caption(ui, label, inputs.path_traced.as_ref().map(|v| &v[k]));
                    });
                }
            });
        }
        CompareMode::Split => {
            let (r, ndc) = split_sphere_widget(ui, side, images, &mut s.split, inputs.gpu);
            rects.push(r.rect);
            r.on_hover_text(
                "Left of the line: original (A); right: edited (B). Drag the line to wipe, \
                 drag elsewhere to move the light.",
            );
            drag = ndc;
            if let Some(v) = &inputs.path_traced {
                ui.horizontal(|ui| {
                    ui.set_max_width(side);
                    caption(ui, "A", Some(&v[0]));
                    caption(ui, "B", Some(&v[1]));
                });
            }
        }
    }
    if let Some(ndc) = drag {
        s.light_dir = light_dir_for_highlight_at(ndc);
    }
    ui.horizontal_wrapped(|ui| {
        ui.selectable_value(&mut s.compare, CompareMode::SideBySide, "side by side")
            .on_hover_text("Original and edited next to each other (W switches)");
        ui.selectable_value(&mut s.compare, CompareMode::Split, "split")
            .on_hover_text("One sphere, original left and edited right of a draggable line (W)");
        let (theta, phi) = light_angles_deg(s.light_dir);
        ui.label(format!("light θ {theta:.0}° φ {phi:.0}°"))
            .on_hover_text(
                "Direction of the key light: θ from your viewing direction, φ around it from the \
             right. Drag on a sphere to move it.",
            );
        if ui
            .small_button("reset light")
            .on_hover_text("Put the key light back where it starts (L)")
            .clicked()
        {
            actions.push(Action::ResetLight);
        }
    });
    ui.horizontal_wrapped(|ui| {
        ui.add(egui::Slider::new(&mut s.exposure_ev, -6.0..=6.0).text("exposure (EV)"))
            .on_hover_text("Brightness of the preview in photographic stops (+1 doubles it)");
        ui.checkbox(&mut s.fill_light, "fill light")
            .on_hover_text("Add a dim second light from the opposite side");
    });
    ui.horizontal_wrapped(|ui| {
        ui.checkbox(&mut s.path_traced, "path traced")
            .on_hover_text(
                "Render both spheres (A and B) by Monte Carlo path tracing on the CPU, which \
             sharpens in the background while you are not dragging",
            );
        ui.checkbox(&mut s.env_enabled, "environment")
            .on_hover_text(
                "Light the spheres with a whole sky (all directions, not just the key light) and \
             show it behind them. A smooth low-resolution picture comes at once and sharpens over \
             a second or so after each change.",
            );
        if s.env_enabled {
            ui.add(egui::Slider::new(&mut s.env_intensity, 0.0..=4.0).text("strength"))
                .on_hover_text("Multiplier of the environment's light");
            if inputs.refining {
                ui.spinner()
                    .on_hover_text("refining the environment lighting");
            }
        }
    });
    if s.env_enabled {
        ui.horizontal(|ui| {
            let l = ui.label("sky EXR").on_hover_text(
                "An OpenEXR lat-long (equirectangular) environment; empty for the built-in sky",
            );
            let r = ui
                .add(
                    egui::TextEdit::singleline(env_text)
                        .hint_text("built-in sky")
                        .desired_width(200.0),
                )
                .labelled_by(l.id);
            let r = r.on_hover_text("Path of an .exr environment; press Enter to load it");
            if r.lost_focus()
                && ui.input(|i| i.key_pressed(egui::Key::Enter))
                && !env_text.trim().is_empty()
            {
                actions.push(Action::LoadEnvironment(env_text.trim().into()));
            }
        });
    }
    (actions, rects)
}
