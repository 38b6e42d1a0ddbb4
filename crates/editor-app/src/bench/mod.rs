//! Frame timing: the status bar's [`FrameStats`], and the built-in frame benchmark
//! (`--bench-frames N`): once editing is ready it moves the "glossy" slider every frame, as a
//! drag does, and prints one JSON line of timings. The timing types themselves (plain data the
//! app holds) are in `bench/state.rs`; this file is the driver, run on the [`EditorApp`].

pub(crate) mod state;

pub use state::FrameStats;

use crate::app::EditorApp;
use crate::panels::Action;
use softpca::Attribute;
use std::time::{Duration, Instant};

impl EditorApp {
    /// At a frame's start: record the previous frame's slider-to-sphere latency.
    pub(crate) fn bench_frame_start(&mut self, frame_start: Instant) {
        if let Some(b) = &mut self.bench {
            b.frame_start = Some(frame_start);
            b.frame_core_ms = 0.0;
            // The previous frame's edit has been drawn and presented by now.
            if let Some(t) = b.edit_at.take() {
                b.latency_ms
                    .push(frame_start.duration_since(t).as_secs_f64() * 1e3);
            }
        }
    }

    /// At a frame's end: record the app's own CPU time of the frame.
    pub(crate) fn bench_frame_end(&mut self, frame_start: Instant) {
        if let Some(b) = &mut self.bench
            && b.last.is_some()
        {
            let ms = frame_start.elapsed().as_secs_f64() * 1e3;
            b.ui_ms.push(ms);
            b.ui_own_ms.push(ms - b.frame_core_ms);
        }
    }

    /// The part `name` of the frame ended: record its time since `lap` (benchmark only) and
    /// start the next part's clock.
    pub(crate) fn bench_lap(&mut self, name: &'static str, lap: &mut Instant) {
        if let Some(b) = &mut self.bench
            && b.last.is_some()
        {
            b.record_section(name, lap.elapsed().as_secs_f64() * 1e3);
        }
        *lap = Instant::now();
    }

    pub(crate) fn bench_step(&mut self, ctx: &egui::Context) {
        let ready = self.session.backend.is_some() && self.load_job.is_none();
        let Some(b) = &mut self.bench else {
            return;
        };
        if !ready {
            ctx.request_repaint_after(Duration::from_millis(50));
            return;
        }
        let now = Instant::now();
        if let Some(l) = b.last {
            b.intervals_ms
                .push(now.duration_since(l).as_secs_f64() * 1e3);
        }
        b.last = Some(now);
        if b.done >= b.frames {
            let sorted = |v: &[f64]| {
                let mut s = v.to_vec();
                s.sort_by(f64::total_cmp);
                s
            };
            let (iv, ed, ui_ms, ui_own) = (
                sorted(&b.intervals_ms),
                sorted(&b.edit_ms),
                sorted(&b.ui_ms),
                sorted(&b.ui_own_ms),
            );
            let (up, tb, ev) = (
                sorted(&b.upload_ms),
                sorted(&b.table_ms),
                sorted(&b.eval_ms),
            );
            let lat = sorted(&b.latency_ms);
            let med = |v: &[f64]| v.get(v.len() / 2).copied();
            let sections: serde_json::Map<String, serde_json::Value> = b
                .sections_ms
                .iter()
                .map(|(name, v)| (name.to_string(), serde_json::json!(med(&sorted(v)))))
                .collect();
            let adapter = self.render_state.as_ref().map(|r| {
                format!(
                    "{:?} {}",
                    r.adapter.get_info().backend,
                    r.adapter.get_info().name
                )
            });
            let out = serde_json::json!({
                "adapter": adapter,
                "backend": self.session.backend.as_ref().map(|b| b.name().to_string()),
                "preview_points": self.layout.map(|l| l.sphere),
                "pixels_per_point": ctx.pixels_per_point(),
                "window_points": [ctx.content_rect().width(), ctx.content_rect().height()],
                "frames": b.frames,
                "frame_interval_ms_median": med(&iv),
                "frame_interval_ms_p90": iv.get(iv.len() * 9 / 10).copied(),
                "edit_ms_median": med(&ed),
                "ui_cpu_ms_median": med(&ui_ms),
                "ui_cpu_ms_p90": ui_ms.get(ui_ms.len() * 9 / 10).copied(),
                "ui_cpu_excluding_edit_ms_median": med(&ui_own),
                "ui_sections_ms_median": sections,
                "table_upload_ms_median": med(&up),
                "table_build_ms_median": med(&tb),
                "gpu_reconstruction": self.gpu_reconstruction,
                "evaluation_ms_median": med(&ev),
                "slider_to_sphere_ms_median": med(&lat),
                "slider_to_sphere_ms_p90": lat.get(lat.len() * 9 / 10).copied(),
            });
            println!("{out}");
            self.bench = None;
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            return;
        }
        let v = 0.3 + 0.5 * (b.done as f64 / b.frames as f64);
        b.done += 1;
        if std::env::var_os("SOFTPCA_BENCH_REPAINT_ONLY").is_some() {
            ctx.request_repaint();
            return;
        }
        let edit_at = Instant::now();
        self.apply(Action::Edit {
            attribute: Attribute::Glossy,
            target: v,
        });
        if let Some(b) = &mut self.bench {
            b.edit_at = Some(edit_at);
        }
        if let (Some(b), Some(t)) = (&mut self.bench, self.session.last_edit_time) {
            b.edit_ms.push(t.as_secs_f64() * 1e3);
            b.frame_core_ms += t.as_secs_f64() * 1e3;
        }
        ctx.request_repaint();
    }
}
