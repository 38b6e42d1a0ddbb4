//! Measures the editor's frame time while a slider is dragged, with 512×512 previews, rendered by
//! wgpu headlessly (the software rasterizer here), and the time from a slider move to the frame
//! that shows the updated sphere. Prints one JSON object.
//!
//! `cargo run --release -p softpca-editor --example measure [-- --real]`: `--real` uses softpca's
//! models (loaded from the cache or trained first), otherwise the FAKE backend (UI and GPU cost
//! only; its "edit" is a table rescale).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use egui::accesskit::Role;
use egui_kittest::kittest::Queryable;
use egui_kittest::{Harness, wgpu::WgpuTestRenderer};
use softpca_editor::AppOptions;
use softpca_editor::app::{EditorApp, ModelState};
use softpca_editor::state::MaterialSource;
use std::sync::Arc;
use std::time::Instant;

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let real = std::env::args().any(|a| a == "--real");
    if let Err(e) = softpca_editor::preview::sphere::headless_device() {
        eprintln!("no GPU adapter: {e}");
        std::process::exit(2);
    }
    let mut setup = egui_kittest::wgpu::default_wgpu_setup();
    if let egui_wgpu::WgpuSetup::CreateNew(s) = &mut setup {
        s.device_descriptor = Arc::new(softpca_editor::preview::sphere::device_descriptor);
    }
    let rs = egui_kittest::wgpu::create_render_state(setup, egui_wgpu::RendererOptions::default());
    let info = rs.adapter.get_info();
    let material = if real {
        MaterialSource::Reference("beige-fabric".into())
    } else {
        MaterialSource::Analytic("red plastic".into())
    };
    let preview: f32 = std::env::var("MEASURE_PREVIEW")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(512.0);
    let options = AppOptions {
        demo_backend: !real,
        preview_size: Some(preview),
        grid: None,
        start_material: Some(material),
        restore_state: false,
        show_timings: true,
        ..AppOptions::default()
    };
    let mut app = EditorApp::new(options, None, Some(rs.clone()), None);
    app.wait_for_load();
    // GPU cost of one 512×512 sphere alone (draw + readback of 4 MiB of float pixels).
    let mut sphere_ms = Vec::new();
    for _ in 0..8 {
        let t = Instant::now();
        app.render_offscreen(softpca_editor::preview::sphere::Slot::Edited, 512)
            .expect("offscreen render");
        sphere_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let t_models = Instant::now();
    let mut h = Harness::builder()
        .with_size(egui::vec2(1700.0, 1150.0))
        .with_pixels_per_point(1.0)
        .renderer(WgpuTestRenderer::from_render_state(rs))
        .build_ui_state(|ui, app: &mut EditorApp| app.ui_root(ui), app);
    while !matches!(
        h.state().models,
        ModelState::Ready(_) | ModelState::Unavailable(_)
    ) {
        h.step();
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    if let ModelState::Unavailable(why) = &h.state().models {
        eprintln!("models unavailable: {why}");
        std::process::exit(3);
    }
    let models_s = t_models.elapsed().as_secs_f64();
    h.run_steps(3);
    let _ = h.render();
    // Idle frames.
    let mut idle = Vec::new();
    for _ in 0..10 {
        let t = Instant::now();
        h.step();
        h.render().expect("render");
        idle.push(t.elapsed().as_secs_f64() * 1e3);
    }
    // Slider frames: every frame moves "glossy" (as a drag does) and renders.
    let mut frame = Vec::new();
    let mut edit = Vec::new();
    let n = 40;
    for k in 0..n {
        let v = 0.3 + 0.5 * (k as f64 / n as f64);
        let t = Instant::now();
        h.get_by_role_and_label(Role::Slider, "glossy")
            .set_value_accesskit(v);
        h.step();
        h.render().expect("render");
        frame.push(t.elapsed().as_secs_f64() * 1e3);
        if let Some(e) = h.state().session.last_edit_time {
            edit.push(e.as_secs_f64() * 1e3);
        }
    }
    let out = serde_json::json!({
        "adapter": format!("{:?} {}", info.backend, info.name),
        "backend": if real { "softpca EditSession" } else { "FAKE (table rescale)" },
        "grid": "90x90x180",
        "preview_px": preview,
        "window_px": [1700, 1150],
        "models_ready_s": models_s,
        "sphere_512_offscreen_ms_median": median(&mut sphere_ms),
        "idle_frame_ms_median": median(&mut idle),
        "slider_frame_ms_median": median(&mut frame),
        "slider_frame_ms_max": frame.iter().cloned().fold(0.0, f64::max),
        "edit_ms_median": if edit.is_empty() { None } else { Some(median(&mut edit)) },
        "slider_to_sphere_ms_median": median(&mut frame.clone()),
        "note": "one frame = UI pass + edit + table upload + wgpu render of the whole window + readback; \
                 the edit is applied and uploaded in the frame that receives the slider move, so the \
                 slider-to-sphere latency is one frame"
    });
    println!("{}", serde_json::to_string_pretty(&out).unwrap());
}
