//! The help overlay (F1 or ?): shortcuts and what each view shows, in plain words; and the
//! keyboard shortcuts themselves, as actions.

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
         slider for why.",
    ),
    (
        "Hold other attributes",
        "While you drag one slider the others are pulled back towards their values at the \
         start of the drag. The weight sets how strongly (0 = free, 1 = strongly); a strong \
         hold can stop the dragged attribute short.",
    ),
    (
        "Specularity",
        "How glossy the material is (log scale). Above the orange mark it switches to the \
         full PCA basis (built from all materials), below the blue one back to the soft \
         basis (built from diffuse materials only), which represents matte materials better.",
    ),
    (
        "Slices",
        "The selected attribute over a plane of each PCA space through the current material: \
         colours from low (blue) to high (red). White line: the edge of the measured \
         materials in that plane; dashed: their extent seen from above; blue path: the last \
         edit; magenta squares: basis switches.",
    ),
    (
        "Lobe plot",
        "How much light the material reflects in the plane of incidence for light arriving at \
         θi, original (dashed) and edited: the peak is the highlight, the floor the diffuse \
         colour.",
    ),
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
    egui::Window::new("Help")
        .open(open)
        .collapsible(false)
        .resizable(false)
        .anchor(egui::Align2::CENTER_CENTER, egui::vec2(0.0, 0.0))
        .default_width(560.0)
        .show(ctx, |ui| {
            ui.heading("Shortcuts");
            egui::Grid::new("help_shortcuts")
                .num_columns(2)
                .spacing([16.0, 4.0])
                .show(ui, |ui| {
                    for (k, what) in SHORTCUTS {
                        ui.label(egui::RichText::new(k).strong());
                        ui.label(what);
                        ui.end_row();
                    }
                });
            ui.separator();
            ui.heading("What you see");
            for (view, what) in VIEWS {
                ui.label(egui::RichText::new(view).strong());
                ui.label(what);
                ui.add_space(4.0);
            }
        });
}
