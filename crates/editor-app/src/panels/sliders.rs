//! The 14 attribute sliders (Table 1 order) showing the current predicted values. Dragging one
//! edits live; ctrl-click resets it to the loaded material's value (BRDF Explorer's convention);
//! a marker shows the original value.

use super::Action;
use crate::backend::{ATTRIBUTE_COUNT, Attribute};

/// Draw the sliders. `values` are the current predictions, `original` the loaded material's.
/// `enabled` is false while no editing backend is ready.
pub fn sliders(
    ui: &mut egui::Ui,
    values: &[f64; ATTRIBUTE_COUNT],
    original: &[f64; ATTRIBUTE_COUNT],
    enabled: bool,
    selected: &mut usize,
) -> Vec<Action> {
    let mut actions = Vec::new();
    let ctrl = ui.input(|i| i.modifiers.ctrl || i.modifiers.command);
    egui::Grid::new("attribute_sliders")
        .num_columns(2)
        .spacing([6.0, 3.0])
        .show(ui, |ui| {
            for attr in Attribute::ALL {
                let i = attr.index();
                if ui
                    .radio(*selected == i, "")
                    .on_hover_text(format!("show {} in the slice views", attr.label()))
                    .clicked()
                {
                    *selected = i;
                }
                let mut v = values[i];
                let resp = ui.add_enabled(
                    enabled,
                    // No fixed decimals: egui would round the predicted value on every pass the
                    // slider is focused and report a change, re-running the edit each frame.
                    egui::Slider::new(&mut v, 0.0..=1.0)
                        .custom_formatter(|x, _| format!("{x:.2}"))
                        .text(attr.label()),
                );
                // The loaded material's value, as a tick on the slider's rail.
                let rail = resp.rect;
                let handle_w = ui.spacing().slider_width;
                let x = rail.left() + handle_w * original[i].clamp(0.0, 1.0) as f32;
                if x <= rail.right() {
                    ui.painter().line_segment(
                        [
                            egui::pos2(x, rail.bottom() - 3.0),
                            egui::pos2(x, rail.bottom()),
                        ],
                        egui::Stroke::new(2.0, egui::Color32::from_gray(200)),
                    );
                }
                if ctrl && (resp.clicked() || resp.drag_started()) {
                    actions.push(Action::Reset(attr));
                    *selected = i;
                } else if !ctrl {
                    if resp.drag_started() {
                        actions.push(Action::BeginGesture);
                        *selected = i;
                    }
                    if resp.changed() && (v - values[i]).abs() > 1e-9 {
                        actions.push(Action::Edit {
                            attribute: attr,
                            target: v,
                        });
                    }
                    if resp.drag_stopped() {
                        actions.push(Action::EndGesture);
                    }
                }
                ui.end_row();
            }
        });
    actions
}
