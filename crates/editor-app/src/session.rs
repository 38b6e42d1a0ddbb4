//! The editing session as the app holds it: the loaded material, its editing backend (the method),
//! change counters the preview uses to know when to re-upload, and timing of the last edit.
//! No UI state and no GPU handles live here.

use crate::backend::{ATTRIBUTE_COUNT, Attribute, BackendFactory, EditBackend, EditOutcome};
use crate::material::LoadedMaterial;
use crate::state::MaterialSource;
use brdf_core::BrdfTable;
use std::sync::Arc;
use std::time::{Duration, Instant};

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
}

impl Session {
    /// Replace the material; opens a backend with `factory` when given.
    pub fn set_material(&mut self, loaded: LoadedMaterial, factory: Option<&dyn BackendFactory>) {
        self.source = Some(loaded.source);
        self.original = Some(loaded.table.clone());
        self.backend = None;
        self.backend_note = None;
        if let Some(f) = factory {
            self.attach(f);
        }
        self.original_version += 1;
        self.edited_version += 1;
    }

    /// Open a backend for the current material (models became ready after loading).
    pub fn attach(&mut self, factory: &dyn BackendFactory) {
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
        hold_others: f64,
    ) -> Result<EditOutcome, String> {
        let b = self.backend.as_mut().ok_or("no editing backend")?;
        let t0 = Instant::now();
        // Inside a gesture every edit starts again from the gesture's start, so a whole drag is one
        // undo step and the result depends only on where the slider is, not on the drag's history.
        if self.gesture_start.is_some() && self.gesture_steps > 0 {
            b.undo();
        }
        let out = b.edit(attribute, target, hold_others)?;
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
        }
        done
    }

    /// Redo; true when something changed.
    pub fn redo(&mut self) -> bool {
        let done = self.backend.as_mut().is_some_and(|b| b.redo());
        if done {
            self.edited_version += 1;
        }
        done
    }

    /// Jump to a picked point.
    pub fn jump_to(
        &mut self,
        basis: crate::backend::BasisKind,
        point: crate::backend::Point,
    ) -> Result<(), String> {
        let b = self.backend.as_mut().ok_or("no editing backend")?;
        b.jump_to(basis, point)?;
        self.edited_version += 1;
        Ok(())
    }
}
