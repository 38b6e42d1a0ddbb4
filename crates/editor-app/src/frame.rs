//! The frame: [`EditorApp::ui_root`] lays the panels out at the sizes [`crate::layout`] gives,
//! hands each its inputs and applies the [`panels::Action`]s they return.

use crate::app::{EditorApp, ModelState};
use crate::layout::{BROWSER_W, LayoutSizes, edit_panel_width, view_side};
use crate::panels;
use crate::preview::sphere::needs_shader_srgb;
use crate::session::Session;
use std::time::{Duration, Instant};

/// Why there is nothing to edit, for the edit panel (read when the session has no backend).
fn unavailable_reason<'a>(models: &'a ModelState, session: &'a Session) -> &'a str {
    match models {
        ModelState::Unavailable(w) => w,
        ModelState::Loading(_) => "the editing models are loading…",
        ModelState::Ready(_) => session
            .backend_note
            .as_deref()
            .unwrap_or("no material loaded"),
    }
}

impl EditorApp {
    /// The whole UI (eframe calls this through [`eframe::App::ui`]; tests call it directly).
    pub fn ui_root(&mut self, ui: &mut egui::Ui) {
        let frame_start = Instant::now();
        self.bench_frame_start(frame_start);
        if let Some([w, h]) = self.pending_window_size.take() {
            ui.ctx()
                .send_viewport_cmd(egui::ViewportCommand::InnerSize(egui::vec2(w, h)));
        }
        self.frame_stats.tick();
        self.poll_jobs();
        let ctx = ui.ctx().clone();
        let mut actions = panels::help::shortcuts(&ctx);
        self.sync_gpu();
        let mut lap = Instant::now();
        self.bench_lap("jobs_and_uploads", &mut lap);

        // Panels draw no background of their own: eframe clears the frame to the same colour
        // (`clear_color`). A full-window fill is the single largest cost on software
        // rasterizers (an empty 1280×800 window: 48 ms a frame with panel fills, 4.5 ms without).
        let style = ui.style().clone();
        if !self.host_clears_background {
            ui.painter()
                .rect_filled(ctx.content_rect(), 0.0, style.visuals.panel_fill);
        }
        let bar = egui::Frame::side_top_panel(&style).fill(egui::Color32::TRANSPARENT);
        egui::Panel::top("toolbar").frame(bar).show(ui, |ui| {
            let b = self.session.backend.as_ref();
            let inputs = panels::toolbar::ToolbarInputs {
                can_undo: b.is_some_and(|b| b.can_undo()),
                can_redo: b.is_some_and(|b| b.can_redo()),
                has_material: self.session.original.is_some(),
            };
            actions.extend(panels::toolbar::toolbar(
                ui,
                &inputs,
                &mut self.ui_state.save_path,
                &mut self.overwrite_input,
                &mut self.ui_state.export_path,
            ));
        });
        self.bench_lap("toolbar", &mut lap);
        egui::Panel::bottom("status").frame(bar).show(ui, |ui| {
            let mut show_details = self.ui_state.show_details;
            actions.extend(panels::status::status_bar(
                ui,
                &self.status_inputs(),
                &mut show_details,
            ));
            self.ui_state.show_details = show_details;
        });
        self.bench_lap("status_bar", &mut lap);
        let browser = egui::Panel::left("browser")
            .frame(bar)
            .default_size(BROWSER_W)
            .show(ui, |ui| {
                let lib = self.library.clone();
                let busy = self.load_job.is_some();
                let session = &self.session;
                actions.extend(panels::browser::browser(
                    ui,
                    &self.reference_names,
                    &|s| lib.is_cached(s),
                    &|s| session.has_kept_edits(s),
                    self.session.source.as_ref(),
                    &mut self.ui_state.browser_filter,
                    &mut self.ui_state.open_path,
                    busy,
                ));
            });
        self.bench_lap("browser", &mut lap);
        let edit_w = edit_panel_width(ctx.content_rect().size(), browser.response.rect.width());
        egui::Panel::right("edit")
            .frame(bar)
            .exact_size(edit_w)
            .resizable(false)
            .show(ui, |ui| {
                let inputs = panels::edit::EditInputs {
                    backend: self.session.backend.as_deref(),
                    unavailable: unavailable_reason(&self.models, &self.session),
                    original: self.session.original.as_deref(),
                    shortfall: self.shortfall.as_ref(),
                    width: edit_w,
                };
                egui::ScrollArea::vertical()
                    .auto_shrink([false, false])
                    .show(ui, |ui| {
                        actions.extend(panels::edit::edit_panel(ui, &inputs, &mut self.ui_state))
                    });
            });
        self.bench_lap("edit_panel", &mut lap);
        let central = egui::Frame::central_panel(&style).fill(egui::Color32::TRANSPARENT);
        egui::CentralPanel::default().frame(central).show(ui, |ui| {
            // Spheres and slices scale with the central area that is left.
            let side = view_side(ui.available_size());
            let sizes = LayoutSizes {
                sphere: side,
                slice: side,
                edit_panel: edit_w,
            };
            self.layout = Some(sizes);
            egui::ScrollArea::both()
                .auto_shrink([false, false])
                .show(ui, |ui| {
                    let side = self.fixed_preview.unwrap_or(sizes.sphere);
                    self.path_traced_px =
                        ((side * ui.ctx().pixels_per_point()).round() as usize).clamp(16, 256);
                    let inputs = self.preview_inputs(side);
                    let (preview_actions, rects) = panels::preview::preview_panel(
                        ui,
                        &inputs,
                        &mut self.ui_state,
                        &mut self.env.text,
                    );
                    self.sphere_rects = rects;
                    actions.extend(preview_actions);
                    ui.separator();
                    self.bench_lap("preview", &mut lap);
                    actions.extend(panels::slices::slice_section(
                        ui,
                        &mut self.slices,
                        self.session.backend.as_deref(),
                        &mut self.ui_state,
                        sizes.slice,
                    ));
                });
        });
        self.bench_lap("slices", &mut lap);
        panels::help::help_window(&ctx, &mut self.help_open);
        if let Some(p) = &self.pending_save {
            actions.extend(panels::toolbar::overwrite_prompt(&ctx, p));
        }
        for a in actions {
            self.apply(a);
        }
        self.bench_lap("actions", &mut lap);
        self.bench_step(&ctx);
        self.bench_lap("benchmark_edit", &mut lap);
        self.update_path_trace(&ctx);
        // Upload what the actions changed now, so this frame's paint shows the edit.
        self.sync_gpu();
        self.bench_lap("path_trace_and_uploads", &mut lap);
        self.bench_frame_end(frame_start);
        if self.load_job.is_some() || matches!(self.models, ModelState::Loading(_)) {
            ctx.request_repaint_after(Duration::from_millis(100));
        }
        if self.preview_refining() {
            // The environment lighting is refined a batch of samples per frame while idle.
            ctx.request_repaint();
        }
    }

    /// What the status bar shows: running jobs, whether editing is possible, the newest
    /// message and the developer details.
    fn status_inputs(&self) -> panels::status::StatusInputs<'_> {
        let mut jobs = Vec::new();
        if let Some(job) = &self.load_job {
            jobs.push(panels::status::JobView {
                label: job.label.clone(),
                progress: job.progress.get(),
            });
        }
        let mut details = Vec::new();
        let unavailable = match &self.models {
            ModelState::Loading(job) => {
                jobs.push(panels::status::JobView {
                    label: job.label.clone(),
                    progress: job.progress.get(),
                });
                None
            }
            ModelState::Ready(f) => {
                details.push(format!("backend: {}", f.name()));
                self.session.backend_note.as_deref()
            }
            ModelState::Unavailable(why) => Some(why.as_str()),
        };
        if let Some(t) = self.session.last_edit_time {
            details.push(format!("last edit {:.1} ms", t.as_secs_f64() * 1e3));
        }
        if let Some(ms) = self.frame_stats.median_ms() {
            details.push(format!("frame {ms:.1} ms"));
        }
        panels::status::StatusInputs {
            jobs,
            editing_unavailable: unavailable,
            demo_backend: self.demo_backend,
            message: self.messages.last().map(|m| (m.level, m.text.as_str())),
            details,
        }
    }

    /// What the preview panel draws with: both slots' uniforms (the edited one evaluated from
    /// the basis when the GPU does that) and the path-traced image, spheres `side` points.
    fn preview_inputs(&self, side: f32) -> panels::preview::PreviewInputs {
        let params = self.shade_params();
        let fmt = self
            .render_state
            .as_ref()
            .map(|r| r.target_format)
            .unwrap_or(wgpu::TextureFormat::Rgba8Unorm);
        let encode = needs_shader_srgb(fmt);
        let grid = self.session.original.as_ref().map(|t| t.grid());
        let original_u = params.uniforms(grid, encode);
        // The edited slot's grid is the original's (write_uniforms takes it from the slot); the
        // edit itself is either in the slot's table or evaluated from the basis.
        let edited_u = params
            .uniforms(grid, encode)
            .with_evaluation(self.gpu_eval_binding());
        panels::preview::PreviewInputs {
            uniforms: [original_u, edited_u],
            gpu: self.render_state.is_some(),
            side,
            refining: self.preview_refining(),
            path_traced: self.path_traced_views(),
        }
    }
}
