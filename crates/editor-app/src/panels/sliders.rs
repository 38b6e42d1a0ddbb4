//! The 14 attribute sliders (Table 1 order) showing the current predicted values. Dragging one
//! edits live; ctrl-click resets it to the loaded material's value (BRDF Explorer's convention).
//! On each rail a tick marks the loaded value; the column on the right shows the change since
//! loading (the drift a held edit leaves on the other attributes); a hollow ghost mark shows the
//! value an edit asked for when it stopped short, and hovering says why.

use super::Action;
use softpca::Attribute;
use softpca_perceptual::attributes::ATTRIBUTE_COUNT;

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

/// Side of the pin toggle (a drawn padlock), points.
const PIN_SIDE: f32 = 18.0;

/// The pin toggle of a slider: a padlock, closed and highlighted when pinned, open and faint
/// when free. Drawn, so it needs no emoji font; named "pin {attribute}" for screen readers.
fn pin_toggle(ui: &mut egui::Ui, pinned: bool, enabled: bool, attr: Attribute) -> egui::Response {
    let sense = if enabled {
        egui::Sense::click()
    } else {
        egui::Sense::hover()
    };
    let (rect, resp) = ui.allocate_exact_size(egui::vec2(PIN_SIDE, PIN_SIDE), sense);
    resp.widget_info(|| {
        egui::WidgetInfo::selected(
            egui::Role::CheckBox,
            enabled,
            pinned,
            format!("pin {}", attr.label()),
        )
    });
    if ui.is_rect_visible(rect) {
        let v = ui.visuals();
        let colour = if !enabled {
            v.weak_text_color().gamma_multiply(0.5)
        } else if pinned {
            v.selection.stroke.color
        } else if resp.hovered() {
            v.text_color()
        } else {
            v.weak_text_color()
        };
        if pinned && enabled {
            ui.painter()
                .rect_filled(rect, 3.0, v.selection.bg_fill.gamma_multiply(0.6));
        }
        paint_padlock(ui.painter(), rect.shrink(3.0), pinned, colour);
    }
    resp
}

/// A padlock in `r`: the body in the lower half, the shackle above; open, the shackle is
/// lifted and only its left leg reaches the body.
fn paint_padlock(p: &egui::Painter, r: egui::Rect, closed: bool, colour: egui::Color32) {
    let body = egui::Rect::from_min_max(egui::pos2(r.left(), r.center().y - 1.0), r.max);
    p.rect_filled(body, 1.5, colour);
    let (x0, x1) = (r.left() + 2.0, r.right() - 2.0);
    let lift = if closed { 0.0 } else { 3.0 };
    let (cx, rad) = ((x0 + x1) / 2.0, (x1 - x0) / 2.0);
    let arc_y = r.top() + 1.0 - lift + rad;
    let mut pts = vec![egui::pos2(x0, body.top())];
    for k in 0..=8 {
        let a = std::f32::consts::PI * (1.0 - k as f32 / 8.0);
        pts.push(egui::pos2(cx + rad * a.cos(), arc_y - rad * a.sin()));
    }
    if closed {
        pts.push(egui::pos2(x1, body.top()));
    }
    p.add(egui::Shape::line(pts, egui::Stroke::new(1.5, colour)));
}

/// Spacing of the slider grid's columns, points.
const GRID_SPACING: [f32; 2] = [6.0, 3.0];

/// The width a slider row needs besides its rail, points: the round button, the pin, the value
/// box, the longest attribute label, the change column and their spacings, measured in `ui`'s
/// fonts.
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
    let pin = PIN_SIDE + GRID_SPACING[0];
    let radio = sp.icon_width + sp.icon_spacing;
    // Inside the slider widget: rail, spacing, value box, spacing, label.
    let value = sp.interact_size.x + 2.0 * sp.item_spacing.x;
    radio + pin + value + label + drift + 2.0 * GRID_SPACING[0]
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

/// Draw the sliders. `selected` is the attribute shown in the slice views; `pinned` the sliders
/// whose pin (lock) is on: edits of the others hold them firmly.
pub fn sliders(
    ui: &mut egui::Ui,
    inputs: &SliderInputs<'_>,
    selected: &mut usize,
    pinned: &mut [bool; ATTRIBUTE_COUNT],
) -> Vec<Action> {
    let mut actions = Vec::new();
    let ctrl = ui.input(|i| i.modifiers.ctrl || i.modifiers.command);
    let (values, original) = (inputs.values, inputs.original);
    egui::Grid::new("attribute_sliders")
        .num_columns(4)
        // Columns as wide as their widgets (egui's default minimum is a button's width).
        .min_col_width(0.0)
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
                let pin_tip = if pinned[i] {
                    format!(
                        "{} is pinned: edits of the other sliders keep it where it is, and stop \
                         (saying so) where they could only go on by moving it. Click to unpin.",
                        attr.label()
                    )
                } else {
                    format!(
                        "Pin {}: edits of the other sliders keep it where it is (\"glossier, \
                         not metallic\"). Dragging it still moves it.",
                        attr.label()
                    )
                };
                if pin_toggle(ui, pinned[i], inputs.enabled, attr)
                    .on_hover_text(pin_tip)
                    .clicked()
                {
                    pinned[i] = !pinned[i];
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
