//! # softpca-editor
//!
//! A native egui/wgpu editor for measured BRDFs (Malpica et al. 2017, "Improved intuitive
//! appearance editing based on soft PCA"): a lit-sphere preview computed on the GPU straight from
//! the tabulated MERL data, 14 perceptual sliders, PCA slice views of the full and soft spaces, a
//! specularity gauge, a polar plot, undo/redo, MERL save and PNG/EXR export.
//!
//! Three things are kept apart (egui's `custom3d_wgpu` pattern):
//! - [`state::UiState`]: persisted view settings (serde, stored by eframe);
//! - [`session::Session`]: the loaded material and its editing backend ([`backend::EditBackend`]);
//! - GPU resources: one [`preview::sphere::SphereRenderer`] in the egui renderer's
//!   `callback_resources`; each frame's paint callback carries plain data only.
//!
//! ```no_run
//! // The binary does exactly this:
//! softpca_editor::run_native(softpca_editor::AppOptions::default()).unwrap();
//! ```

pub mod backend;
pub mod export;
pub mod jobs;
pub mod material;
pub mod panels;
pub mod preview;
pub mod session;
pub mod state;

use anyhow::Context as _;
use backend::{ATTRIBUTE_COUNT, Attribute, BackendFactory, BasisEvaluation, BasisKind};
use brdf_core::Grid;
use jobs::{Job, JobPoll};
use material::{LoadedMaterial, MaterialLibrary};
use panels::Action;
use preview::envmap::EnvMap;
use preview::sphere::{DirectionalLight, ShadeParams, Slot, SphereRenderer, needs_shader_srgb};
use session::Session;
use state::{CompareMode, MaterialSource, UiState};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How the app starts.
#[derive(Clone, Debug)]
pub struct AppOptions {
    /// Use the fake editing backend ([`backend::fake`]) instead of softpca's models. For demos of
    /// the UI and for tests only; the UI labels it as a fake.
    pub demo_backend: bool,
    /// Tabulation grid of reference and analytic materials (default MERL 90×90×180).
    pub grid: Option<Grid>,
    /// Material to open first (default: the last one, else an analytic material).
    pub start_material: Option<MaterialSource>,
    /// Restore the persisted UI state.
    pub restore_state: bool,
    /// Show frame and edit timings in the status bar (off in snapshot tests: they vary).
    pub show_timings: bool,
    /// Benchmark mode: once editing is ready, move the "glossy" slider every frame for this many
    /// frames (as a drag does), print frame statistics as JSON on stdout and close.
    pub bench_frames: Option<usize>,
    /// Preview sphere size in points (overrides the saved state).
    pub preview_size: Option<f32>,
    /// Initial window size in points (default 1280×800).
    pub window_size: Option<[f32; 2]>,
    /// Model cache folder (default: the user's cache dir or `$SOFTPCA_CACHE`, as the CLI).
    pub cache_dir: Option<PathBuf>,
    /// The host clears the frame to the panel colour ([`eframe::App::clear_color`], set by
    /// [`run_native`]), so the panels draw no background. Off (the default), the app paints
    /// its own background first: for hosts such as egui_kittest that clear to transparent.
    pub host_clears_background: bool,
    /// Preview edits by evaluating the basis on the GPU, uploading a few coefficients per edit
    /// (default). Off, every edit builds the table on the CPU and uploads it (17.5 MB on the
    /// MERL grid).
    pub gpu_reconstruction: bool,
}

impl Default for AppOptions {
    fn default() -> Self {
        AppOptions {
            demo_backend: false,
            grid: None,
            start_material: None,
            restore_state: true,
            show_timings: true,
            bench_frames: None,
            preview_size: None,
            window_size: None,
            cache_dir: None,
            host_clears_background: false,
            gpu_reconstruction: true,
        }
    }
}

/// Severity of an in-app message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    /// Information.
    Info,
    /// Something failed; the app carries on.
    Error,
}

/// A message shown in the app's message bar.
#[derive(Clone, Debug, PartialEq)]
pub struct Message {
    /// Severity.
    pub level: Level,
    /// Text.
    pub text: String,
}

/// Where the editing models stand.
pub enum Models {
    /// Not available, with the reason.
    Unavailable(String),
    /// Being trained or loaded.
    Loading(Job<Result<Arc<dyn BackendFactory>, String>>),
    /// Ready.
    Ready(Arc<dyn BackendFactory>),
}

struct EnvState {
    map: EnvMap,
    lights: Vec<DirectionalLight>,
    uploaded: bool,
    path: Option<PathBuf>,
}

/// Frame timing statistics (ring buffer of frame-to-frame intervals).
#[derive(Clone, Debug, Default)]
pub struct FrameStats {
    last: Option<Instant>,
    intervals_ms: Vec<f32>,
}

impl FrameStats {
    fn tick(&mut self) {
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

/// The editor application.
pub struct EditorApp {
    /// Persisted UI state.
    pub ui_state: UiState,
    /// The material being edited.
    pub session: Session,
    /// Editing models.
    pub models: Models,
    /// In-app messages (newest last).
    pub messages: Vec<Message>,
    /// Frame timing.
    pub frame_stats: FrameStats,
    render_state: Option<egui_wgpu::RenderState>,
    library: MaterialLibrary,
    reference_names: Result<Vec<String>, String>,
    load_job: Option<Job<anyhow::Result<LoadedMaterial>>>,
    uploaded_versions: [u64; 2],
    /// The edit the preview evaluates from the basis on the GPU (with that basis' row count and
    /// ε), or `None`: the edited slot holds the edited table.
    gpu_eval: Option<(BasisEvaluation, usize, f32)>,
    /// The original version whose table sits in the edited slot (for basis-mode validity).
    edited_slot_original: Option<u64>,
    /// Evaluate edits on the GPU from the basis (off: upload a table per edit).
    gpu_reconstruction: bool,
    env: EnvState,
    slices: panels::slices::SliceViews,
    overwrite_input: bool,
    show_timings: bool,
    /// See [`AppOptions::host_clears_background`].
    host_clears_background: bool,
    bench: Option<Bench>,
    ctx: Option<egui::Context>,
    /// `--window-size`: applied on the first frame (eframe restores the remembered geometry
    /// over the initial size).
    pending_window_size: Option<[f32; 2]>,
}

/// State of the built-in frame benchmark.
struct Bench {
    frames: usize,
    done: usize,
    last: Option<Instant>,
    intervals_ms: Vec<f64>,
    edit_ms: Vec<f64>,
    /// CPU time of the app's own frame code (`ui_root`: edits, slices, layout), per frame.
    ui_ms: Vec<f64>,
    /// When the previous frame's `ui_root` started.
    frame_start: Option<Instant>,
    /// Time to hand the edit to wgpu: `queue.write_buffer` of the whole table, or, evaluating
    /// on the GPU, the (normally empty) check that basis, residual and original are in place.
    upload_ms: Vec<f64>,
    /// Time to build the edited table (reconstruction + residual + energy check; built lazily
    /// when the preview first needs it after an edit). Table mode only.
    table_ms: Vec<f64>,
    /// Time to evaluate the edit for the GPU (coefficients, residual weight and the energy
    /// check over the albedo quadrature's cells). GPU reconstruction only.
    eval_ms: Vec<f64>,
    /// When this frame's slider move was applied.
    edit_at: Option<Instant>,
    /// Slider move → the next frame's start, by which the frame showing the edit has been
    /// rendered and presented (eframe presents before it runs the next frame).
    latency_ms: Vec<f64>,
}

/// What [`EditorApp::upload_evaluation`] put in place.
struct EvalUpload {
    eval: (BasisEvaluation, usize, f32),
    eval_ms: f64,
}

/// Launch the native window.
pub fn run_native(mut options: AppOptions) -> anyhow::Result<()> {
    // eframe clears to `EditorApp::clear_color`.
    options.host_clears_background = true;
    let mut wgpu_options = egui_wgpu::WgpuConfiguration::default();
    if let egui_wgpu::WgpuSetup::CreateNew(setup) = &mut wgpu_options.wgpu_setup {
        setup.device_descriptor = Arc::new(preview::sphere::device_descriptor);
    }
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("softpca editor")
            .with_inner_size(options.window_size.unwrap_or([1280.0, 800.0])),
        renderer: eframe::Renderer::Wgpu,
        wgpu_options,
        // An explicit size (benchmarks) must not be overridden by the remembered geometry.
        persist_window: options.window_size.is_none(),
        ..Default::default()
    };
    eframe::run_native(
        "softpca-editor",
        native,
        Box::new(move |cc| {
            let state = if options.restore_state {
                cc.storage
                    .and_then(|s| eframe::get_value::<UiState>(s, state::STORAGE_KEY))
            } else {
                None
            };
            Ok(Box::new(EditorApp::new(
                options,
                state,
                cc.wgpu_render_state.clone(),
                Some(cc.egui_ctx.clone()),
            )))
        }),
    )
    .map_err(|e| anyhow::anyhow!("eframe: {e}"))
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
        if let Some(p) = options.preview_size {
            ui_state.preview_size = p.clamp(64.0, 1024.0);
        }
        if let Some(rs) = &render_state {
            let r = SphereRenderer::new(&rs.device, &rs.queue, rs.target_format);
            rs.renderer.write().callback_resources.insert(r);
        }
        let library = MaterialLibrary::new(options.grid);
        let reference_names = library.reference_names().map_err(|e| format!("{e:#}"));
        let models = if options.demo_backend {
            Models::Ready(Arc::new(backend::fake::FakeFactory))
        } else {
            let grid = library.grid();
            let cache = options.cache_dir.clone();
            Models::Loading(Job::spawn(
                "loading models (training on first run)",
                ctx.clone(),
                move |p| backend::real::load_models(grid, cache.as_deref(), p),
            ))
        };
        let env_map = EnvMap::procedural_sky(256);
        let mut app = EditorApp {
            ui_state,
            session: Session::default(),
            models,
            messages: Vec::new(),
            frame_stats: FrameStats::default(),
            render_state,
            library,
            reference_names,
            load_job: None,
            uploaded_versions: [u64::MAX; 2],
            gpu_eval: None,
            edited_slot_original: None,
            gpu_reconstruction: options.gpu_reconstruction,
            env: EnvState {
                lights: env_map.median_cut_lights(4, 1.0),
                map: env_map,
                uploaded: false,
                path: None,
            },
            slices: Default::default(),
            overwrite_input: false,
            show_timings: options.show_timings,
            host_clears_background: options.host_clears_background,
            bench: options.bench_frames.map(|frames| Bench {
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
            }),
            pending_window_size: options.window_size,
            ctx,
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
        let models = std::mem::replace(&mut self.models, Models::Unavailable(String::new()));
        self.models = match models {
            Models::Loading(job) => match job.wait() {
                Some(Ok(f)) => {
                    self.session.attach(f.as_ref());
                    Models::Ready(f)
                }
                Some(Err(e)) => {
                    self.error(e.clone());
                    Models::Unavailable(e)
                }
                None => Models::Unavailable("model training stopped unexpectedly".into()),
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

    fn info(&mut self, text: String) {
        tracing::info!("{text}");
        self.messages.push(Message {
            level: Level::Info,
            text,
        });
    }

    fn error(&mut self, text: String) {
        tracing::warn!("{text}");
        self.messages.push(Message {
            level: Level::Error,
            text,
        });
    }

    /// Start loading a material on a worker thread.
    pub fn request_load(&mut self, source: MaterialSource) {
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

    fn finish_load(&mut self, result: anyhow::Result<LoadedMaterial>) {
        match result {
            Ok(m) => {
                let name = m.source.display_name();
                self.ui_state.last_material = Some(m.source.clone());
                if let MaterialSource::File(p) = &m.source {
                    self.ui_state.save_path = suggest_save_path(p);
                }
                let factory = match &self.models {
                    Models::Ready(f) => Some(f.clone()),
                    _ => None,
                };
                self.session.set_material(m, factory.as_deref());
                if let Some(note) = self.session.backend_note.clone() {
                    self.error(note);
                }
                self.info(format!("loaded {name}"));
            }
            Err(e) => self.error(format!("{e:#}")),
        }
    }

    fn poll_jobs(&mut self) {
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
        if let Models::Loading(job) = &mut self.models {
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
                self.models = Models::Ready(f);
            }
            Some(Err(e)) => {
                self.error(e.clone());
                self.models = Models::Unavailable(e);
            }
            None => {}
        }
    }

    fn load_env(&mut self, path: &std::path::Path) {
        match EnvMap::load_exr(path) {
            Ok(m) => {
                self.env.lights = m.median_cut_lights(4, 1.0);
                self.env.map = m;
                self.env.uploaded = false;
                self.env.path = Some(path.to_path_buf());
            }
            Err(e) => {
                self.error(format!("{e:#}"));
                self.ui_state.env_path = None;
            }
        }
    }

    /// Upload changed tables and the environment to the GPU.
    fn sync_gpu(&mut self) {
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
                r.set_environment(
                    &rs.device,
                    &rs.queue,
                    self.env.map.width as u32,
                    self.env.map.height as u32,
                    &self.env.map.to_rgba(),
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
    fn gpu_eval_binding(&self) -> Option<(&BasisEvaluation, usize, f32)> {
        self.gpu_eval
            .as_ref()
            .map(|(e, rows, eps)| (e, *rows, *eps))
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
            lights.extend(self.env.lights.iter().map(|l| DirectionalLight {
                dir_view: l.dir_view,
                irradiance_rgb: l.irradiance_rgb.map(|c| c * s.env_intensity),
            }));
        }
        ShadeParams {
            lights,
            exposure: 2f32.powf(s.exposure_ev),
            env_background: s.env_enabled,
            env_intensity: s.env_intensity,
            // A dark grey so the limb of dark materials stays visible (exports use black).
            background_rgb: [0.045; 3],
            // The unit sphere fills the view, as in brdf-core's CPU renderer.
            radius: 1.0,
        }
    }

    fn apply(&mut self, action: Action) {
        match action {
            Action::Load(src) => self.request_load(src),
            Action::Edit { attribute, target } => {
                let hold = if self.ui_state.hold_others {
                    f64::from(self.ui_state.hold_weight)
                } else {
                    0.0
                };
                if let Err(e) = self.session.edit(attribute, target, hold) {
                    self.error(format!("edit {}: {e}", attribute.label()));
                }
            }
            Action::BeginGesture => self.session.begin_gesture(),
            Action::EndGesture => self.session.end_gesture(),
            Action::Reset(attr) => {
                if let Some(b) = &self.session.backend {
                    let v = b.original_attributes()[attr.index()];
                    self.apply(Action::Edit {
                        attribute: attr,
                        target: v,
                    });
                }
            }
            Action::Undo => {
                self.session.undo();
            }
            Action::Redo => {
                self.session.redo();
            }
            Action::JumpTo { basis, point } => {
                if let Err(e) = self.session.jump_to(basis, point) {
                    self.error(format!("pick: {e}"));
                }
            }
        }
    }

    fn shortcuts(&mut self, ctx: &egui::Context) {
        use egui::{Key, KeyboardShortcut, Modifiers};
        let redo = KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
        let undo = KeyboardShortcut::new(Modifiers::COMMAND, Key::Z);
        if ctx.input_mut(|i| i.consume_shortcut(&redo)) {
            self.apply(Action::Redo);
        } else if ctx.input_mut(|i| i.consume_shortcut(&undo)) {
            self.apply(Action::Undo);
        }
    }

    /// Save the edited table as MERL (atomic; refuses to overwrite the opened file unasked).
    pub fn save_merl(&mut self, path: PathBuf) -> anyhow::Result<()> {
        let protected = match &self.session.source {
            Some(MaterialSource::File(p)) => Some(p.clone()),
            _ => None,
        };
        export::check_not_input(&path, protected.as_deref(), self.overwrite_input)?;
        let table = self.session.edited().context("no material loaded")?;
        export::save_merl(&path, &table)
    }

    /// Render the edited (or original) sphere offscreen at `size` pixels, linear RGBA.
    pub fn render_offscreen(&mut self, slot: Slot, size: u32) -> anyhow::Result<Vec<[f32; 4]>> {
        self.sync_gpu();
        let rs = self.render_state.as_ref().context("no GPU renderer")?;
        let mut renderer = rs.renderer.write();
        let r = renderer
            .callback_resources
            .get_mut::<SphereRenderer>()
            .context("preview resources missing")?;
        let eval = match slot {
            Slot::Edited => self.gpu_eval_binding(),
            Slot::Original => None,
        };
        r.render_offscreen(
            &rs.device,
            &rs.queue,
            slot,
            &self.shade_params(),
            size,
            eval,
        )
    }

    fn export_render(&mut self, exr: bool) -> anyhow::Result<PathBuf> {
        let base = self.ui_state.export_path.trim();
        let base = if base.is_empty() {
            "softpca-render"
        } else {
            base
        };
        let path = PathBuf::from(base).with_extension(if exr { "exr" } else { "png" });
        let size = 512;
        let mut params = self.shade_params();
        params.background_rgb = [0.0; 3];
        let px = {
            let rs = self.render_state.as_ref().context("no GPU renderer")?;
            let mut renderer = rs.renderer.write();
            let r = renderer
                .callback_resources
                .get_mut::<SphereRenderer>()
                .context("preview resources missing")?;
            let eval = self
                .gpu_eval
                .as_ref()
                .map(|(e, rows, eps)| (e, *rows, *eps));
            r.render_offscreen(&rs.device, &rs.queue, Slot::Edited, &params, size, eval)?
        };
        if exr {
            export::write_exr_linear(&path, size as usize, size as usize, &px)?;
        } else {
            export::write_png_srgb(&path, size as usize, size as usize, &px)?;
        }
        Ok(path)
    }

    /// The whole UI (eframe calls this through [`eframe::App::ui`]; tests call it directly).
    pub fn ui_root(&mut self, ui: &mut egui::Ui) {
        let frame_start = Instant::now();
        if let Some(b) = &mut self.bench {
            b.frame_start = Some(frame_start);
            // The previous frame's edit has been drawn and presented by now.
            if let Some(t) = b.edit_at.take() {
                b.latency_ms
                    .push(frame_start.duration_since(t).as_secs_f64() * 1e3);
            }
        }
        if let Some([w, h]) = self.pending_window_size.take() {
            ui.ctx()
                .send_viewport_cmd(egui::ViewportCommand::InnerSize(egui::vec2(w, h)));
        }
        self.frame_stats.tick();
        self.poll_jobs();
        let ctx = ui.ctx().clone();
        self.shortcuts(&ctx);
        self.sync_gpu();
        let mut actions = Vec::new();

        // Panels draw no background of their own: eframe clears the frame to the same colour
        // (`clear_color`). A full-window fill is the single largest cost on software
        // rasterizers (an empty 1280×800 window: 48 ms a frame with panel fills, 4.5 ms without).
        let style = ui.style().clone();
        if !self.host_clears_background {
            ui.painter()
                .rect_filled(ctx.content_rect(), 0.0, style.visuals.panel_fill);
        }
        let bar = egui::Frame::side_top_panel(&style).fill(egui::Color32::TRANSPARENT);
        egui::Panel::top("toolbar")
            .frame(bar)
            .show(ui, |ui| self.toolbar(ui, &mut actions));
        egui::Panel::bottom("status")
            .frame(bar)
            .show(ui, |ui| self.status_bar(ui));
        egui::Panel::left("browser")
            .frame(bar)
            .default_size(210.0)
            .show(ui, |ui| {
                let lib = self.library.clone();
                let busy = self.load_job.is_some();
                actions.extend(panels::browser::browser(
                    ui,
                    &self.reference_names,
                    &|s| lib.is_cached(s),
                    self.session.source.as_ref(),
                    &mut self.ui_state.browser_filter,
                    &mut self.ui_state.open_path,
                    busy,
                ));
            });
        let central = egui::Frame::central_panel(&style).fill(egui::Color32::TRANSPARENT);
        egui::CentralPanel::default().frame(central).show(ui, |ui| {
            egui::ScrollArea::both()
                .auto_shrink([false, false])
                .show(ui, |ui| {
                    ui.horizontal_top(|ui| {
                        ui.vertical(|ui| self.preview_panel(ui));
                        ui.vertical(|ui| {
                            let orig = self.session.original.clone();
                            let orig_eval = orig
                                .as_deref()
                                .map(|t| move |wi, wo| brdf_core::BrdfTable::eval(t, wi, wo));
                            // The edit through the backend: no table is built for the plot.
                            let backend = self.session.backend.as_deref();
                            let edit_eval = backend.map(|b| move |wi, wo| b.eval(wi, wo));
                            ui.set_width(300.0);
                            panels::polar::polar_plot(
                                ui,
                                orig_eval.as_ref().map(|f| f as panels::polar::BrdfEval<'_>),
                                match &edit_eval {
                                    Some(f) => Some(f as panels::polar::BrdfEval<'_>),
                                    None => orig_eval.as_ref().map(|f| f as _),
                                },
                                &mut self.ui_state.polar_theta_in_deg,
                                &mut self.ui_state.polar_log,
                                220.0,
                            );
                        });
                    });
                    ui.separator();
                    self.edit_panel(ui, &mut actions);
                });
        });
        for a in actions {
            self.apply(a);
        }
        self.bench_step(&ctx);
        // Upload what the actions changed now, so this frame's paint shows the edit.
        self.sync_gpu();
        if let Some(b) = &mut self.bench
            && b.last.is_some()
        {
            b.ui_ms.push(frame_start.elapsed().as_secs_f64() * 1e3);
        }
        if self.load_job.is_some() || matches!(self.models, Models::Loading(_)) {
            ctx.request_repaint_after(Duration::from_millis(100));
        }
    }

    fn bench_step(&mut self, ctx: &egui::Context) {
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
                "preview_points": self.ui_state.preview_size,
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

    fn toolbar(&mut self, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
        ui.horizontal(|ui| {
            let can_undo = self.session.backend.as_ref().is_some_and(|b| b.can_undo());
            let can_redo = self.session.backend.as_ref().is_some_and(|b| b.can_redo());
            if ui
                .add_enabled(can_undo, egui::Button::new("Undo"))
                .on_hover_text("Ctrl+Z")
                .clicked()
            {
                actions.push(Action::Undo);
            }
            if ui
                .add_enabled(can_redo, egui::Button::new("Redo"))
                .on_hover_text("Ctrl+Shift+Z")
                .clicked()
            {
                actions.push(Action::Redo);
            }
            ui.separator();
            ui.label("Save MERL:");
            ui.add(
                egui::TextEdit::singleline(&mut self.ui_state.save_path)
                    .desired_width(180.0)
                    .hint_text("edited.binary"),
            );
            ui.checkbox(&mut self.overwrite_input, "overwrite input");
            if ui.button("Save").clicked() {
                let p = PathBuf::from(self.ui_state.save_path.trim());
                if p.as_os_str().is_empty() {
                    self.error("enter a file name to save to".into());
                } else {
                    match self.save_merl(p.clone()) {
                        Ok(()) => self.info(format!("saved {}", p.display())),
                        Err(e) => self.error(format!("{e:#}")),
                    }
                }
            }
            ui.separator();
            ui.label("Export:");
            ui.add(
                egui::TextEdit::singleline(&mut self.ui_state.export_path)
                    .desired_width(120.0)
                    .hint_text("softpca-render"),
            );
            for (label, exr) in [("PNG", false), ("EXR", true)] {
                if ui.button(label).clicked() {
                    match self.export_render(exr) {
                        Ok(p) => self.info(format!("wrote {}", p.display())),
                        Err(e) => self.error(format!("export: {e:#}")),
                    }
                }
            }
        });
    }

    fn status_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            if let Some(job) = &self.load_job {
                ui.spinner();
                ui.add(
                    egui::ProgressBar::new(job.progress.get())
                        .desired_width(160.0)
                        .text(job.label.clone()),
                );
            }
            match &self.models {
                Models::Loading(job) => {
                    ui.add(
                        egui::ProgressBar::new(job.progress.get())
                            .desired_width(200.0)
                            .text(job.label.clone()),
                    );
                }
                Models::Ready(f) => {
                    ui.label(format!("backend: {}", f.name()));
                }
                Models::Unavailable(_) => {
                    ui.label(
                        egui::RichText::new("editing unavailable")
                            .color(egui::Color32::from_rgb(230, 160, 60)),
                    );
                }
            }
            if !self.show_timings {
                return;
            }
            if let Some(t) = self.session.last_edit_time {
                ui.label(format!("last edit {:.1} ms", t.as_secs_f64() * 1e3));
            }
            if let Some(ms) = self.frame_stats.median_ms() {
                ui.label(format!("frame {ms:.1} ms"));
            }
        });
        let mut dismiss = None;
        if let Some((i, m)) = self.messages.iter().enumerate().next_back() {
            ui.horizontal(|ui| {
                let color = match m.level {
                    Level::Info => egui::Color32::LIGHT_GRAY,
                    Level::Error => egui::Color32::from_rgb(255, 120, 100),
                };
                ui.label(egui::RichText::new(&m.text).color(color));
                if ui.small_button("dismiss").clicked() {
                    dismiss = Some(i);
                }
            });
        }
        if let Some(i) = dismiss {
            self.messages.remove(i);
        }
    }

    fn preview_panel(&mut self, ui: &mut egui::Ui) {
        let params = self.shade_params();
        let fmt = self
            .render_state
            .as_ref()
            .map(|r| r.target_format)
            .unwrap_or(wgpu::TextureFormat::Rgba8Unorm);
        let encode = needs_shader_srgb(fmt);
        let gpu = self.render_state.is_some();
        let side = self.ui_state.preview_size;
        let original_u = params.uniforms(self.session.original.as_ref().map(|t| t.grid()), encode);
        // The edited slot's grid is the original's (write_uniforms takes it from the slot); the
        // edit itself is either in the slot's table or evaluated from the basis.
        let edited_u = params
            .uniforms(self.session.original.as_ref().map(|t| t.grid()), encode)
            .with_evaluation(self.gpu_eval_binding());
        let mut drag = None;
        ui.horizontal(|ui| match self.ui_state.compare {
            CompareMode::SideBySide => {
                for (slot, u, label) in [
                    (Slot::Original, original_u, "original"),
                    (Slot::Edited, edited_u, "edited"),
                ] {
                    ui.vertical(|ui| {
                        let (_, ndc) = preview::sphere_widget(ui, side, slot, u, gpu);
                        drag = drag.or(ndc);
                        ui.label(label);
                    });
                }
            }
            CompareMode::AB => {
                ui.vertical(|ui| {
                    let (slot, u, label) = if self.ui_state.show_edited {
                        (Slot::Edited, edited_u, "B: edited")
                    } else {
                        (Slot::Original, original_u, "A: original")
                    };
                    let (_, ndc) = preview::sphere_widget(ui, side, slot, u, gpu);
                    drag = drag.or(ndc);
                    ui.horizontal(|ui| {
                        ui.label(label);
                        ui.toggle_value(&mut self.ui_state.show_edited, "A/B");
                    });
                });
            }
        });
        if let Some(ndc) = drag {
            self.ui_state.light_dir = preview::light_dir_for_highlight_at(ndc);
        }
        ui.horizontal(|ui| {
            ui.selectable_value(
                &mut self.ui_state.compare,
                CompareMode::SideBySide,
                "side by side",
            );
            ui.selectable_value(&mut self.ui_state.compare, CompareMode::AB, "A/B");
            ui.add(
                egui::Slider::new(&mut self.ui_state.exposure_ev, -6.0..=6.0).text("exposure (EV)"),
            );
        });
        ui.horizontal(|ui| {
            ui.checkbox(&mut self.ui_state.fill_light, "fill light");
            ui.checkbox(&mut self.ui_state.env_enabled, "environment");
            if self.ui_state.env_enabled {
                ui.add(egui::Slider::new(&mut self.ui_state.env_intensity, 0.0..=4.0).text("env"));
            }
            ui.add(egui::Slider::new(&mut self.ui_state.preview_size, 128.0..=512.0).text("size"));
        });
        if self.ui_state.env_enabled {
            ui.horizontal(|ui| {
                let mut p = self
                    .env
                    .path
                    .as_ref()
                    .map(|p| p.display().to_string())
                    .unwrap_or_default();
                ui.label("env EXR:");
                let r = ui.add(
                    egui::TextEdit::singleline(&mut p)
                        .hint_text("built-in sky")
                        .desired_width(200.0),
                );
                if r.lost_focus()
                    && ui.input(|i| i.key_pressed(egui::Key::Enter))
                    && !p.trim().is_empty()
                {
                    let path = PathBuf::from(p.trim());
                    self.ui_state.env_path = Some(path.clone());
                    self.load_env(&path);
                } else if r.changed() {
                    self.env.path = Some(PathBuf::from(p));
                }
            });
        }
        ui.label(
            egui::RichText::new("drag on a sphere to move the light")
                .small()
                .weak(),
        );
    }

    fn edit_panel(&mut self, ui: &mut egui::Ui, actions: &mut Vec<Action>) {
        let Some(backend) = self.session.backend.as_deref() else {
            let why = match &self.models {
                Models::Unavailable(w) => w.clone(),
                Models::Loading(_) => "training / loading models…".into(),
                Models::Ready(_) => self
                    .session
                    .backend_note
                    .clone()
                    .unwrap_or_else(|| "no material loaded".into()),
            };
            ui.label(egui::RichText::new(why).color(egui::Color32::from_rgb(230, 160, 60)));
            let zeros = [0.0; ATTRIBUTE_COUNT];
            let mut sel = self.ui_state.slice_attribute;
            panels::sliders::sliders(ui, &zeros, &zeros, false, &mut sel);
            return;
        };
        panels::gauge::gauge(
            ui,
            backend.specularity(),
            backend.thresholds(),
            backend.active_basis(),
        );
        let attrs = backend.attributes();
        let orig = backend.original_attributes();
        let attribute = Attribute::ALL[self.ui_state.slice_attribute.min(ATTRIBUTE_COUNT - 1)];
        let axes = self.ui_state.slice_axes;
        let side = 250.0;
        ui.horizontal_top(|ui| {
            ui.vertical(|ui| {
                if let Some(a) =
                    self.slices
                        .view(ui, backend, BasisKind::Full, attribute, axes, side)
                {
                    actions.push(a);
                }
            });
            ui.vertical(|ui| {
                ui.set_width(330.0);
                ui.horizontal(|ui| {
                    ui.checkbox(&mut self.ui_state.hold_others, "hold other attributes");
                    if self.ui_state.hold_others {
                        let l = ui.label("weight");
                        ui.add(
                            egui::DragValue::new(&mut self.ui_state.hold_weight)
                                .range(0.0..=1.0)
                                .speed(0.01),
                        )
                        .labelled_by(l.id);
                    }
                });
                actions.extend(panels::sliders::sliders(
                    ui,
                    &attrs,
                    &orig,
                    true,
                    &mut self.ui_state.slice_attribute,
                ));
                panels::slices::axis_pickers(ui, &mut self.ui_state.slice_axes);
            });
            ui.vertical(|ui| {
                if let Some(a) =
                    self.slices
                        .view(ui, backend, BasisKind::Soft, attribute, axes, side)
                {
                    actions.push(a);
                }
            });
        });
    }
}

fn suggest_save_path(opened: &std::path::Path) -> String {
    let stem = opened
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    opened
        .with_file_name(format!("{stem}-edited.binary"))
        .display()
        .to_string()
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
