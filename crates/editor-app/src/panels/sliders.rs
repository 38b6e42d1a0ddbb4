//! The 14 attribute sliders (Table 1 order) showing the current predicted values. Dragging one
//! edits live; ctrl-click resets it to the loaded material's value (BRDF Explorer's convention).
//! On each rail a tick marks the loaded value; the column on the right shows the change since
//! loading (the drift a held edit leaves on the other attributes); a hollow ghost mark shows the
//! value an edit asked for when it stopped short, and hovering says why.

use super::Action;
use crate::backend::{ATTRIBUTE_COUNT, Attribute};

/// An edit that stopped short of where the slider was dragged.
#[derive(Clone, Debug, PartialEq)]
pub struct Shortfall {
    /// The attribute dragged.
    pub attribute: Attribute,
    /// The value asked for.
    pub requested: f64,
    /// The value reached.
    pub reached: f64,
    /// Why, in words.
    pub reason: String,
}

impl Shortfall {
    /// The hover sentence.
    pub fn sentence(&self) -> String {
        format!(
            "You asked for {:.2}; the edit stopped at {:.2}: {}.",
            self.requested, self.reached, self.reason
        )
    }
}

/// Smallest change since loading shown in the drift column.
pub const DRIFT_SHOWN: f64 = 0.005;

/// Text size of the change-since-loading column, points (egui's body text is 12.5).
pub const DRIFT_TEXT_SIZE: f32 = 13.0;

/// A plain-words description of an attribute (tooltips).
pub fn describe(a: Attribute) -> &'static str {
    match a {
        Attribute::Plastic => "How much it looks like plastic",
        Attribute::Rubber => "How much it looks like rubber",
        Attribute::Metallic => "How much it looks like metal",
        Attribute::Fabric => "How much it looks like cloth",
        Attribute::Ceramic => "How much it looks like ceramic or porcelain",
        Attribute::Soft => "How soft it looks to the touch",
        Attribute::Hard => "How hard it looks to the touch",
        Attribute::Matte => "How flat, free of shine, it looks",
        Attribute::Glossy => "How shiny it looks",
        Attribute::Bright => "How light (as opposed to dark) it looks",
        Attribute::Rough => "How rough its surface looks",
        Attribute::ReflectionStrength => "How strong its reflections of the surroundings are",
        Attribute::ReflectionSharpness => "How sharp (mirror-like) its reflections are",
        Attribute::ReflectionTint => "How much its reflections take on the material's colour",
    }
}

/// Spacing of the slider grid's columns, points.
const GRID_SPACING: [f32; 2] = [6.0, 3.0];

/// The width a slider row needs besides its rail, points: the round button, the value box, the
/// longest attribute label, the change column and their spacings, measured in `ui`'s fonts.
pub fn row_reserve(ui: &egui::Ui) -> f32 {
    let body = egui::TextStyle::Body.resolve(ui.style());
    let width = |text: &str, font: egui::FontId| {
        ui.painter()
            .layout_no_wrap(text.to_owned(), font, egui::Color32::WHITE)
            .size()
            .x
    };
    let label = Attribute::ALL
        .iter()
        .map(|a| width(a.label(), body.clone()))
        .fold(0.0, f32::max);
    let drift = width("+0.00", egui::FontId::monospace(DRIFT_TEXT_SIZE));
    let sp = ui.spacing();
    let radio = sp.icon_width + sp.icon_spacing;
    // Inside the slider widget: rail, spacing, value box, spacing, label.
    let value = sp.interact_size.x + 2.0 * sp.item_spacing.x;
    radio + value + label + drift + 2.0 * GRID_SPACING[0]
}

/// What the sliders show.
pub struct SliderInputs<'a> {
    /// Current predictions.
    pub values: &'a [f64; ATTRIBUTE_COUNT],
    /// The loaded material's.
    pub original: &'a [f64; ATTRIBUTE_COUNT],
    /// False while no editing backend is ready.
    pub enabled: bool,
    /// The last edit, when it stopped short.
    pub shortfall: Option<&'a Shortfall>,
}

/// Draw the sliders. `selected` is the attribute shown in the slice views.
pub fn sliders(ui: &mut egui::Ui, inputs: &SliderInputs<'_>, selected: &mut usize) -> Vec<Action> {
    let mut actions = Vec::new();
    let ctrl = ui.input(|i| i.modifiers.ctrl || i.modifiers.command);
    let (values, original) = (inputs.values, inputs.original);
    egui::Grid::new("attribute_sliders")
        .num_columns(3)
        .spacing(GRID_SPACING)
        .show(ui, |ui| {
            for attr in Attribute::ALL {
                let i = attr.index();
                if ui
                    .radio(*selected == i, "")
                    .on_hover_text(format!("Show {} in the slice views", attr.label()))
                    .clicked()
                {
                    *selected = i;
                }
                let mut v = values[i];
                let resp = ui.add_enabled(
                    inputs.enabled,
                    // No fixed decimals: egui would round the predicted value on every pass the
                    // slider is focused and report a change, re-running the edit each frame.
                    egui::Slider::new(&mut v, 0.0..=1.0)
                        .custom_formatter(|x, _| format!("{x:.2}"))
                        .text(attr.label()),
                );
                let slider_w = ui.spacing().slider_width;
                let rail = egui::Rect::from_min_size(
                    resp.rect.min,
                    egui::vec2(slider_w, resp.rect.height()),
                );
                let handle_r = rail.height() / 2.5;
                let x_of = |t: f64| {
                    rail.left()
                        + handle_r
                        + (rail.width() - 2.0 * handle_r) * t.clamp(0.0, 1.0) as f32
                };
                // The loaded material's value, as a tick on the rail.
                let x = x_of(original[i]);
                ui.painter().line_segment(
                    [
                        egui::pos2(x, rail.bottom() - 4.0),
                        egui::pos2(x, rail.bottom()),
                    ],
                    egui::Stroke::new(2.0, egui::Color32::from_gray(200)),
                );
                let short = inputs
                    .shortfall
                    .filter(|s| s.attribute == attr && inputs.enabled);
                if let Some(s) = short {
                    ui.painter().circle_stroke(
                        egui::pos2(x_of(s.requested), rail.center().y),
                        handle_r,
                        egui::Stroke::new(1.5, super::status::WARN),
                    );
                }
                let mut tip = format!(
                    "{}. Loaded value {:.2} (grey tick). Ctrl+click: back to it.",
                    describe(attr),
                    original[i]
                );
                if let Some(s) = short {
                    tip = format!("{}\n{tip}", s.sentence());
                }
                let resp = resp.on_hover_text(tip);
                let drift = values[i] - original[i];
                // Full-size monospace digits in the body text colour, so the column reads at a
                // glance and its signs line up.
                let drift_label = if drift.abs() >= DRIFT_SHOWN && inputs.enabled {
                    egui::RichText::new(format!("{drift:+.2}"))
                        .monospace()
                        .size(DRIFT_TEXT_SIZE)
                        .color(if short.is_some() {
                            super::status::WARN
                        } else {
                            ui.visuals().text_color()
                        })
                } else {
                    egui::RichText::new("")
                };
                ui.label(drift_label)
                    .on_hover_text("Change since the material was loaded");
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
