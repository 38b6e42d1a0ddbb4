//! The material browser: the 100 MERL reference materials (tabulated on demand, cached), the
//! built-in analytic materials, and "Open…" for any MERL `.binary` by path.

use super::Action;
use crate::material::analytic_materials;
use crate::state::MaterialSource;
use std::path::PathBuf;

/// Draw the browser. `reference` is the list of reference names or why there is none;
/// `is_cached` marks tabulated ones, `has_edits` those put aside with their edits; `current` is
/// highlighted.
#[allow(clippy::too_many_arguments)]
pub fn browser(
    ui: &mut egui::Ui,
    reference: &Result<Vec<String>, String>,
    is_cached: &dyn Fn(&MaterialSource) -> bool,
    has_edits: &dyn Fn(&MaterialSource) -> bool,
    current: Option<&MaterialSource>,
    filter: &mut String,
    open_path: &mut String,
    busy: bool,
) -> Vec<Action> {
    let mut actions = Vec::new();
    ui.heading("Materials");
    ui.horizontal(|ui| {
        let r = ui.add(
            egui::TextEdit::singleline(open_path)
                .hint_text("path/to/material.binary")
                .desired_width(120.0),
        );
        let r = r.on_hover_text("Path of a MERL .binary file to open (Enter or Open)");
        let enter = r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
        if (ui
            .add_enabled(!busy, egui::Button::new("Open"))
            .on_hover_text("Open the MERL file named on the left")
            .clicked()
            || enter)
            && !open_path.trim().is_empty()
        {
            actions.push(Action::Load(MaterialSource::File(PathBuf::from(
                open_path.trim(),
            ))));
        }
    });
    ui.add(egui::TextEdit::singleline(filter).hint_text("filter by name"))
        .on_hover_text("Show only materials whose name contains this text");
    ui.separator();
    let f = filter.to_lowercase();
    egui::ScrollArea::vertical()
        .auto_shrink([false, false])
        .show(ui, |ui| {
            ui.label(egui::RichText::new("built-in analytic").small().weak());
            for (name, _) in analytic_materials() {
                if !f.is_empty() && !name.contains(&f) {
                    continue;
                }
                let src = MaterialSource::Analytic(name.to_string());
                let sel = current == Some(&src);
                let (label, tip) = entry_label(name, has_edits(&src), true);
                if ui
                    .add_enabled(!busy, egui::Button::selectable(sel, label))
                    .on_hover_text(format!("A simple built-in material (Blinn-Phong). {tip}"))
                    .clicked()
                {
                    actions.push(Action::Load(src));
                }
            }
            ui.label(
                egui::RichText::new("MERL reference (neural BRDF)")
                    .small()
                    .weak(),
            );
            match reference {
                Ok(names) => {
                    for name in names {
                        if !f.is_empty() && !name.to_lowercase().contains(&f) {
                            continue;
                        }
                        let src = MaterialSource::Reference(name.clone());
                        let sel = current == Some(&src);
                        let (label, tip) = entry_label(name, has_edits(&src), is_cached(&src));
                        if ui
                            .add_enabled(!busy, egui::Button::selectable(sel, label))
                            .on_hover_text(format!("A measured MERL material. {tip}"))
                            .clicked()
                        {
                            actions.push(Action::Load(src));
                        }
                    }
                }
                Err(why) => {
                    ui.label(
                        egui::RichText::new(why)
                            .small()
                            .color(egui::Color32::from_rgb(230, 160, 60)),
                    );
                }
            }
        });
    actions
}

/// A browser entry's label and tooltip: edited materials are marked; the tooltip says whether
/// it opens at once (tabulated already) and that edits are kept.
fn entry_label(name: &str, edited: bool, ready: bool) -> (String, String) {
    let label = if edited {
        format!("{name}  (edited)")
    } else {
        name.to_string()
    };
    let mut tip = String::from(if ready {
        "Opens at once."
    } else {
        "Opens after tabulating its neural BRDF (a few seconds)."
    });
    if edited {
        tip.push_str(" Has unsaved edits: opening it again resumes them, with their undo history.");
    }
    (label, tip)
}
