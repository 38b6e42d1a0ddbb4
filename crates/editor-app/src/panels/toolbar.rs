//! The toolbar: undo / redo / reset all, the save field (MERL), the export field (PNG / EXR) and
//! help. The path fields hold real, editable paths (derived from the material's name in the
//! working folder, see [`derived_output_paths`]), so what is written is what is shown.

use super::Action;
use std::path::{Path, PathBuf};

/// What the toolbar shows.
pub struct ToolbarInputs {
    /// Undo possible.
    pub can_undo: bool,
    /// Redo possible.
    pub can_redo: bool,
    /// A material is loaded (save and export possible).
    pub has_material: bool,
}

/// Draw the toolbar; the path fields and the overwrite tick are edited in place.
pub fn toolbar(
    ui: &mut egui::Ui,
    inputs: &ToolbarInputs,
    save_path: &mut String,
    overwrite_input: &mut bool,
    export_path: &mut String,
) -> Vec<Action> {
    let mut actions = Vec::new();
    ui.horizontal_wrapped(|ui| {
        if ui
            .add_enabled(inputs.can_undo, egui::Button::new("Undo"))
            .on_hover_text("Undo the last edit (Ctrl+Z)")
            .clicked()
        {
            actions.push(Action::Undo);
        }
        if ui
            .add_enabled(inputs.can_redo, egui::Button::new("Redo"))
            .on_hover_text("Redo the edit you undid (Ctrl+Shift+Z)")
            .clicked()
        {
            actions.push(Action::Redo);
        }
        if ui
            .add_enabled(inputs.can_undo, egui::Button::new("Reset all"))
            .on_hover_text(
                "Back to the material exactly as it was loaded. Redo brings your edits back.",
            )
            .clicked()
        {
            actions.push(Action::ResetAll);
        }
        ui.separator();
        let l = ui.label("Save MERL").on_hover_text(
            "Where \"Save\" writes the edited material: a MERL .binary file, or an RGL \
                 .bsdf file for Mitsuba 3 and pbrt-v4 when the name ends in .bsdf",
        );
        let r = ui
            .add(egui::TextEdit::singleline(save_path).desired_width(230.0))
            .labelled_by(l.id);
        r.on_hover_text(
            "The file \"Save\" writes: a MERL .binary table, or an RGL .bsdf file (Mitsuba 3, \
             pbrt-v4) when the name ends in .bsdf. A relative path is taken from the working \
             folder.",
        );
        ui.checkbox(overwrite_input, "overwrite input")
            .on_hover_text(
                "Allow saving over the file this material was opened from (off: that file is never \
             overwritten)",
            );
        if ui
            .add_enabled(inputs.has_material, egui::Button::new("Save"))
            .on_hover_text("Write the edited material to the path on the left (Ctrl+S)")
            .clicked()
        {
            actions.push(Action::Save);
        }
        ui.separator();
        let l = ui
            .label("Render")
            .on_hover_text("Export a 512×512 render of the edited sphere with the current lights");
        ui.add(egui::TextEdit::singleline(export_path).desired_width(170.0))
            .labelled_by(l.id)
            .on_hover_text("Path of the render, without the extension (.png or .exr is added)");
        for (label, exr, tip) in [
            ("PNG", false, "Write an sRGB PNG of the edited sphere"),
            (
                "EXR",
                true,
                "Write a linear (HDR) OpenEXR of the edited sphere",
            ),
        ] {
            if ui
                .add_enabled(inputs.has_material, egui::Button::new(label))
                .on_hover_text(tip)
                .clicked()
            {
                actions.push(Action::Export { exr });
            }
        }
        ui.separator();
        if ui
            .button("Help")
            .on_hover_text("Shortcuts and what the views show (F1 or ?)")
            .clicked()
        {
            actions.push(Action::ToggleHelp);
        }
    });
    actions
}

/// The prompt of a Save whose file exists: replace it, save under the numbered name offered,
/// or cancel (Esc or a click beside the prompt). Nothing is written until one is chosen.
pub fn overwrite_prompt(ctx: &egui::Context, pending: &crate::export::PendingSave) -> Vec<Action> {
    let mut actions = Vec::new();
    let name = |p: &Path| {
        p.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| p.display().to_string())
    };
    let modal = egui::Modal::new(egui::Id::unique("overwrite_prompt")).show(ctx, |ui| {
        ui.set_max_width(460.0);
        ui.heading("The file already exists");
        ui.add(
            egui::Label::new(format!(
                "{} is already there (in {}). Replace it, or keep it and save as {}?",
                name(&pending.path),
                absolute(&pending.path)
                    .parent()
                    .map(|d| d.display().to_string())
                    .unwrap_or_default(),
                name(&pending.numbered),
            ))
            .wrap(),
        );
        ui.add_space(8.0);
        ui.horizontal(|ui| {
            let numbered = format!("Save as {}", name(&pending.numbered));
            if ui
                .button(numbered)
                .on_hover_text("Keep the existing file and write the next free numbered name")
                .clicked()
            {
                actions.push(Action::SaveAs(pending.numbered.clone()));
            }
            if ui
                .button("Replace")
                .on_hover_text("Overwrite the existing file with the edited material")
                .clicked()
            {
                actions.push(Action::SaveAs(pending.path.clone()));
            }
            if ui.button("Cancel").clicked() {
                actions.push(Action::CancelSave);
            }
        });
    });
    if actions.is_empty() && modal.should_close() {
        actions.push(Action::CancelSave);
    }
    actions
}

/// The save and export paths for a material named `stem`: in the folder the current fields
/// point to when that folder exists (a folder the user chose is kept), else in `working`
/// (the working folder): `<folder>/<stem>-edited.binary` and `<folder>/<stem>-render`.
pub fn derived_output_paths(
    stem: &str,
    current_save: &str,
    current_export: &str,
    working: &Path,
) -> (String, String) {
    let folder_of = |field: &str| -> PathBuf {
        let p = Path::new(field.trim());
        match p.parent() {
            Some(d) if !field.trim().is_empty() && !d.as_os_str().is_empty() && d.is_dir() => {
                d.to_path_buf()
            }
            _ => working.to_path_buf(),
        }
    };
    let save = folder_of(current_save).join(format!("{stem}-edited.binary"));
    let export = folder_of(current_export).join(format!("{stem}-render"));
    (save.display().to_string(), export.display().to_string())
}

/// `path` made absolute against the working folder (for confirmations), lexically.
pub fn absolute(path: &Path) -> PathBuf {
    std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_paths_follow_the_material_and_keep_a_chosen_folder() {
        let work = tempfile::tempdir().expect("tmp");
        let w = work.path();
        let (s, e) = derived_output_paths("grey-matte", "", "", w);
        assert_eq!(Path::new(&s), w.join("grey-matte-edited.binary"));
        assert_eq!(Path::new(&e), w.join("grey-matte-render"));
        // A folder that exists is kept, the name follows the material.
        let chosen = w.join("out");
        std::fs::create_dir(&chosen).expect("mkdir");
        let field = chosen.join("whatever.binary").display().to_string();
        let (s, _) = derived_output_paths("chrome", &field, "", w);
        assert_eq!(Path::new(&s), chosen.join("chrome-edited.binary"));
        // A missing folder (e.g. the source folder of a file now gone) falls back.
        let (s, _) = derived_output_paths("chrome", "/no/such/dir/x.binary", "", w);
        assert_eq!(Path::new(&s), w.join("chrome-edited.binary"));
        assert!(absolute(Path::new("x.png")).is_absolute());
    }
}
