//! What goes to the GPU when: the two slots' tables (or, for an edit, the basis evaluation's
//! few numbers), the environment, and offscreen renders (tests, export).

use crate::app::EditorApp;
use crate::backend::BasisEvaluation;
use crate::preview::envmap::PreviewEnv;
use crate::preview::sphere::{Slot, SphereRenderer};
use crate::preview::uniforms::ShadeParams;
use anyhow::Context as _;
use std::sync::Arc;
use std::time::Instant;

/// What [`EditorApp::upload_evaluation`] put in place.
struct EvalUpload {
    eval: (BasisEvaluation, usize, f32),
    eval_ms: f64,
}

impl EditorApp {
    /// Upload changed tables and the environment to the GPU.
    pub(crate) fn sync_gpu(&mut self) {
        let Some(rs) = self.render_state.clone() else {
            return;
        };
        let versions = [self.session.original_version, self.session.edited_version];
        let mut errors = Vec::new();
        {
            let mut renderer = rs.renderer.write();
            let Some(r) = renderer.callback_resources.get_mut::<SphereRenderer>() else {
                return;
            };
            if !self.env.uploaded {
                let smooth = &self.env.lighting.smooth;
                r.set_environment(
                    &rs.device,
                    &rs.queue,
                    smooth.width as u32,
                    smooth.height as u32,
                    &smooth.to_rgba(),
                );
                self.env.uploaded = true;
            }
            for slot in Slot::ALL {
                let k = slot as usize;
                if self.uploaded_versions[k] == versions[k] {
                    continue;
                }
                if slot == Slot::Edited && self.gpu_reconstruction {
                    let t_eval = Instant::now();
                    match self.upload_evaluation(r, &rs) {
                        Ok(Some(done)) => {
                            self.gpu_eval = Some(done.eval);
                            if let Some(b) = &mut self.bench {
                                b.eval_ms.push(done.eval_ms);
                                b.frame_core_ms += done.eval_ms;
                                b.upload_ms
                                    .push(t_eval.elapsed().as_secs_f64() * 1e3 - done.eval_ms);
                            }
                            self.uploaded_versions[k] = versions[k];
                            continue;
                        }
                        Ok(None) => {}
                        Err(e) => {
                            // Fall back to tables for the rest of the run.
                            errors.push(format!("GPU reconstruction unavailable: {e}"));
                            self.gpu_reconstruction = false;
                        }
                    }
                }
                let t_build = Instant::now();
                let table = match slot {
                    Slot::Original => self.session.original.clone(),
                    Slot::Edited => self.session.edited(),
                };
                if slot == Slot::Edited {
                    self.gpu_eval = None;
                    // An unedited state shows the original itself: when the slot already holds
                    // it (basis mode keeps it there), there is nothing to upload.
                    let is_original = matches!(
                        (&table, &self.session.original),
                        (Some(t), Some(o)) if Arc::ptr_eq(t, o)
                    );
                    let ov = self.session.original_version;
                    if is_original && self.edited_slot_original == Some(ov) {
                        self.uploaded_versions[k] = versions[k];
                        continue;
                    }
                    self.edited_slot_original = is_original.then_some(ov);
                }
                if let Some(b) = &mut self.bench
                    && slot == Slot::Edited
                {
                    b.table_ms.push(t_build.elapsed().as_secs_f64() * 1e3);
                }
                let t0 = Instant::now();
                if let Err(e) = r.upload_table(&rs.device, &rs.queue, slot, table.as_deref()) {
                    errors.push(e.to_string());
                }
                if let Some(b) = &mut self.bench
                    && slot == Slot::Edited
                {
                    b.upload_ms.push(t0.elapsed().as_secs_f64() * 1e3);
                }
                self.uploaded_versions[k] = versions[k];
            }
        }
        for e in errors {
            self.error(e);
        }
    }

    /// Put what the GPU needs to evaluate the current edit from the basis in place: the basis
    /// (once per model set), the material's residual and its original table (once per
    /// material); per edit only the evaluation's numbers change. `Ok(None)`: this state is not
    /// evaluated from a basis (no backend, an unedited state, or a backend without it).
    fn upload_evaluation(
        &mut self,
        r: &mut SphereRenderer,
        rs: &egui_wgpu::RenderState,
    ) -> Result<Option<EvalUpload>, String> {
        let Some(b) = self.session.backend.as_deref() else {
            return Ok(None);
        };
        let t = Instant::now();
        let Some(eval) = b.evaluation() else {
            return Ok(None);
        };
        let eval_ms = t.elapsed().as_secs_f64() * 1e3;
        let (Some(gb), Some(res)) = (b.gpu_basis(eval.basis), b.residual(eval.basis)) else {
            return Ok(None);
        };
        r.set_basis(&rs.device, Arc::as_ptr(&gb) as usize, &gb)
            .map_err(|e| e.to_string())?;
        let ov = self.session.original_version;
        r.set_residual(&rs.device, &rs.queue, eval.basis, ov, res)
            .map_err(|e| e.to_string())?;
        if self.edited_slot_original != Some(ov) {
            r.upload_table(
                &rs.device,
                &rs.queue,
                Slot::Edited,
                self.session.original.as_deref(),
            )
            .map_err(|e| e.to_string())?;
            self.edited_slot_original = Some(ov);
        }
        if !r.basis_ready(eval.basis) {
            return Err("basis buffers missing after upload".into());
        }
        Ok(Some(EvalUpload {
            eval: (eval, gb.row_count, gb.eps),
            eval_ms,
        }))
    }

    /// The edited slot's basis evaluation for uniforms (`None`: table mode).
    pub(crate) fn gpu_eval_binding(&self) -> Option<(&BasisEvaluation, usize, f32)> {
        self.gpu_eval
            .as_ref()
            .map(|(e, rows, eps)| (e, *rows, *eps))
    }

    /// Render the edited (or original) sphere offscreen at `size` pixels, linear RGBA.
    pub fn render_offscreen(&mut self, slot: Slot, size: u32) -> anyhow::Result<Vec<[f32; 4]>> {
        let params = self.shade_params();
        self.render_offscreen_with(slot, &params, size)
    }

    /// Render `slot` offscreen with `params` at `size` pixels, linear RGBA (the environment
    /// fully refined).
    pub(crate) fn render_offscreen_with(
        &mut self,
        slot: Slot,
        params: &ShadeParams,
        size: u32,
    ) -> anyhow::Result<Vec<[f32; 4]>> {
        self.sync_gpu();
        let rs = self.render_state.as_ref().context("no GPU renderer")?;
        let mut renderer = rs.renderer.write();
        let r = renderer
            .callback_resources
            .get_mut::<SphereRenderer>()
            .context("preview resources missing")?;
        let eval = match slot {
            Slot::Edited => self
                .gpu_eval
                .as_ref()
                .map(|(e, rows, eps)| (e, *rows, *eps)),
            Slot::Original => None,
        };
        r.render_offscreen(&rs.device, &rs.queue, slot, params, size, eval)
    }

    /// Whether a preview sphere is still being refined (environment samples accumulating).
    pub fn preview_refining(&self) -> bool {
        let Some(rs) = &self.render_state else {
            return false;
        };
        let renderer = rs.renderer.read();
        renderer
            .callback_resources
            .get::<SphereRenderer>()
            .is_some_and(|r| r.refining())
    }
}
