//! The material browser: the 100 MERL reference materials (tabulated on demand, cached), the
//! built-in analytic materials, and "Open…" for any MERL `.binary` by path.

use super::Action;
use crate::material::analytic_materials;
use crate::state::MaterialSource;
use std::path::PathBuf;

/// Draw the browser. `reference` is the list of reference names or why there is none;
/// `is_cached` marks tabulated ones; `current` is highlighted.
pub fn browser(
    ui: &mut egui::Ui,
    reference: &Result<Vec<String>, String>,
    is_cached: &dyn Fn(&MaterialSource) -> bool,
    current: Option<&MaterialSource>,
    filter: &mut String,
    open_path: &mut String,
    busy: bool,
) -> Vec<Action> {
    let mut actions = Vec::new();
    ui.heading("Materials");
    ui.horizontal(|ui| {
        ui.label("Open…");
        let r = ui.add(
            egui::TextEdit::singleline(open_path)
                .hint_text("path/to/material.binary")
                .desired_width(120.0),
        );
        let enter = r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
        if (ui.add_enabled(!busy, egui::Button::new("Open")).clicked() || enter)
            && !open_path.trim().is_empty()
        {
            actions.push(Action::Load(MaterialSource::File(PathBuf::from(
                open_path.trim(),
            ))));
        }
    });
    ui.add(egui::TextEdit::singleline(filter).hint_text("filter"));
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
                if ui
                    .add_enabled(!busy, egui::Button::selectable(sel, name))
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
                        let label = if is_cached(&src) {
                            format!("{name} (cached)")
                        } else {
                            name.clone()
                        };
                        if ui
                            .add_enabled(!busy, egui::Button::selectable(sel, label))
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
