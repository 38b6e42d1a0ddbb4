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
    let rows = entries(reference, &filter.to_lowercase());
    // Only the rows in view are laid out (a hundred buttons a frame were a tenth of the UI's
    // time while a slider is dragged).
    let row_h = ui.spacing().interact_size.y;
    egui::ScrollArea::vertical()
        .auto_shrink([false, false])
        .show_rows(ui, row_h, rows.len(), |ui, range| {
            for row in &rows[range] {
                match row {
                    Row::Heading(text) => {
                        ui.allocate_ui_with_layout(
                            egui::vec2(ui.available_width(), row_h),
                            egui::Layout::left_to_right(egui::Align::Center),
                            |ui| ui.label(egui::RichText::new(*text).small().weak()),
                        );
                    }
                    Row::Material { src, name } => {
                        let sel = current == Some(src);
                        let analytic = matches!(src, MaterialSource::Analytic(_));
                        let ready = analytic || is_cached(src);
                        let (label, tip) = entry_label(name, has_edits(src), ready);
                        let kind = if analytic {
                            "A simple built-in material (Blinn-Phong)."
                        } else {
                            "A measured MERL material."
                        };
                        if ui
                            .add_enabled(!busy, egui::Button::selectable(sel, label))
                            .on_hover_text(format!("{kind} {tip}"))
                            .clicked()
                        {
                            actions.push(Action::Load(src.clone()));
                        }
                    }
                    Row::Note(why) => {
                        ui.label(
                            egui::RichText::new(*why)
                                .small()
                                .color(egui::Color32::from_rgb(230, 160, 60)),
                        );
                    }
                }
            }
        });
    actions
}

/// One row of the browser's list.
enum Row<'a> {
    /// A group's title.
    Heading(&'static str),
    /// A material to open.
    Material { src: MaterialSource, name: &'a str },
    /// Why a group is empty.
    Note(&'a str),
}

/// The list's rows: the analytic materials, then the reference ones, those whose name contains
/// `filter` (lower case).
fn entries<'a>(reference: &'a Result<Vec<String>, String>, filter: &str) -> Vec<Row<'a>> {
    let keep = |name: &str| filter.is_empty() || name.to_lowercase().contains(filter);
    let mut rows = vec![Row::Heading("built-in analytic")];
    for (name, _) in analytic_materials() {
        if keep(name) {
            rows.push(Row::Material {
                src: MaterialSource::Analytic(name.to_string()),
                name,
            });
        }
    }
    rows.push(Row::Heading("MERL reference (neural BRDF)"));
    match reference {
        Ok(names) => rows.extend(names.iter().filter(|n| keep(n)).map(|name| Row::Material {
            src: MaterialSource::Reference(name.clone()),
            name,
        })),
        Err(why) => rows.push(Row::Note(why)),
    }
    rows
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
