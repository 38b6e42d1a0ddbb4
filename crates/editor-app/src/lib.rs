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
//! Files: [`app`] (the [`app::EditorApp`]: state, applying actions, jobs), [`frame`] (the frame:
//! where each panel goes, with which inputs), [`layout`] (the sizes of the views and panels),
//! [`gpu_sync`] (what goes to the GPU when), [`bench`](mod@bench) (frame timing and the built-in
//! frame benchmark), [`panels`] (each draws from read-only inputs and returns
//! [`panels::Action`]s).
//!
//! ```no_run
//! // The binary does exactly this:
//! softpca_editor::run_native(softpca_editor::AppOptions::default()).unwrap();
//! ```

pub mod app;
pub mod backend;
pub mod bench;
pub mod export;
pub mod frame;
pub mod gpu_sync;
pub mod jobs;
pub mod layout;
pub mod material;
pub mod panels;
pub mod preview;
pub mod session;
pub mod state;

use brdf_core::merl::Grid;
use state::{MaterialSource, UiState};
use std::path::PathBuf;
use std::sync::Arc;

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
    /// Start with the status bar's developer details (backend, frame and edit timings) shown;
    /// the "details" toggle switches them at run time (off in snapshot tests: they vary).
    pub show_timings: bool,
    /// Benchmark mode: once editing is ready, move the "glossy" slider every frame for this many
    /// frames (as a drag does), print frame statistics as JSON on stdout and close.
    pub bench_frames: Option<usize>,
    /// A fixed preview sphere size in points (default: the spheres scale with the window).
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
    /// Start with the environment lighting on (`--environment`).
    pub environment: bool,
    /// Start with the path-traced preview on (`--path-traced`).
    pub path_traced: bool,
}

impl Default for AppOptions {
    fn default() -> Self {
        AppOptions {
            demo_backend: false,
            grid: None,
            start_material: None,
            restore_state: true,
            show_timings: false,
            bench_frames: None,
            preview_size: None,
            window_size: None,
            cache_dir: None,
            host_clears_background: false,
            gpu_reconstruction: true,
            environment: false,
            path_traced: false,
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

/// Why no window can be opened on this system (`None`: try). On Linux and the BSDs a window
/// needs an X11 or Wayland display, named by `DISPLAY` or `WAYLAND_DISPLAY`.
pub fn missing_display(
    display: Option<&std::ffi::OsStr>,
    wayland: Option<&std::ffi::OsStr>,
) -> Option<&'static str> {
    let set = |v: Option<&std::ffi::OsStr>| v.is_some_and(|v| !v.is_empty());
    let needs_one = cfg!(all(unix, not(target_os = "macos"), not(target_os = "ios")));
    (needs_one && !set(display) && !set(wayland)).then_some(
        "no display to open a window on (neither DISPLAY nor WAYLAND_DISPLAY is set); run it \
         in a desktop session, or under Xvfb with DISPLAY set",
    )
}

/// Launch the native window.
pub fn run_native(mut options: AppOptions) -> anyhow::Result<()> {
    if let Some(why) = missing_display(
        std::env::var_os("DISPLAY").as_deref(),
        std::env::var_os("WAYLAND_DISPLAY").as_deref(),
    ) {
        anyhow::bail!(why);
    }
    // eframe clears to `EditorApp::clear_color`.
    options.host_clears_background = true;
    let mut wgpu_options = egui_wgpu::WgpuConfiguration::default();
    if let egui_wgpu::WgpuSetup::CreateNew(setup) = &mut wgpu_options.wgpu_setup {
        setup.device_descriptor = Arc::new(preview::sphere::device_descriptor);
    }
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("softpca editor")
            .with_inner_size(options.window_size.unwrap_or([1280.0, 800.0]))
            // The layout is checked from 1000×650 up (kittest snapshots at three sizes).
            .with_min_inner_size([1000.0, 650.0]),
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
            Ok(Box::new(app::EditorApp::new(
                options,
                state,
                cc.wgpu_render_state.clone(),
                Some(cc.egui_ctx.clone()),
            )))
        }),
    )
    .map_err(|e| anyhow::anyhow!("could not open the editor window: {e}"))
}
