//! The timing state the app holds: the status bar's [`FrameStats`] and the benchmark's
//! [`Bench`] record. Plain data, importing no app file: the benchmark driver that fills a
//! [`Bench`] is in `bench/mod.rs`.

use std::time::Instant;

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
    /// The same without the editing core's share (the edit call and its evaluation for the
    /// GPU), per frame.
    pub(crate) ui_own_ms: Vec<f64>,
    /// The editing core's time in the running frame (edit call and evaluation), ms.
    pub(crate) frame_core_ms: f64,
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
    /// Per part of `ui_root` (in frame order), its CPU time per frame.
    pub(crate) sections_ms: Vec<(&'static str, Vec<f64>)>,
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
            ui_own_ms: Vec::new(),
            frame_core_ms: 0.0,
            frame_start: None,
            upload_ms: Vec::new(),
            table_ms: Vec::new(),
            eval_ms: Vec::new(),
            edit_at: None,
            latency_ms: Vec::new(),
            sections_ms: Vec::new(),
        }
    }

    /// Add `ms` to the part `name` of this frame.
    pub(crate) fn record_section(&mut self, name: &'static str, ms: f64) {
        match self.sections_ms.iter_mut().find(|(n, _)| *n == name) {
            Some((_, v)) => v.push(ms),
            None => self.sections_ms.push((name, vec![ms])),
        }
    }
}
