//! The [`EditorApp`]: its state, how the actions the panels return are applied, the background
//! jobs (material loads, model training, the path-traced preview) and eframe's `App` glue. The
//! frame (`ui_root`: panels and their inputs) is in [`crate::frame`], the view sizes in
//! [`crate::layout`], GPU uploads in [`crate::gpu_sync`], frame timing and the benchmark in
//! [`crate::bench`](mod@crate::bench).

use crate::backend::{BackendFactory, BasisEvaluation};
use crate::bench::state::{Bench, FrameStats};
use crate::jobs::{Job, JobPoll};
use crate::layout::LayoutSizes;
use crate::material::{LoadedMaterial, MaterialLibrary};
use crate::panels::sliders::Shortfall;
use crate::panels::{self, Action};
use crate::preview::sphere::Slot;
use crate::preview::uniforms::{DirectionalLight, ShadeParams};
use crate::session::Session;
use crate::state::{CompareMode, MaterialSource, UiState};
use crate::{AppOptions, Level, Message, backend, state};
use anyhow::Context as _;
use brdf_core::envmap::EnvMap;
use softpca::Attribute;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Where the editing models stand.
pub enum ModelState {
    /// Not available, with the reason.
    Unavailable(String),
    /// Being trained or loaded.
    Loading(Job<Result<Arc<dyn BackendFactory>, String>>),
    /// Ready.
    Ready(Arc<dyn BackendFactory>),
}

pub(crate) struct EnvState {
    /// The map split for lighting (its smooth part is what the GPU gets).
    pub(crate) lighting: crate::preview::env_light::EnvLighting,
    /// The whole map (what the path-traced preview integrates).
    pub(crate) map: Arc<EnvMap>,
    /// Bumped when the map changes.
    pub(crate) generation: u64,
    pub(crate) uploaded: bool,
    pub(crate) path: Option<PathBuf>,
    /// The path field's text.
    pub(crate) text: String,
}

/// How long a changed scene must stay unchanged before the path-traced preview restarts.
pub const PATH_TRACE_SETTLE: Duration = Duration::from_millis(150);

/// The editor application.
pub struct EditorApp {
    /// Persisted UI state.
    pub ui_state: UiState,
    /// The material being edited.
    pub session: Session,
    /// Editing models.
    pub models: ModelState,
    /// In-app messages (newest last).
    pub messages: Vec<Message>,
    /// Frame timing.
    pub frame_stats: FrameStats,
    /// The last edit, when it stopped short of the requested value (the slider's ghost mark).
    pub shortfall: Option<Shortfall>,
    /// The help overlay is open.
    pub help_open: bool,
    /// A Save whose file exists, waiting for the user to replace it or take a new name.
    pub pending_save: Option<crate::export::PendingSave>,
    /// The sizes the last frame laid out with.
    pub layout: Option<LayoutSizes>,
    /// Where the last frame drew the preview spheres (one in the split view).
    pub sphere_rects: Vec<egui::Rect>,
    pub(crate) render_state: Option<egui_wgpu::RenderState>,
    pub(crate) library: MaterialLibrary,
    pub(crate) reference_names: Result<Vec<String>, String>,
    pub(crate) load_job: Option<Job<anyhow::Result<LoadedMaterial>>>,
    pub(crate) uploaded_versions: [u64; 2],
    /// The edit the preview evaluates from the basis on the GPU (with that basis' row count and
    /// ε), or `None`: the edited slot holds the edited table.
    pub(crate) gpu_eval: Option<(BasisEvaluation, usize, f32)>,
    /// The original version whose table sits in the edited slot (for basis-mode validity).
    pub(crate) edited_slot_original: Option<u64>,
    /// Evaluate edits on the GPU from the basis (off: upload a table per edit).
    pub(crate) gpu_reconstruction: bool,
    pub(crate) env: EnvState,
    pub(crate) slices: panels::slices::SliceViews,
    pub(crate) overwrite_input: bool,
    pub(crate) demo_backend: bool,
    /// See [`AppOptions::host_clears_background`].
    pub(crate) host_clears_background: bool,
    /// A fixed sphere size (`--preview-size`), else scaled with the window.
    pub(crate) fixed_preview: Option<f32>,
    pub(crate) bench: Option<Bench>,
    ctx: Option<egui::Context>,
    /// `--window-size`: applied on the first frame (eframe restores the remembered geometry
    /// over the initial size).
    pub(crate) pending_window_size: Option<[f32; 2]>,
    /// The working folder outputs default to.
    working_dir: PathBuf,
    /// The path-traced previews of A and B (refined in the background when
    /// [`UiState::path_traced`]), indexed by [`Slot`].
    pub path_traced: [crate::preview::pathtrace::PathTracedPreview; 2],
    /// Pixels of the path-traced image's side (the sphere's, capped).
    pub(crate) path_traced_px: usize,
    /// A changed scene and since when it has not changed again (the path-traced preview
    /// restarts once it has settled).
    path_traced_pending: [Option<(u64, Instant)>; 2],
}

/// An error as one line: the context chain joined by ": ", without a cause repeated when the
/// message above it already contains it (an I/O error quoted by its MERL error, say).
pub fn one_line(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.contains(&text) {
            continue;
        }
        // The cause may repeat what is already said in its own words ("path: x" under "opening
        // path"): drop a leading part already shown.
        let shown = text
            .split_once(": ")
            .filter(|(head, _)| out.contains(head))
            .map(|(_, rest)| rest.to_string())
            .unwrap_or(text);
        if out.contains(&shown) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&shown);
    }
    out
}

impl EditorApp {
    /// Build the app. `render_state` is eframe's (or a test harness's); the preview's GPU
    /// resources are registered in its renderer. `ctx` is used by background jobs to wake the UI.
    pub fn new(
        options: AppOptions,
        restored: Option<UiState>,
        render_state: Option<egui_wgpu::RenderState>,
        ctx: Option<egui::Context>,
    ) -> EditorApp {
        let mut ui_state = restored.unwrap_or_default();
        if options.show_timings {
            ui_state.show_details = true;
        }
        if options.environment {
            ui_state.env_enabled = true;
        }
        if options.path_traced {
            ui_state.path_traced = true;
        }
        if let Some(rs) = &render_state {
            let mut r = crate::preview::sphere::SphereRenderer::new(
                &rs.device,
                &rs.queue,
                rs.target_format,
            );
            r.set_repaint_context(ctx.clone());
            rs.renderer.write().callback_resources.insert(r);
        }
        let library = MaterialLibrary::new(options.grid);
        let reference_names = library.reference_names().map_err(|e| one_line(&e));
        let models = if options.demo_backend {
            ModelState::Ready(Arc::new(backend::fake::FakeFactory))
        } else {
            let grid = library.grid();
            let cache = options.cache_dir.clone();
            ModelState::Loading(Job::spawn(
                "loading the editing models (trained on first run, about 2 minutes)",
                ctx.clone(),
                move |p| backend::real::load_models(grid, cache.as_deref(), p),
            ))
        };
        let sky = crate::preview::envmap::procedural_sky(256);
        let mut app = EditorApp {
            ui_state,
            session: Session::default(),
            models,
            messages: Vec::new(),
            frame_stats: FrameStats::default(),
            shortfall: None,
            help_open: false,
            pending_save: None,
            layout: None,
            sphere_rects: Vec::new(),
            render_state,
            library,
            reference_names,
            load_job: None,
            uploaded_versions: [u64::MAX; 2],
            gpu_eval: None,
            edited_slot_original: None,
            gpu_reconstruction: options.gpu_reconstruction,
            env: EnvState {
                lighting: crate::preview::env_light::split_environment(&sky),
                map: Arc::new(sky),
                generation: 0,
                uploaded: false,
                path: None,
                text: String::new(),
            },
            slices: Default::default(),
            overwrite_input: false,
            demo_backend: options.demo_backend,
            host_clears_background: options.host_clears_background,
            fixed_preview: options.preview_size.map(|p| p.clamp(64.0, 1024.0)),
            bench: options.bench_frames.map(Bench::new),
            pending_window_size: options.window_size,
            ctx,
            working_dir: std::env::current_dir().unwrap_or_else(|_| PathBuf::from(".")),
            path_traced: Default::default(),
            path_traced_px: 0,
            path_traced_pending: [None, None],
        };
        if let Some(p) = app.ui_state.env_path.clone() {
            app.load_env(&p);
        }
        let start = options
            .start_material
            .or_else(|| app.ui_state.last_material.clone())
            .unwrap_or_else(|| MaterialSource::Analytic("red plastic".into()));
        app.request_load(start);
        app
    }

    /// Whether a material load is running.
    pub fn is_loading(&self) -> bool {
        self.load_job.is_some()
    }

    /// Block until the running load (if any) ends and apply it (tests and tools).
    pub fn wait_for_load(&mut self) {
        if let Some(job) = self.load_job.take() {
            match job.wait() {
                Some(r) => self.finish_load(r),
                None => self.error("the loading thread died".into()),
            }
        }
    }

    /// Block until the models are loaded or trained (tests and tools; the UI polls instead).
    pub fn wait_for_models(&mut self) {
        let models = std::mem::replace(&mut self.models, ModelState::Unavailable(String::new()));
        self.models = match models {
            ModelState::Loading(job) => match job.wait() {
                Some(Ok(f)) => {
                    self.session.attach(f.as_ref());
                    ModelState::Ready(f)
                }
                Some(Err(e)) => {
                    self.error(e.clone());
                    ModelState::Unavailable(e)
                }
                None => ModelState::Unavailable("model training stopped unexpectedly".into()),
            },
            other => other,
        };
    }

    /// Whether the preview currently evaluates the edit from the basis on the GPU (rather than
    /// drawing a table built on the CPU).
    pub fn preview_evaluates_on_gpu(&self) -> bool {
        self.gpu_eval.is_some()
    }

    /// Switch between evaluating edits on the GPU (on, the default) and uploading CPU-built
    /// tables; the preview is refreshed on the next frame.
    pub fn set_gpu_reconstruction(&mut self, on: bool) {
        self.gpu_reconstruction = on;
        self.uploaded_versions[Slot::Edited as usize] = u64::MAX;
    }

    /// Set the working folder output paths default to (tests; the app uses the process's).
    pub fn set_working_dir(&mut self, dir: PathBuf) {
        self.working_dir = dir;
        self.ui_state.save_path.clear();
        self.ui_state.export_path.clear();
        self.derive_output_paths();
    }

    pub(crate) fn info(&mut self, text: String) {
        tracing::info!("{text}");
        self.push_message(Level::Info, text);
    }

    pub(crate) fn error(&mut self, text: String) {
        tracing::warn!("{text}");
        self.push_message(Level::Error, text);
    }

    fn push_message(&mut self, level: Level, text: String) {
        // One message per failure: the same text twice in a row is said once.
        if self
            .messages
            .last()
            .is_some_and(|m| m.level == level && m.text == text)
        {
            return;
        }
        self.messages.push(Message { level, text });
    }

    /// Start loading a material on a worker thread; a material put aside with edits is resumed
    /// at once instead.
    pub fn request_load(&mut self, source: MaterialSource) {
        if self.session.source.as_ref() == Some(&source) && self.session.backend.is_some() {
            return;
        }
        if self.session.has_kept_edits(&source) {
            let had_edits = self.session.has_edits();
            let from = self.session.source.as_ref().map(|s| s.display_name());
            if self.session.resume_kept(&source) {
                self.after_material_change();
                let mut text = format!("resumed {} with its edits", source.display_name());
                if let (true, Some(f)) = (had_edits, from) {
                    text.push_str(&format!(" ({f} keeps its edits too)"));
                }
                self.info(text);
                return;
            }
        }
        if self.load_job.is_some() {
            self.error("a material is already loading".into());
            return;
        }
        let lib = self.library.clone();
        let label = format!("loading {}", source.display_name());
        self.load_job = Some(Job::spawn(label, self.ctx.clone(), move |p| {
            lib.load(&source, p)
        }));
    }

    fn after_material_change(&mut self) {
        self.ui_state.last_material = self.session.source.clone();
        self.shortfall = None;
        self.derive_output_paths();
    }

    /// Save and export paths for the current material (see
    /// [`panels::toolbar::derived_output_paths`]).
    fn derive_output_paths(&mut self) {
        let Some(src) = &self.session.source else {
            return;
        };
        let (save, export) = panels::toolbar::derived_output_paths(
            &src.file_stem(),
            &self.ui_state.save_path,
            &self.ui_state.export_path,
            &self.working_dir,
        );
        self.ui_state.save_path = save;
        self.ui_state.export_path = export;
    }

    fn finish_load(&mut self, result: anyhow::Result<LoadedMaterial>) {
        match result {
            Ok(m) => {
                let name = m.source.display_name();
                let factory = match &self.models {
                    ModelState::Ready(f) => Some(f.clone()),
                    _ => None,
                };
                let leaving = self
                    .session
                    .has_edits()
                    .then(|| self.session.source.as_ref().map(|s| s.display_name()))
                    .flatten();
                let dropped = self.session.set_material(m, factory.as_deref());
                self.after_material_change();
                if let Some(note) = self.session.backend_note.clone() {
                    self.error(note);
                }
                let mut text = format!("loaded {name}");
                if let Some(l) = leaving {
                    text.push_str(&format!(" ({l} keeps its edits: open it again to resume)"));
                }
                self.info(text);
                if let Some(d) = dropped {
                    self.error(format!(
                        "the edits of {} were let go: the editor keeps those of the last {} \
                         materials",
                        d.display_name(),
                        crate::session::KEPT_MATERIALS
                    ));
                }
            }
            Err(e) => self.error(one_line(&e)),
        }
    }

    pub(crate) fn poll_jobs(&mut self) {
        if let Some(job) = &mut self.load_job {
            match job.poll() {
                JobPoll::Running => {}
                JobPoll::Done(r) => {
                    self.load_job = None;
                    self.finish_load(r);
                }
                JobPoll::Died => {
                    self.load_job = None;
                    self.error("the loading thread stopped unexpectedly".into());
                }
            }
        }
        let mut ready = None;
        if let ModelState::Loading(job) = &mut self.models {
            match job.poll() {
                JobPoll::Running => {}
                JobPoll::Done(Ok(f)) => ready = Some(Ok(f)),
                JobPoll::Done(Err(e)) => ready = Some(Err(e)),
                JobPoll::Died => ready = Some(Err("model training stopped unexpectedly".into())),
            }
        }
        match ready {
            Some(Ok(f)) => {
                self.session.attach(f.as_ref());
                self.models = ModelState::Ready(f);
            }
            Some(Err(e)) => {
                self.error(e.clone());
                self.models = ModelState::Unavailable(e);
            }
            None => {}
        }
    }

    fn load_env(&mut self, path: &Path) {
        match crate::preview::envmap::load_exr(path) {
            Ok(m) => {
                self.env.lighting = crate::preview::env_light::split_environment(&m);
                self.env.map = Arc::new(m);
                self.env.generation += 1;
                self.env.uploaded = false;
                self.env.path = Some(path.to_path_buf());
                self.env.text = path.display().to_string();
                self.ui_state.env_path = Some(path.to_path_buf());
            }
            Err(e) => {
                self.error(one_line(&e));
                self.ui_state.env_path = None;
            }
        }
    }

    /// Shading parameters from the UI state.
    pub fn shade_params(&self) -> ShadeParams {
        let s = &self.ui_state;
        let mut lights = vec![DirectionalLight {
            dir_view: s.light_dir,
            irradiance_rgb: [s.light_intensity; 3],
        }];
        if s.fill_light {
            let d = glam::Vec3::new(
                -s.light_dir[0],
                -0.3 * s.light_dir[1],
                s.light_dir[2].abs().max(0.4),
            )
            .normalize();
            lights.push(DirectionalLight {
                dir_view: [d.x, d.y, d.z],
                irradiance_rgb: [brdf_core::render::DEFAULT_FILL_RATIO as f32 * s.light_intensity;
                    3],
            });
        }
        if s.env_enabled {
            // The environment's compact bright sources as lights; the rest is integrated.
            lights.extend(self.env.lighting.lights.iter().map(|l| DirectionalLight {
                dir_view: l.dir_view,
                irradiance_rgb: l.irradiance_rgb.map(|c| c * s.env_intensity),
            }));
        }
        ShadeParams {
            lights,
            exposure: 2f32.powf(s.exposure_ev),
            env_background: s.env_enabled,
            env_lighting: s.env_enabled,
            env_intensity: s.env_intensity,
            // A dark grey so the limb of dark materials stays visible (exports use black).
            background_rgb: [0.045; 3],
            // The unit sphere fills the view, as in brdf-core's CPU renderer.
            radius: 1.0,
        }
    }

    /// What the next edit holds: the others' weight, the pinned sliders, body and class.
    fn holds(&self) -> backend::Holds {
        let s = &self.ui_state;
        backend::Holds {
            others: if s.hold_others {
                f64::from(s.hold_weight)
            } else {
                0.0
            },
            pins: s.pinned,
            body: s.keep_body,
            class: s.keep_class,
        }
    }

    fn note_outcome(&mut self, attribute: Attribute, out: &backend::EditOutcome) {
        self.shortfall = match &out.stop_reason {
            Some(reason) if out.stopped_short() => Some(Shortfall {
                attribute,
                requested: out.requested,
                reached: out.reached,
                reason: reason.clone(),
            }),
            _ => None,
        };
    }

    /// Whether `action` starts something new the status bar should speak about (the message
    /// of an earlier action is then stale and goes).
    fn retires_messages(action: &Action) -> bool {
        matches!(
            action,
            Action::Load(_)
                | Action::Edit { .. }
                | Action::BeginGesture
                | Action::Reset(_)
                | Action::ResetAll
                | Action::Undo
                | Action::Redo
                | Action::JumpTo { .. }
                | Action::Save
                | Action::Export { .. }
                | Action::LoadEnvironment(_)
        )
    }

    /// What an undo or redo step changed, in words (from the session's step log).
    fn step_words(step: Option<Option<Attribute>>) -> String {
        match step {
            Some(Some(a)) => format!("the {} edit", a.label()),
            Some(None) => "a pick or reset".into(),
            None => "a step".into(),
        }
    }

    pub(crate) fn apply(&mut self, action: Action) {
        // A drag's own edits belong to the gesture that started it: only its start retires.
        let in_gesture = self.session.gesture_steps() > 0;
        if Self::retires_messages(&action) && !(in_gesture && matches!(action, Action::Edit { .. }))
        {
            self.messages.clear();
        }
        match action {
            Action::Load(src) => self.request_load(src),
            Action::Edit { attribute, target } => {
                let holds = self.holds();
                match self.session.edit(attribute, target, &holds) {
                    Ok(out) => self.note_outcome(attribute, &out),
                    Err(e) => self.error(format!("edit {}: {e}", attribute.label())),
                }
            }
            Action::BeginGesture => self.session.begin_gesture(),
            Action::EndGesture => self.session.end_gesture(),
            Action::Reset(attr) => {
                let holds = self.holds();
                match self.session.reset_attribute(attr, &holds) {
                    Ok(Some(out)) => self.note_outcome(attr, &out),
                    Ok(None) => self.shortfall = None,
                    Err(e) => self.error(format!("reset {}: {e}", attr.label())),
                }
            }
            Action::ResetAll => {
                if self.session.reset_all() {
                    self.shortfall = None;
                    self.info("back to the material as loaded (Redo brings the edits back)".into());
                }
            }
            Action::Undo => {
                let step = self.session.steps().last().copied();
                if self.session.undo() {
                    self.shortfall = None;
                    self.info(format!("undid {}", Self::step_words(step)));
                }
            }
            Action::Redo => {
                if self.session.redo() {
                    self.shortfall = None;
                    let step = self.session.steps().last().copied();
                    self.info(format!("redid {}", Self::step_words(step)));
                }
            }
            Action::JumpTo { basis, point } => {
                self.shortfall = None;
                if let Err(e) = self.session.jump_to(basis, point) {
                    self.error(format!("pick: {e}"));
                }
            }
            Action::Save => {
                let p = PathBuf::from(self.ui_state.save_path.trim());
                if p.as_os_str().is_empty() {
                    self.error("the Save MERL field is empty: enter a file name".into());
                } else if p.exists() {
                    // Never replaced without asking: the prompt offers replace or a new name.
                    self.pending_save = Some(crate::export::PendingSave::new(p));
                } else {
                    self.save_to(p);
                }
            }
            Action::SaveAs(p) => {
                self.pending_save = None;
                self.save_to(p);
            }
            Action::CancelSave => {
                self.pending_save = None;
                self.info("not saved".into());
            }
            Action::Export { exr } => match self.export_render(exr) {
                Ok(p) => self.info(format!("wrote {}", panels::toolbar::absolute(&p).display())),
                Err(e) => self.error(format!("export: {}", one_line(&e))),
            },
            Action::ResetLight => {
                self.ui_state.light_dir = UiState::default().light_dir;
            }
            Action::ToggleHelp => self.help_open = !self.help_open,
            Action::ToggleSplit => {
                self.ui_state.compare = match self.ui_state.compare {
                    CompareMode::SideBySide => CompareMode::Split,
                    CompareMode::Split => CompareMode::SideBySide,
                }
            }
            Action::DismissMessage => {
                self.messages.pop();
            }
            Action::LoadEnvironment(p) => self.load_env(&p),
        }
    }

    /// Save to `path` (replacing it when it exists: the caller asked), confirm it and show the
    /// path written in the Save field.
    fn save_to(&mut self, path: PathBuf) {
        match self.save_merl(path.clone()) {
            Ok(()) => {
                self.ui_state.save_path = path.display().to_string();
                self.info(format!(
                    "saved {}",
                    panels::toolbar::absolute(&path).display()
                ));
            }
            Err(e) => self.error(one_line(&e)),
        }
    }

    /// Save the edited table as MERL (atomic; refuses to overwrite the opened file unasked).
    pub fn save_merl(&mut self, path: PathBuf) -> anyhow::Result<()> {
        let protected = match &self.session.source {
            Some(MaterialSource::File(p)) => Some(p.clone()),
            _ => None,
        };
        crate::export::check_not_input(&path, protected.as_deref(), self.overwrite_input)?;
        let table = self.session.edited().context("no material loaded")?;
        crate::export::save_table(&path, &table)
    }

    fn export_render(&mut self, exr: bool) -> anyhow::Result<PathBuf> {
        let base = self.ui_state.export_path.trim();
        if base.is_empty() {
            anyhow::bail!("the Render field is empty: enter a file name");
        }
        let path = PathBuf::from(base).with_extension(if exr { "exr" } else { "png" });
        let size = 512;
        let mut params = self.shade_params();
        params.background_rgb = [0.0; 3];
        let px = self.render_offscreen_with(Slot::Edited, &params, size)?;
        if exr {
            crate::export::write_exr_linear(&path, size as usize, size as usize, &px)?;
        } else {
            crate::export::write_png_srgb(&path, size as usize, size as usize, &px)?;
        }
        Ok(path)
    }

    /// The scene `slot`'s path-traced preview shows now, as a key (the material of that slot,
    /// lights, environment and image size).
    pub(crate) fn path_trace_key(&self, slot: Slot) -> u64 {
        use std::hash::{Hash, Hasher};
        let s = &self.ui_state;
        let mut h = std::hash::DefaultHasher::new();
        let version = match slot {
            Slot::Original => None,
            Slot::Edited => Some(self.session.edited_version),
        };
        (
            slot as usize,
            self.session.original_version,
            version,
            s.light_dir.map(f32::to_bits),
            s.light_intensity.to_bits(),
            s.fill_light,
            s.env_enabled,
            s.env_intensity.to_bits(),
            self.env.generation,
            self.path_traced_px,
        )
            .hash(&mut h);
        h.finish()
    }

    /// The path-traced images to show, A and B, or `None` (the GPU preview shows both): only
    /// when both have an estimate, so the two are always rendered the same way.
    pub fn path_traced_views(&self) -> Option<[panels::preview::PathTracedView; 2]> {
        if !self.ui_state.path_traced {
            return None;
        }
        let view = |slot: Slot| {
            let p = &self.path_traced[slot as usize];
            p.texture.as_ref().map(|t| panels::preview::PathTracedView {
                texture: t.id(),
                spp: p.shown_spp,
                refining: p.refining(),
                stale: p.shown_key != Some(self.path_trace_key(slot)),
            })
        };
        Some([view(Slot::Original)?, view(Slot::Edited)?])
    }

    /// The scene of `slot` for the path tracer (`None`: no table yet).
    fn path_trace_scene(&self, slot: Slot) -> Option<crate::preview::pathtrace::Scene> {
        let table = match slot {
            Slot::Original => self.session.original.clone(),
            Slot::Edited => self.session.edited(),
        }?;
        let s = &self.ui_state;
        let mut lights = vec![(s.light_dir, [s.light_intensity; 3])];
        let params = self.shade_params();
        if s.fill_light
            && let Some(fill) = params.lights.get(1)
        {
            lights.push((fill.dir_view, fill.irradiance_rgb));
        }
        let scaled = |m: &EnvMap| {
            let k = s.env_intensity;
            m.rgb.iter().map(|c| c.map(|v| v * k)).collect::<Vec<_>>()
        };
        let env = s.env_enabled.then(|| {
            let m = &self.env.map;
            Arc::new(EnvMap {
                width: m.width,
                height: m.height,
                rgb: scaled(m),
            })
        });
        // Behind the sphere: the map the GPU preview draws there (its smooth part).
        let backdrop = s.env_enabled.then(|| {
            let m = &self.env.lighting.smooth;
            Arc::new(EnvMap {
                width: m.width,
                height: m.height,
                rgb: scaled(m),
            })
        });
        Some(crate::preview::pathtrace::Scene {
            table,
            env,
            lights,
            size: self.path_traced_px,
            backdrop,
        })
    }

    /// Restart, pause or poll the path-traced previews of A and B: a new scene starts a
    /// background refinement once it has not changed for [`PATH_TRACE_SETTLE`] and no pointer
    /// button is down (a drag, or edits from keys or the benchmark every frame, pause it: the
    /// last image stays); the frame itself only uploads the newest estimate. The one cost left
    /// on a frame is the edited table itself, built once per settled edit when the backend has
    /// not built it yet; sampler and rendering are on the workers.
    pub fn update_path_trace(&mut self, ctx: &egui::Context) {
        for slot in Slot::ALL {
            self.update_path_trace_of(ctx, slot);
        }
    }

    fn update_path_trace_of(&mut self, ctx: &egui::Context, slot: Slot) {
        let k = slot as usize;
        if !self.ui_state.path_traced || self.path_traced_px == 0 {
            self.path_traced[k].refinement = None;
            return;
        }
        let key = self.path_trace_key(slot);
        let current = self.path_traced[k].refinement.as_ref().map(|r| r.key);
        if current != Some(key) {
            // Cancel the stale refinement at once (it would compete with the drag).
            self.path_traced[k].refinement = None;
            let now = Instant::now();
            let since = match self.path_traced_pending[k] {
                Some((pk, t)) if pk == key => t,
                _ => {
                    self.path_traced_pending[k] = Some((key, now));
                    now
                }
            };
            let dragging = ctx.input(|i| i.pointer.any_down());
            let settled = now.duration_since(since) >= PATH_TRACE_SETTLE;
            if !settled || dragging {
                ctx.request_repaint_after(PATH_TRACE_SETTLE);
            } else if let Some(scene) = self.path_trace_scene(slot) {
                self.path_traced_pending[k] = None;
                self.path_traced[k].refinement = Some(
                    crate::preview::pathtrace::Refinement::start(key, scene, self.ctx.clone()),
                );
            }
        }
        let ev = self.ui_state.exposure_ev;
        self.path_traced[k].update_texture(ctx, ev, slot);
    }
}

impl eframe::App for EditorApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.ui_root(ui);
    }

    /// The panels' own colour: they are drawn without a fill (see [`EditorApp::ui_root`]).
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        visuals.panel_fill.to_normalized_gamma_f32()
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, state::STORAGE_KEY, &self.ui_state);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_line_says_each_cause_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file (os error 2)");
        let inner = anyhow::Error::new(io).context("/x/nope.binary: No such file (os error 2)");
        let e = inner.context("opening /x/nope.binary");
        let s = one_line(&e);
        assert_eq!(s.matches("No such file").count(), 1, "{s}");
        assert_eq!(s.matches("nope.binary").count(), 1, "{s}");
        let plain = anyhow::anyhow!("plain");
        assert_eq!(one_line(&plain), "plain");
    }
}
