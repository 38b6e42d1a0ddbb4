//! Fixtures shared by the editor's test binaries (each uses some of them).
#![allow(dead_code)]

use egui_kittest::{Harness, wgpu::WgpuTestRenderer};
use softpca_editor::AppOptions;
use softpca_editor::app::EditorApp;
use softpca_editor::preview::envmap::PreviewEnv;
use softpca_editor::state::MaterialSource;
use std::sync::Arc;

/// Give wgpu a private `XDG_RUNTIME_DIR` when the environment has none (headless CI).
pub fn private_runtime_dir() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let dir = std::env::temp_dir().join(format!("softpca-xdg-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
        }
        // Tests set this before any thread reads it (set_var is unsafe in 2024).
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
    }
}

/// A device, or `None` after printing why the test is skipped (panics under `CI`, which installs
/// a software Vulkan). The skip line goes past libtest's capture (`brdf_core::skip::announce`).
pub fn device_or_skip(test: &str) -> Option<(wgpu::Adapter, wgpu::Device, wgpu::Queue)> {
    private_runtime_dir();
    match softpca_editor::preview::sphere::headless_device() {
        Ok(d) => Some(d),
        Err(e) if std::env::var_os("CI").is_some() => panic!("{test}: {e} (CI is set)"),
        Err(e) => {
            brdf_core::skip::announce(&format!("{test}: no GPU adapter ({e})"));
            None
        }
    }
}

/// The procedural sky (256 wide), split as the app splits it (the sun as lights, the rest
/// integrated), and a sphere renderer with the smooth part uploaded as its environment.
pub fn sky_renderer(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
) -> (
    brdf_core::envmap::EnvMap,
    softpca_editor::preview::env_light::EnvLighting,
    softpca_editor::preview::sphere::SphereRenderer,
) {
    let env = softpca_editor::preview::envmap::procedural_sky(256);
    let split = softpca_editor::preview::env_light::split_environment(&env);
    let mut r = softpca_editor::preview::sphere::SphereRenderer::new(
        device,
        queue,
        wgpu::TextureFormat::Rgba8Unorm,
    );
    r.set_environment(
        device,
        queue,
        split.smooth.width as u32,
        split.smooth.height as u32,
        &split.smooth.to_rgba(),
    );
    (env, split, r)
}

/// A harness around the app with the fake backend on the coarse grid, `size` points, rendering
/// with wgpu into its own render state (so the preview's paint callbacks find their resources),
/// or `None` (skip: no adapter). The working folder is a fixed temporary one.
pub fn app_harness(
    test: &str,
    adjust: impl FnOnce(&mut AppOptions),
    size: egui::Vec2,
) -> Option<Harness<'static, EditorApp>> {
    device_or_skip(test)?;
    let mut setup = egui_kittest::wgpu::default_wgpu_setup();
    if let egui_wgpu::WgpuSetup::CreateNew(s) = &mut setup {
        s.device_descriptor = Arc::new(softpca_editor::preview::sphere::device_descriptor);
    }
    let rs =
        egui_kittest::wgpu::create_render_state(setup, egui_wgpu::RendererOptions::PREDICTABLE);
    let mut options = AppOptions {
        demo_backend: true,
        grid: Some(brdf_core::merl::Grid::COARSE),
        start_material: Some(MaterialSource::Analytic("red plastic".into())),
        restore_state: false,
        show_timings: false,
        ..AppOptions::default()
    };
    adjust(&mut options);
    let mut app = EditorApp::new(options, None, Some(rs.clone()), None);
    app.wait_for_load();
    app.wait_for_models();
    // A fixed folder: the default output paths it gives are drawn in the snapshots.
    let work = std::env::temp_dir().join("softpca-editor-work");
    let _ = std::fs::create_dir_all(&work);
    app.set_working_dir(work);
    let mut h = Harness::builder()
        .with_size(size)
        .with_pixels_per_point(1.0)
        .renderer(WgpuTestRenderer::from_render_state(rs))
        .build_ui_state(|ui, app: &mut EditorApp| app.ui_root(ui), app);
    h.run_steps(2);
    Some(h)
}
