//! Background work (tabulating a reference material, reading a file, training or loading the
//! models) on plain threads, so the UI never blocks. A [`Job`] reports progress through an atomic
//! and its result through a channel; the worker asks egui for a repaint when it finishes.

use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError, channel};
use std::time::Instant;

/// Progress handle given to a job's closure (fractions in [0, 1]).
#[derive(Clone, Debug, Default)]
pub struct Progress(Arc<AtomicU32>);

impl Progress {
    /// Set the completed fraction.
    pub fn set(&self, fraction: f32) {
        self.0
            .store(fraction.clamp(0.0, 1.0).to_bits(), Ordering::Relaxed);
    }

    /// The completed fraction.
    pub fn get(&self) -> f32 {
        f32::from_bits(self.0.load(Ordering::Relaxed))
    }
}

/// The state of a [`Job`].
#[derive(Debug, PartialEq)]
pub enum JobPoll<T> {
    /// Still working.
    Running,
    /// Finished with this result.
    Done(T),
    /// The worker is gone without a result (it panicked or could not start).
    Died,
}

/// A running background job producing a `T`.
pub struct Job<T> {
    /// What it does (shown next to the progress bar).
    pub label: String,
    /// Its progress.
    pub progress: Progress,
    /// When it started.
    pub started: Instant,
    rx: Receiver<T>,
}

impl<T: Send + 'static> Job<T> {
    /// Run `work` on a new thread. `ctx` (if any) is asked to repaint when the job ends.
    pub fn spawn(
        label: impl Into<String>,
        ctx: Option<egui::Context>,
        work: impl FnOnce(&Progress) -> T + Send + 'static,
    ) -> Job<T> {
        let (tx, rx) = channel();
        let progress = Progress::default();
        let p = progress.clone();
        let label = label.into();
        let name = format!("softpca-job: {label}");
        let spawned = std::thread::Builder::new().name(name).spawn(move || {
            let out = work(&p);
            p.set(1.0);
            let _ = tx.send(out);
            if let Some(ctx) = ctx {
                ctx.request_repaint();
            }
        });
        if let Err(e) = spawned {
            tracing::error!("could not start a worker thread: {e}");
        }
        Job {
            label,
            progress,
            started: Instant::now(),
            rx,
        }
    }

    /// Where the job stands; `Done` is returned once, then `Died` (the channel is empty and closed).
    pub fn poll(&mut self) -> JobPoll<T> {
        match self.rx.try_recv() {
            Ok(v) => JobPoll::Done(v),
            Err(TryRecvError::Empty) => JobPoll::Running,
            Err(TryRecvError::Disconnected) => JobPoll::Died,
        }
    }

    /// Block until the job ends (tests and tools only).
    pub fn wait(self) -> Option<T> {
        self.rx.recv().ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn job_reports_result_and_progress() {
        let job = Job::spawn("square", None, |p| {
            p.set(0.5);
            7 * 7
        });
        assert_eq!(job.label, "square");
        let progress = job.progress.clone();
        assert_eq!(job.wait(), Some(49));
        assert_eq!(progress.get(), 1.0);
    }

    #[test]
    fn panicking_job_is_dead_not_hung() {
        let mut job: Job<u32> = Job::spawn("boom", None, |_| panic!("worker failure"));
        let t0 = Instant::now();
        loop {
            match job.poll() {
                JobPoll::Running => {
                    assert!(t0.elapsed().as_secs() < 10, "job neither finished nor died");
                    std::thread::sleep(std::time::Duration::from_millis(5));
                }
                JobPoll::Died => break,
                JobPoll::Done(v) => panic!("a panicking job returned {v}"),
            }
        }
    }
}
