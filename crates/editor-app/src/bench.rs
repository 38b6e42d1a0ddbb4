//! Frame timing: the status bar's [`FrameStats`], and the built-in frame benchmark
//! (`--bench-frames N`): once editing is ready it moves the "glossy" slider every frame, as a
//! drag does, and prints one JSON line of timings.

use crate::app::EditorApp;
use crate::backend::Attribute;
use crate::panels::Action;
use std::time::{Duration, Instant};

/// Frame timing statistics (ring buffer of frame-to-frame intervals).
#[derive(Clone, Debug, Default)]
pub struct FrameStats {
    last: Option<Instant>,
    intervals_ms: Vec<f32>,
}

impl FrameStats {
    /// Note a frame starting now.
    pub(crate) fn tick(&mut self) {
        let now = Instant::now();
        if let Some(l) = self.last {
            if self.intervals_ms.len() >= 120 {
                self.intervals_ms.remove(0);
            }
            self.intervals_ms
                .push(now.duration_since(l).as_secs_f32() * 1000.0);
        }
        self.last = Some(now);
    }

    /// Median of the recent frame intervals, ms.
    pub fn median_ms(&self) -> Option<f32> {
        if self.intervals_ms.is_empty() {
            return None;
        }
        let mut v = self.intervals_ms.clone();
        v.sort_by(f32::total_cmp);
        Some(v[v.len() / 2])
    }
}

/// State of the built-in frame benchmark.
pub(crate) struct Bench {
    pub(crate) frames: usize,
    pub(crate) done: usize,
    pub(crate) last: Option<Instant>,
    pub(crate) intervals_ms: Vec<f64>,
    pub(crate) edit_ms: Vec<f64>,
    /// CPU time of the app's own frame code (`ui_root`: edits, slices, layout), per frame.
    pub(crate) ui_ms: Vec<f64>,
    /// When the previous frame's `ui_root` started.
    pub(crate) frame_start: Option<Instant>,
    /// Time to hand the edit to wgpu: `queue.write_buffer` of the whole table, or, evaluating
    /// on the GPU, the (normally empty) check that basis, residual and original are in place.
    pub(crate) upload_ms: Vec<f64>,
    /// Time to build the edited table (reconstruction + residual + energy check; built lazily
    /// when the preview first needs it after an edit). Table mode only.
    pub(crate) table_ms: Vec<f64>,
    /// Time to evaluate the edit for the GPU (coefficients, residual weight and the energy
    /// check over the albedo quadrature's cells). GPU reconstruction only.
    pub(crate) eval_ms: Vec<f64>,
    /// When this frame's slider move was applied.
    pub(crate) edit_at: Option<Instant>,
    /// Slider move → the next frame's start, by which the frame showing the edit has been
    /// rendered and presented (eframe presents before it runs the next frame).
    pub(crate) latency_ms: Vec<f64>,
}

impl Bench {
    /// A benchmark of `frames` frames (at least 2).
    pub(crate) fn new(frames: usize) -> Bench {
        Bench {
            frames: frames.max(2),
            done: 0,
            last: None,
            intervals_ms: Vec::new(),
            edit_ms: Vec::new(),
            ui_ms: Vec::new(),
            frame_start: None,
            upload_ms: Vec::new(),
            table_ms: Vec::new(),
            eval_ms: Vec::new(),
            edit_at: None,
            latency_ms: Vec::new(),
        }
    }
}

impl EditorApp {
    /// At a frame's start: record the previous frame's slider-to-sphere latency.
    pub(crate) fn bench_frame_start(&mut self, frame_start: Instant) {
        if let Some(b) = &mut self.bench {
            b.frame_start = Some(frame_start);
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
            b.ui_ms.push(frame_start.elapsed().as_secs_f64() * 1e3);
        }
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
            let (iv, ed, ui_ms) = (
                sorted(&b.intervals_ms),
                sorted(&b.edit_ms),
                sorted(&b.ui_ms),
            );
            let (up, tb, ev) = (
                sorted(&b.upload_ms),
                sorted(&b.table_ms),
                sorted(&b.eval_ms),
            );
            let lat = sorted(&b.latency_ms);
            let med = |v: &[f64]| v.get(v.len() / 2).copied();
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
        }
        ctx.request_repaint();
    }
}
