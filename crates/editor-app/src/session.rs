//! The editing session as the app holds it: the loaded material, its editing backend (the method),
//! change counters the preview uses to know when to re-upload, timing of the last edit, which
//! attribute each undo step moved (so a reset can be exact), and the edited materials put aside
//! when another one is opened (each keeps its undo history). No UI state and no GPU handles
//! live here.

use crate::backend::{BackendFactory, EditBackend, EditOutcome, Holds};
use crate::material::LoadedMaterial;
use crate::state::MaterialSource;
use brdf_core::table::BrdfTable;
use softpca::Attribute;
use softpca_perceptual::attributes::ATTRIBUTE_COUNT;
use std::collections::VecDeque;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How many edited materials keep their undo history after another one is opened.
pub const KEPT_MATERIALS: usize = 8;

/// An edited material put aside, with its editing backend (and so its undo history).
pub struct Kept {
    /// Where it came from.
    pub source: MaterialSource,
    /// The table as loaded.
    pub original: Arc<BrdfTable>,
    /// Its backend, history included.
    pub backend: Box<dyn EditBackend>,
    /// Its step log (see [`Session::steps`]).
    steps: Vec<Option<Attribute>>,
    cursor: usize,
}

/// The material being edited.
#[derive(Default)]
pub struct Session {
    /// Where the material came from.
    pub source: Option<MaterialSource>,
    /// The table as loaded.
    pub original: Option<Arc<BrdfTable>>,
    /// The editing method for this material, once models are ready.
    pub backend: Option<Box<dyn EditBackend>>,
    /// Why there is no backend (models missing, training, error).
    pub backend_note: Option<String>,
    /// Bumped when the original table changes.
    pub original_version: u64,
    /// Bumped when the edited table changes.
    pub edited_version: u64,
    /// Duration of the last edit call (solve + reconstruction, CPU side).
    pub last_edit_time: Option<Duration>,
    /// When the last edit finished (the preview reports upload-to-draw latency from here).
    pub last_edit_at: Option<Instant>,
    /// Undo depth at the start of the current slider gesture.
    gesture_start: Option<usize>,
    /// Steps pushed during the current gesture.
    gesture_steps: usize,
    /// Per undo step, the attribute it moved (`None`: a pick or a reset of several); mirrors the
    /// backend's history, the current state after `cursor` steps.
    steps: Vec<Option<Attribute>>,
    cursor: usize,
    /// Edited materials put aside (most recent last).
    kept: VecDeque<Kept>,
}

impl Session {
    /// Replace the material; opens a backend with `factory` when given. The material shown so
    /// far is kept with its history when it has edits; returns the source of a kept material
    /// whose history had to be dropped to make room (more than [`KEPT_MATERIALS`]).
    pub fn set_material(
        &mut self,
        loaded: LoadedMaterial,
        factory: Option<&dyn BackendFactory>,
    ) -> Option<MaterialSource> {
        let dropped = self.keep_current();
        self.source = Some(loaded.source);
        self.original = Some(loaded.table.clone());
        self.backend = None;
        self.backend_note = None;
        self.steps.clear();
        self.cursor = 0;
        if let Some(f) = factory {
            self.attach(f);
        }
        self.original_version += 1;
        self.edited_version += 1;
        dropped
    }

    /// Put the current material aside when it has edits (undo possible).
    fn keep_current(&mut self) -> Option<MaterialSource> {
        let edited = self.backend.as_ref().is_some_and(|b| b.can_undo());
        let (Some(source), Some(original)) = (self.source.clone(), self.original.clone()) else {
            return None;
        };
        let backend = self.backend.take()?;
        if !edited {
            return None;
        }
        self.kept.retain(|k| k.source != source);
        self.kept.push_back(Kept {
            source,
            original,
            backend,
            steps: std::mem::take(&mut self.steps),
            cursor: self.cursor,
        });
        (self.kept.len() > KEPT_MATERIALS)
            .then(|| self.kept.pop_front().map(|k| k.source))
            .flatten()
    }

    /// Whether `source` was put aside with edits (opening it again resumes them).
    pub fn has_kept_edits(&self, source: &MaterialSource) -> bool {
        self.kept.iter().any(|k| &k.source == source)
    }

    /// Whether the current material has edits (something to undo).
    pub fn has_edits(&self) -> bool {
        self.backend.as_ref().is_some_and(|b| b.can_undo())
    }

    /// Resume a material put aside: it becomes current with its history; the current one is put
    /// aside in turn. False when `source` was not kept (load it instead).
    pub fn resume_kept(&mut self, source: &MaterialSource) -> bool {
        let Some(i) = self.kept.iter().position(|k| &k.source == source) else {
            return false;
        };
        let Some(k) = self.kept.remove(i) else {
            return false;
        };
        self.keep_current();
        self.source = Some(k.source);
        self.original = Some(k.original);
        self.backend = Some(k.backend);
        self.backend_note = None;
        self.steps = k.steps;
        self.cursor = k.cursor;
        self.original_version += 1;
        self.edited_version += 1;
        true
    }

    /// The attribute each step up to the current state moved (`None`: several at once).
    pub fn steps(&self) -> &[Option<Attribute>] {
        &self.steps[..self.cursor.min(self.steps.len())]
    }

    fn push_step(&mut self, step: Option<Attribute>) {
        self.steps.truncate(self.cursor);
        self.steps.push(step);
        self.cursor = self.steps.len();
    }

    /// Go back to the material as loaded, bit for bit (every step stays redoable); true when
    /// something changed.
    pub fn reset_all(&mut self) -> bool {
        let mut any = false;
        while self.undo() {
            any = true;
        }
        any
    }

    /// Return `attribute` to the loaded material's value. When every step so far moved only
    /// this attribute, that is the loaded material itself (exact, by undoing to the start);
    /// otherwise an edit towards the original value (`holds` as for a slider edit).
    /// `Ok(None)`: exact.
    pub fn reset_attribute(
        &mut self,
        attribute: Attribute,
        holds: &Holds,
    ) -> Result<Option<EditOutcome>, String> {
        let only_this = self.steps().iter().all(|s| *s == Some(attribute));
        if only_this {
            self.reset_all();
            return Ok(None);
        }
        let b = self.backend.as_ref().ok_or("no editing backend")?;
        let target = b.original_attributes()[attribute.index()];
        self.edit(attribute, target, holds).map(Some)
    }

    /// Open a backend for the current material (models became ready after loading).
    pub fn attach(&mut self, factory: &dyn BackendFactory) {
        self.steps.clear();
        self.cursor = 0;
        if let Some(t) = &self.original {
            match factory.open(t.clone()) {
                Ok(b) => {
                    self.backend = Some(b);
                    self.backend_note = None;
                }
                Err(e) => self.backend_note = Some(format!("editing unavailable: {e}")),
            }
            self.edited_version += 1;
        }
    }

    /// The table to show as "edited" (the original until a backend exists).
    pub fn edited(&self) -> Option<Arc<BrdfTable>> {
        match &self.backend {
            Some(b) => Some(b.table()),
            None => self.original.clone(),
        }
    }

    /// Current attribute values, if a backend exists.
    pub fn attributes(&self) -> Option<[f64; ATTRIBUTE_COUNT]> {
        self.backend.as_ref().map(|b| b.attributes())
    }

    /// Run an edit.
    pub fn edit(
        &mut self,
        attribute: Attribute,
        target: f64,
        holds: &Holds,
    ) -> Result<EditOutcome, String> {
        let b = self.backend.as_mut().ok_or("no editing backend")?;
        let t0 = Instant::now();
        // Inside a gesture every edit starts again from the gesture's start, so a whole drag is one
        // undo step and the result depends only on where the slider is, not on the drag's history.
        let regesture = self.gesture_start.is_some() && self.gesture_steps > 0;
        if regesture && b.undo() {
            self.cursor = self.cursor.saturating_sub(1);
        }
        let out = b.edit(attribute, target, holds)?;
        self.push_step(Some(attribute));
        self.last_edit_time = Some(t0.elapsed());
        self.last_edit_at = Some(Instant::now());
        self.edited_version += 1;
        if self.gesture_start.is_some() {
            self.gesture_steps += 1;
        }
        Ok(out)
    }

    /// Start a slider gesture: the edits until [`Session::end_gesture`] undo as one step.
    pub fn begin_gesture(&mut self) {
        self.gesture_start = Some(0);
        self.gesture_steps = 0;
    }

    /// End a gesture (its edits already form one undo step).
    pub fn end_gesture(&mut self) {
        self.gesture_start = None;
        self.gesture_steps = 0;
    }

    /// Steps pushed in the running gesture (0 when none).
    pub fn gesture_steps(&self) -> usize {
        self.gesture_steps
    }

    /// Undo; true when something changed.
    pub fn undo(&mut self) -> bool {
        let done = self.backend.as_mut().is_some_and(|b| b.undo());
        if done {
            self.edited_version += 1;
            self.cursor = self.cursor.saturating_sub(1);
        }
        done
    }

    /// Redo; true when something changed.
    pub fn redo(&mut self) -> bool {
        let done = self.backend.as_mut().is_some_and(|b| b.redo());
        if done {
            self.edited_version += 1;
            if self.cursor < self.steps.len() {
                self.cursor += 1;
            } else {
                // A step the log does not know (should not happen): treat it as a pick.
                self.steps.push(None);
                self.cursor = self.steps.len();
            }
        }
        done
    }

    /// Jump to a picked point.
    pub fn jump_to(
        &mut self,
        basis: softpca::BasisKind,
        point: softpca_edit::polytope::Vec5,
    ) -> Result<(), String> {
        let b = self.backend.as_mut().ok_or("no editing backend")?;
        b.jump_to(basis, point)?;
        self.push_step(None);
        self.edited_version += 1;
        Ok(())
    }
}
