//! The preview panel: the spheres (side by side, or one split by a draggable wipe), light
//! readout and reset, exposure and the environment controls. Dragging on a sphere moves the key
//! light so the highlight follows the pointer.

use super::Action;
use crate::preview::sphere::Slot;
use crate::preview::uniforms::SphereUniforms;
use crate::preview::{
    light_angles_deg, light_dir_for_highlight_at, sphere_widget, split_sphere_widget,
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
    /// The path-traced image to show for the edited sphere (when that view is on and an
    /// estimate exists).
    pub path_traced: Option<PathTracedView>,
}

/// The path-traced image of the edited sphere.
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

/// The path-traced image in a `side`-point square that, like a sphere, moves the light when
/// dragged.
fn path_traced_widget(
    ui: &mut egui::Ui,
    side: f32,
    view: &PathTracedView,
) -> (egui::Response, Option<[f32; 2]>) {
    let (rect, response) =
        ui.allocate_exact_size(egui::vec2(side, side), egui::Sense::click_and_drag());
    ui.painter().image(
        view.texture,
        rect,
        egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
        egui::Color32::WHITE,
    );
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
    match s.compare {
        CompareMode::SideBySide => {
            ui.horizontal(|ui| {
                for (slot, label, tip) in [
                    (Slot::Original, "A original", "The material as loaded"),
                    (Slot::Edited, "B edited", "The material after your edits"),
                ] {
                    ui.vertical(|ui| {
                        let traced = inputs.path_traced.filter(|_| slot == Slot::Edited);
                        let (r, ndc) = match &traced {
                            Some(v) => path_traced_widget(ui, side, v),
                            None => sphere_widget(
                                ui,
                                side,
                                slot,
                                inputs.uniforms[slot as usize],
                                inputs.gpu,
                            ),
                        };
                        rects.push(r.rect);
                        r.on_hover_text(format!("{tip}. Drag to move the light."));
                        drag = drag.or(ndc);
                        match traced {
                            Some(v) => {
                                let state = if v.stale {
                                    "waiting for the drag to end"
                                } else if v.refining {
                                    "refining"
                                } else {
                                    "done"
                                };
                                ui.label(format!("{label}, path traced: {} spp, {state}", v.spp))
                                    .on_hover_text(
                                        "Monte Carlo rendering on the CPU (importance sampling                                          of the table and of the environment), refined in the                                          background while you are not dragging",
                                    );
                            }
                            None => {
                                ui.label(label);
                            }
                        }
                    });
                }
            });
        }
        CompareMode::Split => {
            let (r, ndc) = split_sphere_widget(ui, side, inputs.uniforms, &mut s.split, inputs.gpu);
            rects.push(r.rect);
            r.on_hover_text(
                "Left of the line: original (A); right: edited (B). Drag the line to wipe, \
                 drag elsewhere to move the light.",
            );
            drag = ndc;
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
                "Show the edited sphere (B) rendered by Monte Carlo path tracing on the CPU, which \
             sharpens in the background while you are not dragging (side by side view)",
            );
        ui.checkbox(&mut s.env_enabled, "environment")
            .on_hover_text(
                "Light the spheres with a whole sky (all directions, not just the key light) and \
             show it behind them. The picture sharpens over a second or so after each change.",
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
            ui.label("sky EXR").on_hover_text(
                "An OpenEXR lat-long (equirectangular) environment; empty for the built-in sky",
            );
            let r = ui.add(
                egui::TextEdit::singleline(env_text)
                    .hint_text("built-in sky")
                    .desired_width(200.0),
            );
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
