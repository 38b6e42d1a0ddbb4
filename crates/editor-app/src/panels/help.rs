//! The help overlay (F1 or ?): shortcuts, every control and what each view shows, in plain
//! words; and the keyboard shortcuts themselves, as actions.

use super::Action;

/// Keyboard and mouse shortcuts, `(keys, what they do)`.
pub const SHORTCUTS: [(&str, &str); 11] = [
    ("F1 or ?", "show or hide this help"),
    ("Ctrl+Z", "undo the last edit"),
    ("Ctrl+Shift+Z", "redo"),
    ("Ctrl+S", "save the edited material to the Save MERL path"),
    (
        "Ctrl+click a slider",
        "put that attribute back to the loaded value",
    ),
    ("W", "switch between side by side and the split (wipe) view"),
    (
        "drag the split line",
        "move the wipe between original (A) and edited (B)",
    ),
    (
        "drag on a sphere",
        "move the key light (the highlight follows the pointer)",
    ),
    ("L", "put the light back where it starts"),
    (
        "click a slice",
        "move the material to that point of the PCA space",
    ),
    ("Esc", "close this help"),
];

/// What the views show, `(view, explanation)`.
pub const VIEWS: [(&str, &str); 5] = [
    (
        "Sliders",
        "14 perceptual attributes predicted from the material (0 = not at all, 1 = very). \
         The grey tick is the loaded value, the number on the right the change since loading. \
         A hollow mark is where you asked an edit to go when it stopped short; hover the \
         slider for why. The round button left of a slider shows that attribute in the slices.",
    ),
    (
        "Specularity",
        "How glossy the material is (log scale). Above the orange mark it switches to the \
         full PCA basis (built from all materials), below the blue one back to the soft \
         basis (built from diffuse materials only), which represents matte materials better. \
         The badge (FULL PCA or SOFT PCA) names the basis the edits work in now.",
    ),
    (
        "Slices",
        "The selected attribute over a plane of each PCA space through the current material: \
         colours from low (blue) to high (red). White line: the edge of the measured \
         materials in that plane; dashed: their extent seen from above; blue path: the last \
         edit; magenta squares: basis switches. The x axis and y axis menus pick the plane.",
    ),
    (
        "Lobe plot",
        "How much light the material reflects in the plane of incidence for light arriving at \
         θi, original (dashed) and edited: the peak is the highlight, the floor the diffuse \
         colour. The θi (°) slider moves the light; the scale menu picks linear, log, or auto \
         (log when a linear plot would flatten a curve).",
    ),
    (
        "Status bar",
        "What the editor is doing (loading, training) and the message of your last action; \
         × dismisses it. \"details\" shows the editing backend and frame and edit timings.",
    ),
];

/// Every control of the preview, the toolbar and the panels, `(control, what it does)`.
pub const CONTROLS: [(&str, &str); 19] = [
    (
        "A original, B edited",
        "The material as loaded (A) and after your edits (B), rendered the same way under the \
         same light.",
    ),
    (
        "side by side, split",
        "A and B next to each other, or one sphere with A left and B right of a line you drag \
         (W switches).",
    ),
    (
        "light θ φ, reset light",
        "The key light's direction (θ from your view, φ around it); drag on a sphere to move \
         it, reset light (L) puts it back.",
    ),
    (
        "exposure (EV)",
        "Brightness of the preview in photographic stops: +1 doubles it. It changes the \
         picture only, not the material.",
    ),
    (
        "fill light",
        "A dim second light from the opposite side, so the shadowed half is not black.",
    ),
    (
        "environment",
        "Light both spheres with a whole sky (every direction, not only the key light) and \
         show it behind them. A smooth low-resolution picture comes first and sharpens within \
         a second or so.",
    ),
    (
        "strength",
        "How bright the environment's light is (a multiplier; 1 is the map as stored).",
    ),
    (
        "sky EXR",
        "An OpenEXR lat-long (equirectangular) environment map to light with; press Enter to \
         load it, leave it empty for the built-in sky.",
    ),
    (
        "path traced",
        "Render A and B by Monte Carlo path tracing on the CPU, the reference the preview is \
         checked against; it refines in the background while you are not dragging.",
    ),
    (
        "hold other attributes, weight",
        "While you drag one slider the others are pulled back towards their values at the \
         start of the drag; the weight sets how strongly (0 = free, 1 = strongly). A strong \
         hold can stop the dragged attribute short.",
    ),
    (
        "pin (the padlock beside each slider)",
        "Holds that attribute firmly while you edit the others (\"glossier, not metallic\"): \
         it moves by little, and an edit that could only go on by moving it stops and says \
         so. Dragging a pinned slider still moves it.",
    ),
    (
        "keep body colour, keep class",
        "On by default. Keep body colour: edits keep the colour away from the highlight \
         (lightness and hue), so a glossier fabric is the same fabric with a highlight; bright, \
         metallic and tint of reflections may always change it. Keep class: glossy, strength \
         and sharpness of reflections do not turn a non-metal into a metal. An edit that stops \
         for either says so; untick to go on.",
    ),
    (
        "Undo, Redo, Reset all",
        "Step back or forward through your edits; Reset all returns to the material as \
         loaded, and Redo brings the edits back.",
    ),
    (
        "Save MERL, Save",
        "The file Save writes (a MERL .binary). When it already exists the editor asks \
         whether to replace it or save under the next free numbered name.",
    ),
    (
        "overwrite input",
        "Allow saving over the file the material was opened from (off: that file is never \
         written).",
    ),
    (
        "Render, PNG, EXR",
        "Write a 512×512 picture of the edited sphere with the current lights: PNG (sRGB) or \
         EXR (linear, HDR). The field is the path without its extension.",
    ),
    (
        "filter by name",
        "Show only the materials whose name contains the text.",
    ),
    (
        "path/to/material.binary, Open",
        "Open a MERL .binary file of your own.",
    ),
    ("Help", "This page (F1 or ?)."),
];

/// The actions of this frame's keyboard shortcuts (those of [`SHORTCUTS`]; plain keys only
/// when no text field has the keyboard).
pub fn shortcuts(ctx: &egui::Context) -> Vec<Action> {
    use egui::{Key, KeyboardShortcut, Modifiers};
    let mut out = Vec::new();
    let redo = KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    let undo = KeyboardShortcut::new(Modifiers::COMMAND, Key::Z);
    let save = KeyboardShortcut::new(Modifiers::COMMAND, Key::S);
    if ctx.input_mut(|i| i.consume_shortcut(&redo)) {
        out.push(Action::Redo);
    } else if ctx.input_mut(|i| i.consume_shortcut(&undo)) {
        out.push(Action::Undo);
    }
    if ctx.input_mut(|i| i.consume_shortcut(&save)) {
        out.push(Action::Save);
    }
    if ctx.input(|i| i.key_pressed(Key::F1)) {
        out.push(Action::ToggleHelp);
    }
    // Plain keys only when no text field has the keyboard.
    if !ctx.egui_wants_keyboard_input() {
        let plain =
            |k: Key| ctx.input(|i| i.key_pressed(k) && !i.modifiers.ctrl && !i.modifiers.command);
        let question = ctx.input(|i| {
            i.events
                .iter()
                .any(|e| matches!(e, egui::Event::Text(t) if t == "?"))
        });
        if question {
            out.push(Action::ToggleHelp);
        }
        if plain(Key::W) {
            out.push(Action::ToggleSplit);
        }
        if plain(Key::L) {
            out.push(Action::ResetLight);
        }
    }
    out
}

/// Draw the overlay while `open`.
pub fn help_window(ctx: &egui::Context, open: &mut bool) {
    if !*open {
        return;
    }
    if ctx.input(|i| i.key_pressed(egui::Key::Escape)) {
        *open = false;
        return;
    }
    let max_h = (ctx.content_rect().height() - 80.0).max(200.0);
    egui::Window::new("Help")
        .open(open)
        .collapsible(false)
        .resizable(false)
        .anchor(egui::Align2::CENTER_CENTER, egui::vec2(0.0, 0.0))
        .default_width(620.0)
        .show(ctx, |ui| {
            egui::ScrollArea::vertical()
                .max_height(max_h)
                .show(ui, help_contents);
        });
}

fn help_table(ui: &mut egui::Ui, id: &str, rows: &[(&str, &str)]) {
    egui::Grid::new(id)
        .num_columns(2)
        .spacing([16.0, 4.0])
        .striped(true)
        .show(ui, |ui| {
            for (k, what) in rows {
                ui.label(egui::RichText::new(*k).strong());
                ui.add(egui::Label::new(*what).wrap());
                ui.end_row();
            }
        });
}

fn help_contents(ui: &mut egui::Ui) {
    ui.set_max_width(600.0);
    ui.heading("Shortcuts");
    help_table(ui, "help_shortcuts", &SHORTCUTS);
    ui.separator();
    ui.heading("Controls");
    help_table(ui, "help_controls", &CONTROLS);
    ui.separator();
    ui.heading("What you see");
    help_table(ui, "help_views", &VIEWS);
}
