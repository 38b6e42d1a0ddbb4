//! Fixtures shared by the editor's test binaries.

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
    softpca_editor::preview::envmap::EnvMap,
    softpca_editor::preview::env_light::EnvLighting,
    softpca_editor::preview::sphere::SphereRenderer,
) {
    let env = softpca_editor::preview::envmap::EnvMap::procedural_sky(256);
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
