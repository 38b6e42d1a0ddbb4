//! The frame's layout: where each panel goes and how large the scaled views are
//! ([`LayoutSizes`]), and [`EditorApp::ui_root`], which lays the panels out, hands each its
//! inputs and applies the [`panels::Action`]s they return.

use crate::app::{EditorApp, Models};
use crate::panels;
use crate::preview::sphere::needs_shader_srgb;
use crate::session::Session;
use std::time::{Duration, Instant};

/// Sizes of the scaled views, points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LayoutSizes {
    /// Side of a preview sphere.
    pub sphere: f32,
    /// Side of a slice image.
    pub slice: f32,
    /// Width of the right-hand edit panel (sliders and plot).
    pub edit_panel: f32,
}

/// Space the preview's controls take below the spheres, points (labels and three control rows).
const PREVIEW_CONTROLS_H: f32 = 118.0;
/// Space the slice section takes besides the images (header, captions, ticks, legend), points.
const SLICE_EXTRA_H: f32 = 84.0;
/// Width of the material browser on the left, points (its default; it can be resized).
const BROWSER_W: f32 = 190.0;

/// The edit panel's width for a window `window_w` points wide: 28 % of it, 385 to 620 (the
/// slider rows need about 385: button, slider, value, the longest label, the change column).
pub fn edit_panel_width(window_w: f32) -> f32 {
    (window_w * 0.28).clamp(385.0, 620.0)
}

/// The side of the spheres and slices in a central area of `central` points: they share its
/// height (half each, after their controls) and fit its width two abreast.
pub fn view_side(central: egui::Vec2) -> f32 {
    let by_height = (central.y - PREVIEW_CONTROLS_H - SLICE_EXTRA_H) / 2.0;
    let by_width = (central.x - 16.0) / 2.0 - panels::slices::TICK_MARGIN;
    by_height.min(by_width).clamp(120.0, 720.0).floor()
}

/// The view sizes for a window of `window` points (toolbar, status bar and margins estimated;
/// the app itself measures its central area).
pub fn layout_sizes(window: egui::Vec2, browser_w: f32) -> LayoutSizes {
    let edit_panel = edit_panel_width(window.x);
    let central = egui::vec2(
        window.x - browser_w - edit_panel - 40.0,
        window.y - 34.0 - 30.0 - 24.0,
    );
    let side = view_side(central);
    LayoutSizes {
        sphere: side,
        slice: side,
        edit_panel,
    }
}

/// Why there is nothing to edit, for the edit panel (read when the session has no backend).
fn unavailable_reason<'a>(models: &'a Models, session: &'a Session) -> &'a str {
    match models {
        Models::Unavailable(w) => w,
        Models::Loading(_) => "the editing models are loading…",
        Models::Ready(_) => session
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

        // Panels draw no background of their own: eframe clears the frame to the same colour
        // (`clear_color`). A full-window fill is the single largest cost on software
        // rasterizers (an empty 1280×800 window: 48 ms a frame with panel fills, 4.5 ms without).
        let style = ui.style().clone();
        if !self.host_clears_background {
            ui.painter()
                .rect_filled(ctx.content_rect(), 0.0, style.visuals.panel_fill);
        }
        let edit_w = edit_panel_width(ctx.content_rect().width());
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
        egui::Panel::bottom("status").frame(bar).show(ui, |ui| {
            let mut show_details = self.ui_state.show_details;
            actions.extend(panels::status::status_bar(
                ui,
                &self.status_inputs(),
                &mut show_details,
            ));
            self.ui_state.show_details = show_details;
        });
        egui::Panel::left("browser")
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
                    actions.extend(panels::slices::slice_section(
                        ui,
                        &mut self.slices,
                        self.session.backend.as_deref(),
                        &mut self.ui_state,
                        sizes.slice,
                    ));
                });
        });
        panels::help::help_window(&ctx, &mut self.help_open);
        for a in actions {
            self.apply(a);
        }
        self.bench_step(&ctx);
        self.update_path_trace(&ctx);
        // Upload what the actions changed now, so this frame's paint shows the edit.
        self.sync_gpu();
        self.bench_frame_end(frame_start);
        if self.load_job.is_some() || matches!(self.models, Models::Loading(_)) {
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
            Models::Loading(job) => {
                jobs.push(panels::status::JobView {
                    label: job.label.clone(),
                    progress: job.progress.get(),
                });
                None
            }
            Models::Ready(f) => {
                details.push(format!("backend: {}", f.name()));
                self.session.backend_note.as_deref()
            }
            Models::Unavailable(why) => Some(why.as_str()),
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
            path_traced: self
                .ui_state
                .path_traced
                .then(|| {
                    self.path_traced.texture.as_ref().map(|t| {
                        let current = self.path_traced.shown_key == Some(self.path_trace_key());
                        panels::preview::PathTracedView {
                            texture: t.id(),
                            spp: self.path_traced.shown_spp,
                            refining: self.path_traced.refining(),
                            stale: !current,
                        }
                    })
                })
                .flatten(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn views_scale_with_the_window_and_fit() {
        let sizes: Vec<LayoutSizes> = [(1000.0, 650.0), (1280.0, 800.0), (2560.0, 1440.0)]
            .iter()
            .map(|&(w, h)| layout_sizes(egui::vec2(w, h), BROWSER_W))
            .collect();
        assert!(sizes[0].sphere < sizes[1].sphere && sizes[1].sphere < sizes[2].sphere);
        for (s, (w, h)) in sizes
            .iter()
            .zip([(1000.0, 650.0), (1280.0, 800.0), (2560.0, 1440.0)])
        {
            // Two spheres and two slices (with tick margins) fit the central width; spheres,
            // slices and their controls fit the height.
            let central_w = w - BROWSER_W - s.edit_panel;
            assert!(
                2.0 * (s.slice + panels::slices::TICK_MARGIN) < central_w,
                "{s:?}"
            );
            assert!(
                s.sphere + s.slice + PREVIEW_CONTROLS_H + SLICE_EXTRA_H < h - 64.0,
                "{s:?} at {w}×{h}"
            );
        }
    }
}
