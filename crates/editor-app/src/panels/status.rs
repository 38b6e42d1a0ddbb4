//! The status bar: what the editor is doing (loading, training), the newest message (one per
//! failure, dismissable), and developer details (backend, timings) behind a toggle.

use super::Action;

/// A running job, as the status bar shows it.
pub struct JobView {
    /// What it does.
    pub label: String,
    /// Progress in [0, 1].
    pub progress: f32,
}

use crate::Level;

/// What the status bar shows.
pub struct StatusInputs<'a> {
    /// Running jobs (material load, model training).
    pub jobs: Vec<JobView>,
    /// A warning that editing is not possible (`None` when it is).
    pub editing_unavailable: Option<&'a str>,
    /// The backend is the demo's fake (always said, in plain words).
    pub demo_backend: bool,
    /// The newest message.
    pub message: Option<(Level, &'a str)>,
    /// Developer details, shown when the toggle is on.
    pub details: Vec<String>,
}

/// Warning colour.
pub const WARN: egui::Color32 = egui::Color32::from_rgb(230, 160, 60);
/// Error colour.
pub const ERROR: egui::Color32 = egui::Color32::from_rgb(255, 120, 100);

/// Draw the status bar.
pub fn status_bar(ui: &mut egui::Ui, s: &StatusInputs<'_>, show_details: &mut bool) -> Vec<Action> {
    let mut actions = Vec::new();
    // Right to left first, so the details keep their place and the message takes the rest.
    ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
        ui.toggle_value(show_details, "details")
            .on_hover_text("Show developer details: the editing backend and frame / edit timings");
        if *show_details {
            for d in s.details.iter().rev() {
                ui.label(egui::RichText::new(d).small().weak());
            }
        }
        ui.with_layout(egui::Layout::left_to_right(egui::Align::Center), |ui| {
            // The job's words beside a short bar (inside the bar they were cut off).
            for job in &s.jobs {
                ui.spinner();
                ui.add(
                    egui::ProgressBar::new(job.progress)
                        .desired_width(90.0)
                        .show_percentage(),
                );
                ui.add(egui::Label::new(&job.label).truncate())
                    .on_hover_text(&job.label);
            }
            if let Some(why) = s.editing_unavailable {
                ui.label(egui::RichText::new(format!("editing unavailable: {why}")).color(WARN));
            }
            if s.demo_backend {
                ui.label(
                    egui::RichText::new("demo mode: the sliders drive a stand-in, not softpca")
                        .color(WARN),
                )
                .on_hover_text(
                    "Started with --demo-backend: the sliders drive a simple fake so the \
                     interface can be tried without the trained models. Edits are not the \
                     paper's method.",
                );
            }
            if let Some((level, text)) = s.message {
                let color = match level {
                    Level::Info => ui.visuals().text_color(),
                    Level::Error => ERROR,
                };
                if ui
                    .small_button("×")
                    .on_hover_text("Dismiss this message")
                    .clicked()
                {
                    actions.push(Action::DismissMessage);
                }
                ui.add(egui::Label::new(egui::RichText::new(text).color(color)).truncate())
                    .on_hover_text(text);
            }
        });
    });
    actions
}
