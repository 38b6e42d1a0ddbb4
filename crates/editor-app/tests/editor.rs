//! Integration tests of the editor: the WGSL validates with naga and matches the Rust uniform
//! mirrors, the GPU sphere agrees with a CPU render of the same table, and egui_kittest drives the
//! app (slider, undo/redo, material switch, light drag) and takes snapshots rendered by wgpu on the
//! software rasterizer. GPU tests skip with a printed `SKIPPED` line when no adapter exists (unless
//! `CI` is set); tests that need the reference data fail without it unless `SOFTPCA_ALLOW_SKIP=1`.
//! Nothing here opens a window.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use brdf_core::bxdf::Bxdf;
use brdf_core::{merl::Grid, table::BrdfTable};
use softpca_editor::material::{AnalyticMaterial, analytic_materials, tabulate_analytic};
use softpca_editor::preview::sphere::{SPHERE_WGSL, Slot, SphereRenderer};
use softpca_editor::preview::uniforms::{
    DirectionalLight, MAX_LIGHTS, ShadeParams, SphereUniforms,
};

/// Largest mean relative difference allowed between the preview evaluated on the GPU from the
/// basis and the same edit's CPU-built table rendered on the GPU (ARCHITECTURE.md, "The editor
/// app"): both read the same f32 inputs, so only rounding differs; measured 1.5–3.0e-7 on lavapipe
/// (beige fabric: brighter in the soft basis, glossier in the full basis, and through the app).
const GPU_CPU_BOUND: f64 = 1e-6;

mod common;
use common::device_or_skip;

/// How far metallic moved in the same edit free and pinned: well beyond the pin's band free,
/// within it pinned.
fn assert_the_pin_held(moved: [f64; 2]) {
    let band = softpca::EditOptions::default().pin_band;
    assert!(
        moved[0] > band + 0.05,
        "free: metallic moved {:.3}",
        moved[0]
    );
    assert!(
        moved[1] <= band + 0.01,
        "pinned: metallic moved {:.3}",
        moved[1]
    );
}

mod shader {
    use super::*;

    fn module() -> naga::Module {
        naga::front::wgsl::parse_str(SPHERE_WGSL)
            .unwrap_or_else(|e| panic!("{}", e.emit_to_string(SPHERE_WGSL)))
    }

    #[test]
    fn wgsl_parses_and_validates() {
        let m = module();
        let mut v = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        );
        let info = v.validate(&m);
        assert!(info.is_ok(), "{:?}", info.err());
        let entries: Vec<_> = m.entry_points.iter().map(|e| e.name.as_str()).collect();
        assert!(
            entries.contains(&"vs_main")
                && entries.contains(&"fs_accum")
                && entries.contains(&"fs_display"),
            "{entries:?}"
        );
    }

    #[test]
    fn rust_mirrors_match_the_wgsl_layout() {
        let m = module();
        let find = |name: &str| {
            m.types
                .iter()
                .find(|(_, t)| t.name.as_deref() == Some(name))
                .map(|(_, t)| t.inner.clone())
                .unwrap_or_else(|| panic!("struct {name} not in WGSL"))
        };
        match find("Uniforms") {
            naga::TypeInner::Struct { members, span } => {
                assert_eq!(span as usize, std::mem::size_of::<SphereUniforms>());
                let names: Vec<_> = members
                    .iter()
                    .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
                    .collect();
                let expect = [
                    ("grid", std::mem::offset_of!(SphereUniforms, grid)),
                    ("flags", std::mem::offset_of!(SphereUniforms, flags)),
                    ("params", std::mem::offset_of!(SphereUniforms, params)),
                    (
                        "background",
                        std::mem::offset_of!(SphereUniforms, background),
                    ),
                    ("recon", std::mem::offset_of!(SphereUniforms, recon)),
                    (
                        "recon_params",
                        std::mem::offset_of!(SphereUniforms, recon_params),
                    ),
                    ("coef", std::mem::offset_of!(SphereUniforms, coef)),
                    ("sampling", std::mem::offset_of!(SphereUniforms, sampling)),
                    (
                        "sampling_params",
                        std::mem::offset_of!(SphereUniforms, sampling_params),
                    ),
                    ("lights", std::mem::offset_of!(SphereUniforms, lights)),
                ];
                assert_eq!(names.len(), expect.len(), "{names:?}");
                for ((n, off), (en, eoff)) in names.iter().zip(expect) {
                    assert_eq!((n.as_str(), *off as usize), (en, eoff));
                }
            }
            other => panic!("Uniforms is {other:?}"),
        }
        match find("Light") {
            naga::TypeInner::Struct { span, .. } => {
                assert_eq!(
                    span as usize,
                    std::mem::size_of::<softpca_editor::preview::uniforms::GpuLight>()
                )
            }
            other => panic!("Light is {other:?}"),
        }
        // MAX_LIGHTS agrees.
        let needle = format!("const MAX_LIGHTS: u32 = {MAX_LIGHTS}u;");
        assert!(
            SPHERE_WGSL.contains(&needle),
            "WGSL MAX_LIGHTS differs from Rust {MAX_LIGHTS}"
        );
    }
}

mod gpu_vs_cpu {
    use super::*;
    use brdf_core::render::{DirectionalLight as CpuLight, RenderOptions, render_table};
    use brdf_core::table::Interpolation;

    /// Bound on the mean absolute difference between the GPU preview and brdf-core's CPU
    /// renderer (linear radiance, relative to the CPU image's mean): the two use the same camera,
    /// frame, lights and MERL index math; they differ only where f32 (GPU) and f64 (CPU) angles
    /// land in neighbouring cells at bin edges.
    const MEAN_ABS_REL_BOUND: f64 = 5e-3;

    fn compare(table: &BrdfTable, lights: &[CpuLight], name: &str) -> Option<f64> {
        let (adapter, device, queue) = device_or_skip(name)?;
        let size = 128usize;
        let options = RenderOptions {
            size,
            lights: lights.to_vec(),
            exposure_ev: 0.0,
        };
        let cpu = render_table(table, Interpolation::Nearest, &options);
        let params = ShadeParams {
            lights: lights
                .iter()
                .map(|l| {
                    let d = l.direction_world();
                    DirectionalLight {
                        dir_view: [d.x as f32, d.y as f32, d.z as f32],
                        irradiance_rgb: l.irradiance.map(|e| e as f32),
                    }
                })
                .collect(),
            exposure: 1.0,
            background_rgb: [0.0; 3],
            radius: 1.0,
            ..ShadeParams::default()
        };
        let mut r = SphereRenderer::new(&device, &queue, wgpu::TextureFormat::Rgba8Unorm);
        r.upload_table(&device, &queue, Slot::Edited, Some(table))
            .expect("upload");
        let gpu = r
            .render_offscreen(&device, &queue, Slot::Edited, &params, size as u32, None)
            .expect("render");
        let mut sum_abs = 0.0f64;
        let mut sum_ref = 0.0f64;
        let mut n = 0usize;
        for ((g, c), inside) in gpu.iter().zip(&cpu.rgb).zip(&cpu.mask) {
            if !inside {
                continue;
            }
            for k in 0..3 {
                sum_abs += (g[k] as f64 - c[k] as f64).abs();
                sum_ref += c[k] as f64;
            }
            n += 3;
        }
        let mean_abs = sum_abs / n as f64;
        let mean_ref = sum_ref / n as f64;
        let rel = mean_abs / mean_ref.max(1e-12);
        let info = adapter.get_info();
        println!(
            "{name}: GPU ({:?} {}) vs brdf-core CPU render, {size}², mean |Δ| = {mean_abs:.3e} \
             (CPU mean {mean_ref:.3e}, relative {rel:.2e})",
            info.backend, info.name
        );
        assert!(mean_ref > 1e-3, "{name}: reference image is black");
        assert!(
            rel < MEAN_ABS_REL_BOUND,
            "{name}: relative mean abs difference {rel:.3e}"
        );
        Some(rel)
    }

    fn key_and_fill() -> Vec<CpuLight> {
        vec![
            brdf_core::render::DEFAULT_KEY_LIGHT,
            CpuLight::new(60.0, 200.0, 0.8),
        ]
    }

    /// Environment lighting (all batches accumulated, as an idle preview converges) against a
    /// brute-force sum over every texel of the same map, `Σ f(wo, wi) cos θi L dω`, at pixels
    /// across the sphere, for a diffuse and a glossy material. The old reduction to 16
    /// median-cut lights is measured the same way for comparison.
    #[test]
    fn environment_lighting_matches_a_sum_over_the_map() {
        use brdf_core::envmap::dir_of_uv;
        use softpca_editor::preview::envmap::PreviewEnv;
        let Some((_adapter, device, queue)) =
            device_or_skip("environment_lighting_matches_a_sum_over_the_map")
        else {
            return;
        };
        // As the app does: the sun as lights, the rest integrated.
        let (env, split, mut r) = crate::common::sky_renderer(&device, &queue);
        let mut failures = Vec::new();
        let size = 48usize;
        let lum = |c: [f64; 3]| 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
        for (name, m, bound) in [
            (
                "diffuse",
                AnalyticMaterial {
                    kd: [0.5, 0.4, 0.3],
                    ks: 0.0,
                    exponent: 1.0,
                },
                0.03,
            ),
            (
                "glossy",
                AnalyticMaterial {
                    kd: [0.05, 0.05, 0.05],
                    ks: 0.8,
                    exponent: 120.0,
                },
                0.08,
            ),
        ] {
            let t = tabulate_analytic(&m, Grid::MERL);
            r.upload_table(&device, &queue, Slot::Edited, Some(&t))
                .expect("upload");
            let params = ShadeParams {
                lights: split.lights.clone(),
                env_lighting: true,
                exposure: 1.0,
                background_rgb: [0.0; 3],
                radius: 1.0,
                ..ShadeParams::default()
            };
            let gpu = r
                .render_offscreen(&device, &queue, Slot::Edited, &params, size as u32, None)
                .expect("render");
            // The former preview: the whole map as 16 median-cut lights (the smooth part is
            // not read without environment lighting).
            let cut = ShadeParams {
                lights: env.median_cut_lights(4, 1.0),
                env_lighting: false,
                ..params.clone()
            };
            let old = r
                .render_offscreen(&device, &queue, Slot::Edited, &cut, size as u32, None)
                .expect("render");
            let (mut err, mut err_old, mut sum_ref, mut n) = (0.0, 0.0, 0.0, 0);
            for py in (3..size).step_by(6) {
                for px in (3..size).step_by(6) {
                    let x = ((px as f64 + 0.5) / size as f64) * 2.0 - 1.0;
                    let y = 1.0 - ((py as f64 + 0.5) / size as f64) * 2.0;
                    if x * x + y * y > 0.9 {
                        continue;
                    }
                    let nrm = glam::DVec3::new(x, y, (1.0 - x * x - y * y).sqrt());
                    let up = glam::DVec3::Y;
                    let tg = up.cross(nrm).normalize();
                    let bt = nrm.cross(tg);
                    let wo = glam::DVec3::new(tg.z, bt.z, nrm.z);
                    let mut acc = [0.0f64; 3];
                    for ty in 0..env.height {
                        let v = (ty as f64 + 0.5) / env.height as f64;
                        let theta = v * std::f64::consts::PI;
                        let dw = (2.0 * std::f64::consts::PI / env.width as f64)
                            * (std::f64::consts::PI / env.height as f64)
                            * theta.sin();
                        for tx in 0..env.width {
                            let u = (tx as f64 + 0.5) / env.width as f64;
                            let d = dir_of_uv(u, v);
                            let c = d.dot(nrm);
                            if c <= 0.0 {
                                continue;
                            }
                            let wi = glam::DVec3::new(d.dot(tg), d.dot(bt), c);
                            let f = t.eval(wo, wi);
                            let l = env.rgb[ty * env.width + tx];
                            for k in 0..3 {
                                acc[k] += f[k] as f64 * c * l[k] as f64 * dw;
                            }
                        }
                    }
                    let g = gpu[py * size + px];
                    let o = old[py * size + px];
                    let reference = lum(acc);
                    err += (lum([g[0] as f64, g[1] as f64, g[2] as f64]) - reference).abs();
                    err_old += (lum([o[0] as f64, o[1] as f64, o[2] as f64]) - reference).abs();
                    sum_ref += reference;
                    n += 1;
                }
            }
            let (rel, rel_old) = (err / sum_ref, err_old / sum_ref);
            println!(
                "{name}: environment lighting vs a sum over the map's texels at {n} pixels: mean \
                 |Δ| {rel:.3} of the mean (16 median-cut lights: {rel_old:.3})"
            );
            assert!(sum_ref / n as f64 > 1e-3, "{name}: reference is black");
            if rel >= bound {
                failures.push(format!("{name}: relative error {rel:.3} (bound {bound})"));
            }
        }
        assert!(failures.is_empty(), "{failures:?}");
    }

    #[test]
    fn analytic_materials_on_the_merl_grid() {
        for (name, m) in analytic_materials() {
            let t = tabulate_analytic(&m, Grid::MERL);
            if compare(&t, &key_and_fill(), name).is_none() {
                return;
            }
        }
    }

    #[test]
    fn sharp_highlight_on_a_coarse_grid() {
        let m = AnalyticMaterial {
            kd: [0.05, 0.05, 0.05],
            ks: 0.9,
            exponent: 2000.0,
        };
        let t = tabulate_analytic(&m, Grid::COARSE);
        compare(&t, &[CpuLight::new(20.0, 45.0, 1.0)], "sharp coarse");
    }

    #[test]
    fn reference_materials_from_their_neural_brdfs() {
        let Some(data) = brdf_core::skip::data_or_skip() else {
            return;
        };
        let set = brdf_core::nbrdf::NbrdfSet::load(data.join(brdf_core::data::NBRDF_JSON))
            .expect("neural BRDFs");
        for name in ["gold-metallic-paint", "beige-fabric", "chrome"] {
            let net = set.get(name).expect("material");
            let t = brdf_core::table::tabulate(
                net,
                Grid::MERL,
                brdf_core::table::TabulateOptions::default(),
            );
            if compare(&t, &key_and_fill(), name).is_none() {
                return;
            }
        }
    }
}

mod ui {
    use super::*;
    use egui::accesskit::Role;
    use egui_kittest::Harness;
    use egui_kittest::kittest::{NodeT, Queryable};
    use softpca::Attribute;
    use softpca_editor::app::EditorApp;
    use softpca_editor::state::MaterialSource;
    use softpca_editor::{AppOptions, Level};

    /// A harness around the app with the fake backend, rendering with wgpu into its own render
    /// state (so the preview's paint callbacks find their resources), or `None` (skip).
    fn harness(test: &str) -> Option<Harness<'static, EditorApp>> {
        harness_with(test, |_| {})
    }

    /// The app on softpca's models for `grid` (the tests' cache), opening the reference
    /// material `name`.
    fn real_app(test: &str, grid: Grid, name: &str) -> Option<Harness<'static, EditorApp>> {
        let cache = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../target/softpca-test-cache");
        harness_with(test, |o| {
            o.demo_backend = false;
            o.grid = Some(grid);
            o.start_material = Some(MaterialSource::Reference(name.into()));
            o.cache_dir = Some(cache);
        })
    }

    fn harness_with(
        test: &str,
        adjust: impl FnOnce(&mut AppOptions),
    ) -> Option<Harness<'static, EditorApp>> {
        harness_sized(test, adjust, egui::vec2(1280.0, 800.0))
    }

    fn harness_sized(
        test: &str,
        adjust: impl FnOnce(&mut AppOptions),
        size: egui::Vec2,
    ) -> Option<Harness<'static, EditorApp>> {
        common::app_harness(test, adjust, size)
    }

    fn glossy(h: &Harness<'_, EditorApp>) -> f64 {
        h.state().session.attributes().expect("backend")[Attribute::Glossy.index()]
    }

    #[test]
    fn slider_edits_then_undo_and_redo_with_shortcuts() {
        let Some(mut h) = harness("slider_edits_then_undo_and_redo_with_shortcuts") else {
            return;
        };
        let g0 = glossy(&h);
        let v0 = h.state().session.edited_version;
        let table0 = h.state().session.edited().expect("table");
        h.get_by_role_and_label(Role::Slider, "glossy")
            .set_value_accesskit(0.8);
        h.run_steps(2);
        let g1 = glossy(&h);
        assert!((g1 - 0.8).abs() < 0.05, "glossy {g0} -> {g1}");
        assert!(h.state().session.edited_version > v0);
        let table1 = h.state().session.edited().expect("table");
        assert_ne!(
            table0.values(),
            table1.values(),
            "the edit reached the table"
        );
        // Ctrl+Z restores, Ctrl+Shift+Z re-applies.
        h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
        h.run_steps(2);
        assert!((glossy(&h) - g0).abs() < 1e-9, "undo: {}", glossy(&h));
        assert_eq!(
            h.state().session.edited().expect("t").values(),
            table0.values()
        );
        h.key_press_modifiers(
            egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
            egui::Key::Z,
        );
        h.run_steps(2);
        assert!((glossy(&h) - g1).abs() < 1e-9, "redo: {}", glossy(&h));
    }

    #[test]
    fn a_slider_drag_is_one_undo_step_and_ctrl_click_resets() {
        let Some(mut h) = harness("a_slider_drag_is_one_undo_step_and_ctrl_click_resets") else {
            return;
        };
        let g0 = glossy(&h);
        let rect = h.get_by_role_and_label(Role::Slider, "glossy").rect();
        let y = rect.center().y;
        h.drag_at(egui::pos2(rect.left() + rect.width() * 0.5, y));
        h.step();
        for k in 1..=6 {
            h.hover_at(egui::pos2(
                rect.left() + rect.width() * (0.5 + 0.07 * k as f32),
                y,
            ));
            h.step();
        }
        h.drop_at(egui::pos2(rect.left() + rect.width() * 0.92, y));
        h.run_steps(2);
        let g1 = glossy(&h);
        assert!(g1 > g0 + 0.1, "drag moved glossy {g0} -> {g1}");
        h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
        h.run_steps(2);
        assert!(
            (glossy(&h) - g0).abs() < 1e-9,
            "one undo undoes the whole drag: {}",
            glossy(&h)
        );
        assert!(!h.state().session.backend.as_ref().expect("b").can_undo());
        // Edit, then ctrl-click: back to the loaded material's value (hold off: the fake's hold
        // shortens steps).
        h.state_mut().ui_state.hold_others = false;
        h.get_by_role_and_label(Role::Slider, "glossy")
            .set_value_accesskit(0.9);
        h.run_steps(2);
        assert!(glossy(&h) > 0.85);
        h.get_by_role_and_label(Role::Slider, "glossy")
            .click_modifiers(egui::Modifiers::COMMAND);
        h.run_steps(2);
        // Only glossy was edited: the reset is the loaded material itself, bit for bit.
        assert_eq!(glossy(&h), g0, "ctrl-click reset");
        let original = h.state().session.original.clone().expect("original");
        assert_eq!(
            h.state().session.edited().expect("t").values(),
            original.values()
        );
        // After edits of two attributes, a reset returns that attribute to its loaded value
        // (the fake lands within its tolerance) and "Reset all" returns the original exactly.
        for (name, v) in [("glossy", 0.9), ("metallic", 0.2)] {
            h.get_by_role_and_label(Role::Slider, name)
                .set_value_accesskit(v);
            h.run_steps(2);
        }
        h.get_by_role_and_label(Role::Slider, "glossy")
            .click_modifiers(egui::Modifiers::COMMAND);
        h.run_steps(2);
        assert!(
            (glossy(&h) - g0).abs() < 0.05,
            "ctrl-click reset after two edits: {} vs {g0}",
            glossy(&h)
        );
        h.get_by_label("Reset all").click();
        h.run_steps(2);
        assert_eq!(glossy(&h), g0);
        assert_eq!(
            h.state().session.edited().expect("t").values(),
            original.values(),
            "reset all is the loaded material bit for bit"
        );
        assert!(h.state().session.backend.as_ref().expect("b").can_redo());
    }

    /// An edit that stops short leaves a ghost mark and its reason: the fake's box stops a
    /// glossy edit to 1.0 short.
    #[test]
    fn an_edit_that_stops_short_says_why() {
        let Some(mut h) = harness("an_edit_that_stops_short_says_why") else {
            return;
        };
        h.get_by_role_and_label(Role::Slider, "glossy")
            .set_value_accesskit(1.0);
        h.run_steps(2);
        let s = h.state().shortfall.clone().expect("shortfall recorded");
        assert_eq!(s.attribute, Attribute::Glossy);
        assert_eq!(s.requested, 1.0);
        assert!(s.reached < 0.99, "{s:?}");
        assert!(s.sentence().contains("stopped at"), "{}", s.sentence());
        // Undo clears it.
        h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
        h.run_steps(2);
        assert!(h.state().shortfall.is_none());
    }

    #[test]
    fn switching_material_and_a_bad_file_give_messages_not_panics() {
        let Some(mut h) = harness("switching_material_and_a_bad_file_give_messages_not_panics")
        else {
            return;
        };
        h.get_by_role_and_label(Role::Slider, "metallic")
            .set_value_accesskit(0.9);
        h.run_steps(2);
        h.get_by_label("grey matte").click();
        h.run_steps(2);
        h.state_mut().wait_for_load();
        h.run_steps(2);
        let s = &h.state().session;
        assert_eq!(
            s.source,
            Some(MaterialSource::Analytic("grey matte".into()))
        );
        assert!(
            !s.backend.as_ref().expect("backend reopened").can_undo(),
            "fresh history"
        );
        assert!(
            s.has_kept_edits(&MaterialSource::Analytic("red plastic".into())),
            "the edited material is kept"
        );
        // Going back resumes the edit, with its undo history.
        h.get_by_label("red plastic  (edited)").click();
        h.run_steps(2);
        let s = &h.state().session;
        assert_eq!(
            s.source,
            Some(MaterialSource::Analytic("red plastic".into()))
        );
        assert!(s.backend.as_ref().expect("b").can_undo(), "history kept");
        let m = s.attributes().expect("attrs")[Attribute::Metallic.index()];
        assert!((m - 0.9).abs() < 0.05, "metallic edit kept: {m}");
        h.get_by_label("grey matte").click();
        h.run_steps(2);
        h.state_mut().wait_for_load();
        h.run_steps(2);
        // A file that is not MERL (here: a missing one) ends as an in-app error.
        let dir = tempfile::tempdir().expect("tmp");
        let bad = dir.path().join("not-merl.binary");
        std::fs::write(&bad, b"hello").expect("write");
        h.state_mut().ui_state.open_path = bad.display().to_string();
        h.run_steps(1);
        h.get_by_label("Open").click();
        h.run_steps(2);
        h.state_mut().wait_for_load();
        h.run_steps(2);
        let last = h.state().messages.last().expect("a message");
        assert_eq!(last.level, Level::Error);
        assert_eq!(
            last.text.matches("not-merl.binary").count(),
            1,
            "one message, the file named once: {}",
            last.text
        );
        // A missing file: the OS error said once.
        h.state_mut().ui_state.open_path = dir.path().join("nope.binary").display().to_string();
        h.run_steps(1);
        h.get_by_label("Open").click();
        h.run_steps(2);
        h.state_mut().wait_for_load();
        h.run_steps(2);
        let last = h.state().messages.last().expect("a message");
        assert_eq!(last.level, Level::Error);
        assert_eq!(last.text.matches("nope.binary").count(), 1, "{}", last.text);
        assert!(last.text.matches("os error").count() <= 1, "{}", last.text);
        assert_eq!(
            h.state().session.source,
            Some(MaterialSource::Analytic("grey matte".into())),
            "old material kept"
        );
    }

    #[test]
    fn dragging_on_the_sphere_moves_the_light_and_the_preview_draws() {
        let Some(mut h) = harness("dragging_on_the_sphere_moves_the_light_and_the_preview_draws")
        else {
            return;
        };
        let before = h.state().ui_state.light_dir;
        let img = h.render().expect("render");
        let sphere = h.state().sphere_rects[0];
        // The brightest red pixel inside the first sphere must be clearly red.
        let mut reddest = 0i32;
        for y in sphere.top() as u32..sphere.bottom() as u32 {
            for x in sphere.left() as u32..sphere.right() as u32 {
                let p = img.get_pixel(x, y).0;
                reddest = reddest.max(p[0] as i32 - p[2] as i32);
            }
        }
        assert!(
            reddest > 60,
            "the red sphere is drawn by the paint callback (max r-b {reddest})"
        );
        // Drag in the upper-right of the first sphere.
        let sphere_center = sphere.center();
        let r = sphere.width() / 2.0;
        h.drag_at(sphere_center + egui::vec2(0.45 * r, -0.45 * r));
        h.step();
        h.drop_at(sphere_center + egui::vec2(0.5 * r, -0.5 * r));
        h.run_steps(2);
        let after = h.state().ui_state.light_dir;
        assert_ne!(before, after);
        assert!(
            after[0] > 0.2 && after[1] > 0.2,
            "light moved up-right: {after:?}"
        );
    }

    /// Area (points²) of the opaque-filled rectangles the frame paints, nested shapes included.
    fn filled_rect_area(shapes: &[egui::epaint::ClippedShape]) -> f32 {
        fn walk(shape: &egui::Shape, clip: egui::Rect) -> f32 {
            match shape {
                egui::Shape::Vec(v) => v.iter().map(|s| walk(s, clip)).sum(),
                egui::Shape::Rect(r) if r.fill.a() > 0 => r.rect.intersect(clip).area().max(0.0),
                _ => 0.0,
            }
        }
        shapes.iter().map(|c| walk(&c.shape, c.clip_rect)).sum()
    }

    /// Under eframe the panels draw no fill of their own (eframe clears the frame to the panel
    /// colour): a full-window fill is the largest per-frame cost on software rasterizers (an
    /// empty 1280×800 window takes about 48 ms a frame on llvmpipe with a panel fill, 4.5 ms
    /// without). The harness wraps the UI in one filled frame of its own (≈ 1 screen); panels
    /// with fills would add another screen.
    #[test]
    fn panels_leave_the_background_to_the_host() {
        let mut areas = Vec::new();
        for host_clears in [true, false] {
            let Some(mut h) = harness_with("panels_leave_the_background_to_the_host", |o| {
                o.host_clears_background = host_clears
            }) else {
                return;
            };
            h.run();
            let screen = h.ctx.content_rect().area();
            areas.push(filled_rect_area(&h.output().shapes) / screen);
        }
        // Own fills (buttons, slider rails, plot and text-edit backgrounds) stay well under a screen.
        assert!(
            areas[0] < 1.5,
            "filled area {:.2} screens when the host clears the background",
            areas[0]
        );
        // Painting the background itself adds exactly one screen.
        assert!(
            (areas[1] - areas[0] - 1.0).abs() < 0.05,
            "filled area {areas:?} (screens) with/without the host clearing"
        );
    }

    /// The whole app with softpca's models: a slider edit is previewed by evaluating the basis
    /// on the GPU (nothing table-sized uploaded), and that preview renders what the CPU-built
    /// table of the same edit renders.
    #[test]
    fn the_app_previews_a_real_edit_from_the_basis_like_its_table() {
        // Trains or loads the shared test models once, so the app below finds them cached.
        if super::real_backend::factory().is_none() {
            return;
        }
        let Some(mut h) = real_app(
            "the_app_previews_a_real_edit_from_the_basis_like_its_table",
            Grid::MERL,
            "beige-fabric",
        ) else {
            return;
        };
        assert!(h.state().session.backend.is_some(), "real backend attached");
        assert!(
            !h.state().preview_evaluates_on_gpu(),
            "unedited: the table itself"
        );
        h.get_by_role_and_label(Role::Slider, "glossy")
            .set_value_accesskit(0.6);
        h.run_steps(2);
        assert!(
            (glossy(&h) - 0.6).abs() <= 0.02,
            "glossy ended at {:.3}, slider at 0.6",
            glossy(&h)
        );
        assert!(
            h.state().preview_evaluates_on_gpu(),
            "edit evaluated on the GPU"
        );
        let from_basis = h
            .state_mut()
            .render_offscreen(softpca_editor::preview::sphere::Slot::Edited, 128)
            .expect("render");
        let original = h
            .state_mut()
            .render_offscreen(softpca_editor::preview::sphere::Slot::Original, 128)
            .expect("render");
        h.state_mut().set_gpu_reconstruction(false);
        h.run_steps(1);
        assert!(!h.state().preview_evaluates_on_gpu());
        let from_table = h
            .state_mut()
            .render_offscreen(softpca_editor::preview::sphere::Slot::Edited, 128)
            .expect("render");
        let diff = super::real_backend::rel_mean_abs(&from_basis, &from_table);
        let change = super::real_backend::rel_mean_abs(&from_table, &original);
        println!("app preview: GPU basis vs CPU table {diff:.2e}, edit changed {change:.2e}");
        assert!(
            diff < GPU_CPU_BOUND,
            "GPU evaluation differs from the table: {diff:.3e}"
        );
        assert!(change > 1e-2, "the edit did not show: {change:.3e}");
    }

    /// The padlock beside a slider pins it through the app: on beige fabric with the class
    /// free (its box unticked), glossy 0.85 moves metallic far when nothing is pinned; after a
    /// click on metallic's padlock (which reads as ticked), the same request keeps metallic
    /// within the pin's band.
    #[test]
    fn the_padlock_pins_an_attribute_through_the_app() {
        if brdf_core::skip::data_or_skip().is_none() {
            return;
        }
        let Some(mut h) = real_app(
            "the_padlock_pins_an_attribute_through_the_app",
            Grid::COARSE,
            "beige-fabric",
        ) else {
            return;
        };
        let m = Attribute::Metallic.index();
        let metallic =
            |h: &Harness<'_, EditorApp>| h.state().session.attributes().expect("a backend")[m];
        h.get_by_role_and_label(Role::CheckBox, "keep class")
            .click();
        h.run_steps(2);
        assert!(!h.state().ui_state.keep_class, "keep class unticked");
        let m0 = metallic(&h);
        let mut moved = [0.0; 2];
        for (k, moved) in moved.iter_mut().enumerate() {
            if k == 1 {
                h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
                h.run_steps(2);
                assert_eq!(metallic(&h), m0, "undone to the loaded material");
                let pin = h.get_by_role_and_label(Role::CheckBox, "pin metallic");
                assert_eq!(
                    pin.accesskit_node().toggled(),
                    Some(egui::accesskit::Toggled::False)
                );
                pin.click();
                h.run_steps(2);
                assert!(h.state().ui_state.pinned[m], "the click pinned metallic");
                let pin = h.get_by_role_and_label(Role::CheckBox, "pin metallic");
                assert_eq!(
                    pin.accesskit_node().toggled(),
                    Some(egui::accesskit::Toggled::True)
                );
            }
            h.get_by_role_and_label(Role::Slider, "glossy")
                .set_value_accesskit(0.85);
            h.run_steps(3);
            *moved = (metallic(&h) - m0).abs();
        }
        assert_the_pin_held(moved);
    }

    /// The app on the real backend (softpca's models on the coarse grid, from the tests' cache),
    /// beside the fake-backend tests above: a slider edit lands where it is set (glossy within
    /// 0.02 of the slider, no shortfall shown), Ctrl+Z gives the loaded table back bit for bit and
    /// Ctrl+Shift+Z the edited one (value and table), and a snapshot records the real edit.
    #[test]
    fn real_backend_edit_lands_undoes_redoes_and_looks_right() {
        if brdf_core::skip::data_or_skip().is_none() {
            return;
        }
        let Some(mut h) = real_app(
            "real_backend_edit_lands_undoes_redoes_and_looks_right",
            Grid::COARSE,
            "beige-fabric",
        ) else {
            return;
        };
        assert!(h.state().session.backend.is_some(), "real backend attached");
        let g0 = glossy(&h);
        let table0 = h.state().session.edited().expect("table");
        let target = 0.5;
        h.get_by_role_and_label(Role::Slider, "glossy")
            .set_value_accesskit(target);
        h.run_steps(3);
        let g1 = glossy(&h);
        assert!(
            (g1 - target).abs() <= 0.02,
            "glossy {g0:.3} → {g1:.3}, slider at {target}"
        );
        assert!(
            h.state().shortfall.is_none(),
            "a reached edit shows no shortfall: {:?}",
            h.state().shortfall
        );
        let table1 = h.state().session.edited().expect("table");
        assert_ne!(
            table0.values(),
            table1.values(),
            "the edit reached the table"
        );
        h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
        h.run_steps(2);
        assert_eq!(glossy(&h), g0, "undo");
        assert_eq!(
            h.state().session.edited().expect("t").values(),
            table0.values(),
            "undo gives the loaded table back bit for bit"
        );
        h.key_press_modifiers(
            egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
            egui::Key::Z,
        );
        h.run_steps(3);
        assert_eq!(glossy(&h), g1, "redo");
        assert_eq!(
            h.state().session.edited().expect("t").values(),
            table1.values(),
            "redo gives the edited table back"
        );
        h.snapshot("editor_real_beige_fabric_glossy");
    }

    /// The layout from the smallest supported window to a large one: the spheres and slices
    /// scale, nothing is cut off (every slider, the slice views with their axis pickers and the
    /// lobe plot lie inside the window), and the snapshots record how it looks.
    #[test]
    fn snapshots_at_three_window_sizes() {
        let mut results = egui_kittest::SnapshotResults::new();
        for (w, hgt) in [(1000.0, 650.0), (1280.0, 800.0), (2560.0, 1440.0)] {
            let Some(mut h) = harness_sized(
                "snapshots_at_three_window_sizes",
                |_| {},
                egui::vec2(w, hgt),
            ) else {
                return;
            };
            h.get_by_role_and_label(Role::CheckBox, "pin metallic")
                .click();
            h.get_by_role_and_label(Role::Slider, "glossy")
                .set_value_accesskit(0.8);
            h.run_steps(3);
            let screen = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(w, hgt));
            for a in Attribute::ALL {
                let r = h.get_by_role_and_label(Role::Slider, a.label()).rect();
                assert!(
                    screen.contains_rect(r),
                    "{w}×{hgt}: slider {} at {r:?}",
                    a.label()
                );
                let pin = format!("pin {}", a.label());
                let r = h.get_by_role_and_label(Role::CheckBox, &pin).rect();
                assert!(screen.contains_rect(r), "{w}×{hgt}: {pin} at {r:?}");
            }
            for label in ["x axis", "y axis", "Save", "PNG", "Help", "reset light"] {
                let r = h.get_by_label(label).rect();
                assert!(screen.contains_rect(r), "{w}×{hgt}: {label} at {r:?}");
            }
            // The right-hand panel: the basis badge, the change column and the lobe plot's
            // legend lie inside the window, clear of its right edge.
            let inner = screen.shrink(2.0);
            for label in ["FULL PCA", "+0.28", "edited", "original", "scale"] {
                let r = h.get_by_label(label).rect();
                assert!(inner.contains_rect(r), "{w}×{hgt}: {label} at {r:?}");
            }
            let sizes = h.state().layout.expect("layout");
            if w > 2000.0 {
                // The room of a large window goes to the views and the edit panel.
                assert!(
                    sizes.sphere >= 500.0 && sizes.edit_panel >= 800.0,
                    "{sizes:?}"
                );
            }
            let sphere = h.state().sphere_rects[0];
            assert!(screen.contains_rect(sphere), "{w}×{hgt}: sphere {sphere:?}");
            eprintln!(
                "{w}×{hgt}: sphere {} pt, slices {} pt",
                sizes.sphere, sizes.slice
            );
            h.snapshot(format!("editor_{}x{}", w as u32, hgt as u32));
            results.extend(h.take_snapshot_results());
        }
    }

    /// Every glyph the editor paints (and the help, tooltips and reason sentences) exists in
    /// its fonts: no empty boxes.
    #[test]
    fn every_glyph_shown_is_in_the_fonts() {
        let Some(mut h) = harness("every_glyph_shown_is_in_the_fonts") else {
            return;
        };
        h.state_mut().help_open = true;
        h.run_steps(2);
        fn texts(shape: &egui::Shape, out: &mut Vec<String>) {
            match shape {
                egui::Shape::Vec(v) => v.iter().for_each(|s| texts(s, out)),
                egui::Shape::Text(t) => out.push(t.galley.job.text.clone()),
                _ => {}
            }
        }
        let mut all = Vec::new();
        for c in &h.output().shapes {
            texts(&c.shape, &mut all);
        }
        assert!(all.iter().any(|t| t.contains("Shortcuts")), "help drawn");
        all.push(softpca_editor::panels::gauge::gauge_tooltip(
            598.63,
            (0.4, 0.35),
        ));
        for (k, v) in softpca_editor::panels::help::SHORTCUTS {
            all.push(format!("{k} {v}"));
        }
        for (k, v) in softpca_editor::panels::help::VIEWS {
            all.push(format!("{k} {v}"));
        }
        for a in Attribute::ALL {
            all.push(softpca_editor::panels::sliders::describe(a).to_string());
        }
        let font = egui::FontId::proportional(12.0);
        let missing: Vec<(char, String)> = h.ctx.fonts_mut(|f| {
            all.iter()
                .flat_map(|t| t.chars().map(move |c| (c, t.clone())))
                .filter(|(c, _)| !c.is_control() && !f.has_glyph(&font, *c))
                .collect()
        });
        assert!(missing.is_empty(), "glyphs missing: {missing:?}");
    }

    /// Saving writes to the path the field shows (derived in the working folder from the
    /// material's name) and confirms it with an absolute path; the field follows the material.
    #[test]
    fn save_writes_the_shown_default_path() {
        let Some(mut h) = harness("save_writes_the_shown_default_path") else {
            return;
        };
        let work = tempfile::tempdir().expect("tmp");
        h.state_mut().set_working_dir(work.path().to_path_buf());
        let shown = h.state().ui_state.save_path.clone();
        assert_eq!(
            std::path::Path::new(&shown),
            work.path().join("red-plastic-edited.binary")
        );
        h.get_by_label("Save").click();
        h.run_steps(2);
        assert!(std::path::Path::new(&shown).is_file(), "saved to {shown}");
        let last = h.state().messages.last().expect("message");
        assert_eq!(last.level, Level::Info, "{}", last.text);
        assert!(last.text.contains(&shown), "{}", last.text);
        h.get_by_label("grey matte").click();
        h.run_steps(2);
        h.state_mut().wait_for_load();
        h.run_steps(2);
        assert_eq!(
            std::path::Path::new(&h.state().ui_state.save_path),
            work.path().join("grey-matte-edited.binary")
        );
        assert_eq!(
            std::path::Path::new(&h.state().ui_state.export_path),
            work.path().join("grey-matte-render")
        );
    }

    /// The split view: one sphere, original left of the line and edited right; dragging the
    /// line moves it (the light stays), W switches views, F1 opens the help.
    #[test]
    fn split_view_wipes_and_keys_switch() {
        let Some(mut h) = harness("split_view_wipes_and_keys_switch") else {
            return;
        };
        h.key_press(egui::Key::W);
        h.run_steps(2);
        assert_eq!(
            h.state().ui_state.compare,
            softpca_editor::state::CompareMode::Split
        );
        assert_eq!(h.state().sphere_rects.len(), 1);
        let light = h.state().ui_state.light_dir;
        let r = h.state().sphere_rects[0];
        let line = egui::pos2(
            r.left() + r.width() * h.state().ui_state.split,
            r.center().y,
        );
        h.drag_at(line);
        h.step();
        h.hover_at(line + egui::vec2(-0.2 * r.width(), 0.0));
        h.step();
        h.drop_at(line + egui::vec2(-0.25 * r.width(), 0.0));
        h.run_steps(2);
        let split = h.state().ui_state.split;
        // It follows the pointer (the last move, or the drop).
        assert!((0.22..=0.33).contains(&split), "split moved to {split}");
        assert_eq!(h.state().ui_state.light_dir, light, "the light stayed");
        h.key_press(egui::Key::F1);
        h.run_steps(2);
        assert!(h.state().help_open);
        h.key_press(egui::Key::Escape);
        h.run_steps(2);
        assert!(!h.state().help_open);
        h.key_press(egui::Key::W);
        h.run_steps(2);
        assert_eq!(h.state().sphere_rects.len(), 2);
    }
}

/// The real backend (softpca's `EditSession` behind the UI's `EditBackend`) on the full MERL grid
/// with the trained models: the same cache entry as the workspace tests
/// (`target/softpca-test-cache`, trained once). No GPU needed.
mod real_backend {
    use super::*;
    use softpca::Attribute;
    use softpca::BasisKind;
    use softpca_editor::backend::{BackendFactory, EditBackend, Holds};
    use softpca_editor::jobs::Progress;
    use softpca_editor::panels::slices::{SLICE_RES, Slice};
    use std::sync::{Arc, OnceLock};

    /// The reference data (missing: a failure unless `SOFTPCA_ALLOW_SKIP=1`).
    fn data_dir() -> Option<std::path::PathBuf> {
        brdf_core::skip::data_or_skip()
    }

    pub(super) fn factory() -> Option<&'static Arc<dyn BackendFactory>> {
        static F: OnceLock<Option<Arc<dyn BackendFactory>>> = OnceLock::new();
        F.get_or_init(|| {
            data_dir()?;
            let cache = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../target/softpca-test-cache");
            Some(
                softpca_editor::backend::real::load_models(
                    Grid::MERL,
                    Some(&cache),
                    &Progress::default(),
                )
                .expect("MERL-grid models"),
            )
        })
        .as_ref()
    }

    fn open(name: &str) -> Option<Box<dyn EditBackend>> {
        let f = factory()?;
        let src = brdf_core::sources::ReferenceSources::load(&data_dir()?).expect("sources");
        let t = src
            .tabulate_with(
                brdf_core::sources::SourceKind::Nbrdf,
                name,
                Grid::MERL,
                brdf_core::table::TabulateOptions {
                    horizon_tolerance: 0.01,
                },
            )
            .expect("tabulate");
        Some(f.open(Arc::new(t)).expect("open"))
    }

    fn assert_valid(t: &BrdfTable) {
        for c in 0..3 {
            for &v in t.channel(c) {
                assert!(v.is_finite(), "non-finite value");
                assert!(v >= 0.0 || v == -1.0, "negative value {v}");
            }
        }
    }

    /// Render `slot` of `r` with one key light at 128², linear RGBA.
    fn render_edited(
        r: &mut SphereRenderer,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        eval: Option<(&softpca_editor::backend::BasisEvaluation, usize, f32)>,
    ) -> Vec<[f32; 4]> {
        let params = ShadeParams {
            background_rgb: [0.0; 3],
            lights: vec![DirectionalLight {
                dir_view: [0.45, 0.5, 0.74],
                irradiance_rgb: [1.0; 3],
            }],
            ..ShadeParams::default()
        };
        r.render_offscreen(device, queue, Slot::Edited, &params, 128, eval)
            .expect("render")
    }

    /// Mean |a − b| over the pixels and channels, relative to the mean of `b`.
    pub(super) fn rel_mean_abs(a: &[[f32; 4]], b: &[[f32; 4]]) -> f64 {
        let (mut d, mut m) = (0.0f64, 0.0f64);
        for (x, y) in a.iter().zip(b) {
            for c in 0..3 {
                d += (x[c] as f64 - y[c] as f64).abs();
                m += y[c] as f64;
            }
        }
        d / m.max(1e-30)
    }

    /// The GPU evaluation of an edit from the basis (what the preview draws while a slider
    /// moves: only 17 numbers uploaded per edit) renders the same sphere as the CPU-built table
    /// of that edit, in the soft basis and, for an edit that switches, in the full basis; and it
    /// is not the original (the edit shows).
    #[test]
    fn gpu_reconstruction_renders_the_cpu_table_of_the_edit() {
        let Some(mut b) = open("beige-fabric") else {
            return;
        };
        let Some((adapter, device, queue)) =
            device_or_skip("gpu_reconstruction_renders_the_cpu_table_of_the_edit")
        else {
            return;
        };
        let original = b.table();
        assert!(
            b.evaluation().is_none(),
            "unedited: the table is the original"
        );
        let mut r = SphereRenderer::new(&device, &queue, wgpu::TextureFormat::Rgba8Unorm);
        r.upload_table(&device, &queue, Slot::Edited, Some(&original))
            .expect("upload");
        let before = render_edited(&mut r, &device, &queue, None);
        let mut seen = Vec::new();
        // From the loaded material each time: darker (stays soft), much glossier (switches to
        // full).
        for (attribute, target) in [(Attribute::Bright, 0.3), (Attribute::Glossy, 0.85)] {
            let Some(fresh) = open("beige-fabric") else {
                return;
            };
            b = fresh;
            let out = b
                .edit(attribute, target, &Holds::others(0.1))
                .expect("edit");
            let got = out.attributes[attribute.index()];
            // Reached, or stopped where it would stop keeping the look (and says so).
            let kept_look = out
                .stop_reason
                .as_deref()
                .is_some_and(|r| r.contains("keep class") || r.contains("keep body colour"));
            assert!(
                (got - target).abs() <= 0.02 || (kept_look && (got - target).abs() <= 0.1),
                "{attribute:?} → {target}: the edit ended at {got:.3} ({:?})",
                out.stop_reason
            );
            let eval = b
                .evaluation()
                .expect("an edited state evaluates from its basis");
            assert_eq!(eval.basis, b.active_basis());
            seen.push(eval.basis);
            let gb = b.gpu_basis(eval.basis).expect("basis data");
            let res = b.residual(eval.basis).expect("residual");
            assert_eq!(res.len(), 3 * gb.row_count);
            // Basis mode: the slot holds the original (validity), the edit comes from the basis.
            r.upload_table(&device, &queue, Slot::Edited, Some(&original))
                .expect("upload");
            r.set_basis(&device, std::sync::Arc::as_ptr(&gb) as usize, &gb)
                .expect("basis upload");
            r.set_residual(&device, &queue, eval.basis, 1, res)
                .expect("residual upload");
            assert!(r.basis_ready(eval.basis));
            let from_basis =
                render_edited(&mut r, &device, &queue, Some((&eval, gb.row_count, gb.eps)));
            // Table mode with the CPU table of the same state.
            let table = b.table();
            r.upload_table(&device, &queue, Slot::Edited, Some(&table))
                .expect("upload");
            let from_table = render_edited(&mut r, &device, &queue, None);
            let diff = rel_mean_abs(&from_basis, &from_table);
            let change = rel_mean_abs(&from_table, &before);
            let info = adapter.get_info();
            println!(
                "{attribute:?} → {target} ({:?}, scale {}): GPU basis vs CPU table {diff:.2e}, edit \
                 changed the image by {change:.2e} ({:?} {})",
                eval.basis, eval.scale, info.backend, info.name
            );
            assert!(
                diff < GPU_CPU_BOUND,
                "GPU evaluation differs from the table: {diff:.3e}"
            );
            assert!(
                change > 1e-2,
                "the edit did not change the image: {change:.3e}"
            );
        }
        assert_eq!(
            seen,
            vec![BasisKind::Soft, BasisKind::Full],
            "bases exercised"
        );
    }

    /// The app's session on beige fabric, as a slider and a Ctrl+click use it: glossy set to
    /// 0.38, then rough dragged to 0.27, keeps glossy where it was set (within the band a set
    /// attribute is held in); resetting rough then moves rough back toward its loaded value
    /// and leaves glossy's edit in place.
    #[test]
    fn a_second_edit_keeps_the_first_and_a_reset_resets_only_its_attribute() {
        let Some(b) = open("beige-fabric") else {
            return;
        };
        let (g, r) = (Attribute::Glossy, Attribute::Rough);
        let band = softpca::EditOptions::default().pin_band + 0.01;
        let loaded = b.original_attributes();
        let mut s = softpca_editor::session::Session::default();
        s.original = Some(b.table());
        s.backend = Some(b);
        let hold = Holds::others(f64::from(
            softpca_editor::state::UiState::default().hold_weight,
        ));
        let set = s.edit(g, 0.38, &hold).expect("glossy").attributes[g.index()];
        let second = s.edit(r, 0.27, &hold).expect("rough").attributes;
        assert!(
            (second[g.index()] - set).abs() <= band,
            "glossy {set:.3} → {:.3} when rough was edited",
            second[g.index()]
        );
        assert!(
            (second[r.index()] - loaded[r.index()]).abs() > 0.02,
            "the rough edit moved rough"
        );
        s.reset_attribute(r, &hold).expect("reset rough");
        let after = s.attributes().expect("attributes");
        assert!(
            (after[g.index()] - set).abs() <= band,
            "glossy {set:.3} → {:.3} when rough was reset",
            after[g.index()]
        );
        let back = (after[r.index()] - second[r.index()]) / (loaded[r.index()] - second[r.index()]);
        assert!(
            back > 0.5,
            "the reset took rough {:.3} → {:.3} (loaded {:.3})",
            second[r.index()],
            after[r.index()],
            loaded[r.index()]
        );
    }

    /// A pinned slider stays where it is while another one moves: beige fabric asked for
    /// glossy 0.85 with the class free moves metallic well beyond the pin's band when free;
    /// with metallic pinned it stays within the band (and the edit says so when it stops).
    #[test]
    fn a_pinned_slider_holds_while_another_moves() {
        let (g, m) = (Attribute::Glossy, Attribute::Metallic);
        let mut free = Holds::others(0.1);
        free.class = false;
        let mut pinned = free;
        pinned.pins[m.index()] = true;
        let mut moved = [0.0; 2];
        for (k, holds) in [free, pinned].iter().enumerate() {
            let Some(mut b) = open("beige-fabric") else {
                return;
            };
            let m0 = b.original_attributes()[m.index()];
            let out = b.edit(g, 0.85, holds).expect("edit");
            moved[k] = (out.attributes[m.index()] - m0).abs();
            eprintln!(
                "pinned {}: glossy {:.3}, metallic {m0:.3} → {:.3} ({:?})",
                k == 1,
                out.attributes[g.index()],
                out.attributes[m.index()],
                out.stop_reason
            );
            if k == 1 && out.stopped_short() {
                let why = out.stop_reason.as_deref().unwrap_or("");
                assert!(why.contains("metallic"), "stopped short, says: {why}");
            }
        }
        assert_the_pin_held(moved);
    }

    /// Blue acrylic made more matte through the app's session, each request from the loaded
    /// material (undone in between): asking for more never reaches less than asking for less.
    #[test]
    fn a_bigger_request_never_reaches_less_than_a_smaller_one() {
        let Some(b) = open("blue-acrylic") else {
            return;
        };
        let a = Attribute::Matte;
        let mut s = softpca_editor::session::Session::default();
        s.original = Some(b.table());
        s.backend = Some(b);
        let hold = Holds::others(f64::from(
            softpca_editor::state::UiState::default().hold_weight,
        ));
        let mut reached = Vec::new();
        for k in 0..8 {
            let target = 0.76 + 0.03 * f64::from(k);
            let out = s.edit(a, target, &hold).expect("edit");
            reached.push((target, out.attributes[a.index()]));
            eprintln!("matte {target:.2} → {:.3}", out.attributes[a.index()]);
            assert!(s.undo(), "undo back to the loaded material");
        }
        for w in reached.windows(2) {
            assert!(
                w[1].1 >= w[0].1 - 0.01,
                "matte {:.2} reached {:.3}, {:.2} reached {:.3}",
                w[1].0,
                w[1].1,
                w[0].0,
                w[0].1
            );
        }
    }

    /// Beige fabric through the UI's trait: starts soft, "more glossy" raises glossy step by step
    /// and switches to the full basis (a recorded switch event), every table is valid, the slice
    /// views show the current point inside the active basis' exact hull section, and undoing
    /// everything gives back the loaded table bit for bit.
    #[test]
    fn beige_fabric_glossy_up_through_the_editor_backend() {
        let Some(mut b) = open("beige-fabric") else {
            return;
        };
        let original = b.table();
        assert_eq!(b.active_basis(), BasisKind::Soft);
        let g0 = b.attributes()[Attribute::Glossy.index()];
        let mut last = g0;
        let mut switched = false;
        let mut steps = 0;
        let mut prev_violation = {
            let basis = b.active_basis();
            b.hull_polytope(basis)
                .expect("the real hull is a polytope")
                .max_violation(&b.point(basis))
        };
        for target in [0.4, 0.55, 0.7, 0.85] {
            let out = b
                .edit(Attribute::Glossy, target, &Holds::others(0.1))
                .expect("edit");
            steps += 1;
            let g = out.attributes[Attribute::Glossy.index()];
            assert!(g >= last - 0.02, "glossy went down: {last:.3} → {g:.3}");
            last = g;
            switched |= out.switched;
            if out.switched {
                let ev = b.switch_events();
                assert!(!ev.is_empty(), "switch event recorded for the views");
                assert_eq!((ev[0].from, ev[0].to), (BasisKind::Soft, BasisKind::Full));
                assert!(
                    b.path(BasisKind::Full).len() >= 2,
                    "edit path drawn in both views"
                );
            }
            assert_valid(&b.table());
            // The active basis' current point lies in its hull, and the slice view agrees.
            let basis = b.active_basis();
            let p = b.point(basis);
            let h = b.hull_polytope(basis).expect("the real hull is a polytope");
            // A material may start outside the hull of the rated training points (beige fabric
            // does, by 0.18 in pcL/100): an edit then never moves further out on any facet.
            let viol = h.max_violation(&p);
            if !out.switched {
                assert!(
                    viol <= prev_violation.max(0.0) + 1e-6,
                    "moved further outside the hull: {prev_violation:.3e} → {viol:.3e}"
                );
            }
            prev_violation = viol;
            let s = Slice::compute(b.as_ref(), basis, Attribute::Glossy, [0, 1]);
            let poly = s.outline.as_ref().expect("exact outline");
            // The hull's shadow on the plane contains its section and, inside the hull, the
            // point; the view frames the shadow, so the section and point are in view.
            let shadow = s.shadow.as_ref().expect("the real hull has a shadow");
            assert!(shadow.len() >= 3, "degenerate shadow {shadow:?}");
            let in_shadow = |q: [f64; 2]| {
                (0..shadow.len()).all(|i| {
                    let (a, c) = (shadow[i], shadow[(i + 1) % shadow.len()]);
                    (c[0] - a[0]) * (q[1] - a[1]) - (c[1] - a[1]) * (q[0] - a[0]) >= -1e-9
                })
            };
            for v in poly {
                assert!(in_shadow(*v), "section vertex {v:?} outside the shadow");
            }
            if viol <= 1e-9 {
                assert!(
                    in_shadow([p[0], p[1]]),
                    "point inside the hull, outside its shadow"
                );
            }
            assert!(s.x_range.0 <= p[0] && p[0] <= s.x_range.1);
            assert!(s.y_range.0 <= p[1] && p[1] <= s.y_range.1);
            let col =
                ((p[0] - s.x_range.0) / (s.x_range.1 - s.x_range.0) * SLICE_RES as f64) as usize;
            let row =
                ((s.y_range.1 - p[1]) / (s.y_range.1 - s.y_range.0) * SLICE_RES as f64) as usize;
            if viol < -1e-3 {
                assert!(poly.len() >= 3, "empty hull section through an inner point");
                let (r, c) = (row.min(SLICE_RES - 1), col.min(SLICE_RES - 1));
                let near_inside = (r.saturating_sub(1)..=(r + 1).min(SLICE_RES - 1)).any(|r| {
                    (c.saturating_sub(1)..=(c + 1).min(SLICE_RES - 1))
                        .any(|c| s.inside[r * SLICE_RES + c])
                });
                assert!(near_inside, "slice cells around an inner point are outside");
            }
            // The slice shows the backend's own network, cell by cell.
            for (i, v) in s.values.iter().enumerate().step_by(37) {
                let (r, c) = (i / SLICE_RES, i % SLICE_RES);
                let mut q = s.through;
                q[0] =
                    s.x_range.0 + (s.x_range.1 - s.x_range.0) * (c as f64 + 0.5) / SLICE_RES as f64;
                q[1] =
                    s.y_range.1 - (s.y_range.1 - s.y_range.0) * (r as f64 + 0.5) / SLICE_RES as f64;
                let want = b.predict(basis, Attribute::Glossy, &q);
                assert!(
                    (v - want).abs() < 1e-9,
                    "slice cell ({r}, {c}): {v} vs {want}"
                );
            }
            eprintln!("glossy → {target}: {g:.3} in {basis:?}, hull violation {viol:.3e}");
        }
        assert!(last > g0 + 0.3, "glossy {g0:.2} → {last:.2}");
        assert!(switched, "no soft → full switch");
        assert_eq!(b.active_basis(), BasisKind::Full);
        for _ in 0..steps {
            assert!(b.undo());
        }
        assert!(!b.can_undo());
        assert_eq!(b.active_basis(), BasisKind::Soft);
        let back = b.table();
        for c in 0..3 {
            assert_eq!(
                back.channel(c),
                original.channel(c),
                "undo restores the loaded table"
            );
        }
        assert!(b.redo());
        assert!(b.attributes()[Attribute::Glossy.index()] > g0 + 0.05);
    }

    /// Picking a point on the slice view moves the material there: its attributes become the
    /// network's predictions at the picked point (within the optimiser's tolerance).
    #[test]
    fn picking_a_point_moves_the_material_toward_it() {
        let Some(mut b) = open("blue-acrylic") else {
            return;
        };
        let basis = b.active_basis();
        let p0 = b.point(basis);
        let h = b.hull_polytope(basis).expect("polytope");
        // A point a little way toward the hull's inside along PC2 (still inside).
        let mut p = p0;
        p[1] += 0.05;
        if h.max_violation(&p) > 0.0 {
            p[1] -= 0.1;
        }
        assert!(h.max_violation(&p) <= 0.0, "picked point inside");
        let want: Vec<f64> = Attribute::ALL
            .iter()
            .map(|a| b.predict(basis, *a, &p).clamp(0.0, 1.0))
            .collect();
        b.jump_to(basis, p).expect("jump");
        let got = b.attributes();
        let err = Attribute::ALL
            .iter()
            .map(|a| (got[a.index()] - want[a.index()]).abs())
            .fold(0.0, f64::max);
        eprintln!("pick: largest attribute gap {err:.4}");
        assert!(err < 0.02, "largest attribute gap after the pick: {err:.3}");
        assert_valid(&b.table());
        assert!(b.undo());
    }
}
