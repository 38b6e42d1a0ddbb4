//! A first-time artist's session, as kittest drives it: a second Save asks before it replaces a
//! file, A and B are drawn by the same method under the same light in every preview mode, the
//! status bar speaks of the last action, Help names every control, the environment lighting is
//! smooth from its first frame, and the binary without a display says why in one sentence. GPU
//! tests skip with a printed `SKIPPED` line when no adapter exists (unless `CI` is set).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use softpca::Attribute;
use softpca_editor::app::EditorApp;
use softpca_editor::preview::sphere::Slot;
use std::path::Path;

fn harness(test: &str) -> Option<Harness<'static, EditorApp>> {
    common::app_harness(test, |_| {}, egui::vec2(1280.0, 800.0))
}

fn set_glossy(h: &mut Harness<'_, EditorApp>, v: f64) {
    h.get_by_role_and_label(Role::Slider, "glossy")
        .set_value_accesskit(v);
    h.run_steps(2);
}

fn temp_files(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .expect("ls")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".softpca-"))
        .collect()
}

/// Save writes the file; a second Save of a changed material leaves it alone and asks; "Save
/// as …-2" writes the numbered name, "Replace" replaces, Cancel (or Ctrl+S then Esc) writes
/// nothing; no temporary file is left behind.
#[test]
fn a_second_save_asks_and_never_overwrites_silently() {
    let Some(mut h) = harness("a_second_save_asks_and_never_overwrites_silently") else {
        return;
    };
    let work = tempfile::tempdir().expect("tmp");
    h.state_mut().set_working_dir(work.path().to_path_buf());
    let first = work.path().join("red-plastic-edited.binary");
    h.get_by_label("Save").click();
    h.run_steps(2);
    let saved = std::fs::read(&first).expect("first save");
    assert!(h.state().pending_save.is_none());

    set_glossy(&mut h, 0.85);
    h.get_by_label("Save").click();
    // The prompt is sized on its first frame and shown from the next.
    h.run_steps(4);
    assert_eq!(
        std::fs::read(&first).expect("still there"),
        saved,
        "the second Save replaced the file without asking"
    );
    let pending = h.state().pending_save.clone().expect("the prompt is up");
    assert_eq!(pending.path, first);
    let second = work.path().join("red-plastic-edited-2.binary");
    assert_eq!(pending.numbered, second);

    h.get_by_label("Save as red-plastic-edited-2.binary")
        .click();
    h.run_steps(2);
    assert!(h.state().pending_save.is_none(), "the prompt closed");
    let edited = std::fs::read(&second).expect("numbered save");
    assert_ne!(edited, saved, "the numbered file holds the edit");
    assert_eq!(std::fs::read(&first).expect("first"), saved);
    assert_eq!(Path::new(&h.state().ui_state.save_path), second);
    let msg = h.state().messages.last().expect("message").text.clone();
    assert!(msg.contains("red-plastic-edited-2.binary"), "{msg}");

    // Ctrl+S on the numbered file asks again; Esc keeps it as it is.
    set_glossy(&mut h, 0.3);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::S);
    h.run_steps(2);
    assert!(h.state().pending_save.is_some(), "Ctrl+S asks too");
    h.key_press(egui::Key::Escape);
    h.run_steps(2);
    assert!(h.state().pending_save.is_none(), "Esc cancels");
    assert_eq!(std::fs::read(&second).expect("second"), edited);
    assert!(!work.path().join("red-plastic-edited-3.binary").exists());

    // Replace, when asked for, replaces.
    h.get_by_label("Save").click();
    h.run_steps(4);
    h.get_by_label("Replace").click();
    h.run_steps(2);
    let replaced = std::fs::read(&second).expect("replaced");
    assert_ne!(replaced, edited, "Replace wrote the current edit");
    assert!(
        temp_files(work.path()).is_empty(),
        "{:?}",
        temp_files(work.path())
    );
}

/// The screen's pixels of the whole-pixel box inside `rect` (points = pixels here): its size
/// rounded down, so two rects of one size give lists of one length.
fn pixels(img: &image::RgbaImage, rect: egui::Rect) -> Vec<[u8; 3]> {
    let (x0, y0) = (rect.left().ceil() as u32, rect.top().ceil() as u32);
    let (w, h) = (
        (rect.width() - 1.0).floor() as u32,
        (rect.height() - 1.0).floor() as u32,
    );
    let mut out = Vec::new();
    for y in y0..(y0 + h).min(img.height()) {
        for x in x0..(x0 + w).min(img.width()) {
            let p = img.get_pixel(x, y).0;
            out.push([p[0], p[1], p[2]]);
        }
    }
    out
}

/// Largest channel difference and mean absolute difference (0–255) of two pixel lists.
fn differences(a: &[[u8; 3]], b: &[[u8; 3]]) -> (u8, f64) {
    assert_eq!(a.len(), b.len());
    let mut max = 0u8;
    let mut sum = 0u64;
    for (p, q) in a.iter().zip(b) {
        for c in 0..3 {
            let d = p[c].abs_diff(q[c]);
            max = max.max(d);
            sum += u64::from(d);
        }
    }
    (max, sum as f64 / (3 * a.len().max(1)) as f64)
}

/// Run frames (real time passes: the path tracer settles and refines) until `done` holds for
/// the frame just drawn, or panic.
fn run_until(h: &mut Harness<'_, EditorApp>, what: &str, done: impl Fn(&EditorApp) -> bool) {
    let start = std::time::Instant::now();
    while !done(h.state()) {
        assert!(
            start.elapsed().as_secs() < 120,
            "timed out waiting for {what}"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
        h.step();
    }
}

/// Median colour (0–255, per channel) of a pixel list: robust to the path tracer's fireflies.
fn median_rgb(px: &[[u8; 3]]) -> [f64; 3] {
    std::array::from_fn(|c| {
        let mut v: Vec<u8> = px.iter().map(|p| p[c]).collect();
        v.sort_unstable();
        v.get(v.len() / 2).copied().map_or(0.0, f64::from)
    })
}

/// The backdrop at a sphere square's top-left corner.
fn corner(img: &image::RgbaImage, r: egui::Rect) -> Vec<[u8; 3]> {
    pixels(
        img,
        egui::Rect::from_min_size(r.min + egui::vec2(1.0, 1.0), egui::vec2(8.0, 8.0)),
    )
}

/// A's and B's pixels as drawn now: the two squares side by side; in the split view the one
/// square with the line at the right edge (all A) and at the left edge (all B), the line's
/// columns left out.
fn a_and_b(h: &mut Harness<'_, EditorApp>) -> (Vec<[u8; 3]>, Vec<[u8; 3]>, egui::Rect) {
    let rects = h.state().sphere_rects.clone();
    if rects.len() == 2 {
        let img = h.render().expect("render");
        // Compare B at A's place: same size.
        let b = egui::Rect::from_min_size(rects[1].min, rects[0].size());
        return (pixels(&img, rects[0]), pixels(&img, b), rects[0]);
    }
    let r = rects[0].shrink2(egui::vec2(12.0, 0.0));
    let mut shot = |split: f32| {
        h.state_mut().ui_state.split = split;
        h.run_steps(2);
        pixels(&h.render().expect("render"), r)
    };
    let (a, b) = (shot(1.0), shot(0.0));
    (a, b, rects[0])
}

/// With no edit, A and B are the same material: every mode (the GPU preview with key and fill
/// lights or the environment, side by side or split; the path tracer with lights or the
/// environment) must draw them alike, backdrop included. A GPU A beside a path-traced B, or a
/// grey backdrop behind one and the sky behind the other, fails.
#[test]
fn a_and_b_are_rendered_alike_in_every_mode() {
    let Some(mut h) = common::app_harness(
        "a_and_b_are_rendered_alike_in_every_mode",
        |_| {},
        egui::vec2(1000.0, 650.0),
    ) else {
        return;
    };
    use softpca_editor::state::CompareMode;
    let modes = [
        ("GPU, key and fill", false, false, CompareMode::SideBySide),
        ("GPU, environment", true, false, CompareMode::SideBySide),
        ("GPU, environment, split", true, false, CompareMode::Split),
        (
            "path traced, key and fill",
            false,
            true,
            CompareMode::SideBySide,
        ),
        (
            "path traced, environment",
            true,
            true,
            CompareMode::SideBySide,
        ),
        (
            "path traced, key and fill, split",
            false,
            true,
            CompareMode::Split,
        ),
    ];
    let mut failures = Vec::new();
    for (name, env, traced, compare) in modes {
        {
            let s = &mut h.state_mut().ui_state;
            s.env_enabled = env;
            s.path_traced = traced;
            s.fill_light = !env;
            s.compare = compare;
        }
        h.run_steps(3);
        if traced {
            // The two refine side by side with the same per-pass seeds: at one sample count
            // they are the same image (compared on that frame, before either moves on).
            run_until(
                &mut h,
                "both path-traced images at one sample count",
                |app| {
                    app.path_traced_views().is_some_and(|[a, b]| {
                        !a.stale && !b.stale && a.spp == b.spp && (a.spp >= 8 || !a.refining)
                    })
                },
            );
        } else {
            h.run_steps(40);
        }
        let shown = h.state().path_traced_views().is_some();
        if traced != shown {
            failures.push(format!("{name}: path traced shown for A and B: {shown}"));
        }
        let (a, b, rect_a) = a_and_b(&mut h);
        let (max, mean) = differences(&a, &b);
        let (ma, mb) = (median_rgb(&a), median_rgb(&b));
        let gap = (0..3).map(|c| (ma[c] - mb[c]).abs()).fold(0.0, f64::max);
        println!("{name}: A vs B max {max}, mean |Δ| {mean:.3}, median colour gap {gap}");
        // Same material, light and method: the same pixels.
        // (A path-traced image is resampled onto the screen at each square's sub-pixel
        // offset, so even the noise-free one differs at the rim.)
        let (max_bound, mean_bound, gap_bound) = match (traced, env) {
            (false, _) => (2, 0.05, 0.05),
            (true, false) => (255, 1.0, 0.1),
            (true, true) => (255, 1.0, 0.1),
        };
        if max > max_bound || mean > mean_bound || gap > gap_bound {
            failures.push(format!(
                "{name}: A and B differ (max {max}, mean {mean:.3}, median colour gap {gap})"
            ));
        }
        if traced && compare == CompareMode::SideBySide {
            // The backdrop behind both path-traced spheres is what the GPU preview draws.
            let img = h.render().expect("render");
            let rects = h.state().sphere_rects.clone();
            let (ta, tb) = (corner(&img, rects[0]), corner(&img, rects[1]));
            h.state_mut().ui_state.path_traced = false;
            h.run_steps(3);
            let gpu = corner(&h.render().expect("render"), rect_a);
            for (which, t) in [("A", &ta), ("B", &tb)] {
                let (max, _) = differences(t, &gpu);
                if max > 3 {
                    failures.push(format!(
                        "{name}: {which}'s backdrop differs from the GPU preview's by {max}"
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The status bar's message is the last action's: after Reset all it says so; Redo and Undo
/// then say what they did; a new edit clears the old words.
#[test]
fn status_messages_belong_to_the_last_action() {
    let Some(mut h) = harness("status_messages_belong_to_the_last_action") else {
        return;
    };
    let last = |h: &Harness<'_, EditorApp>| h.state().messages.last().map(|m| m.text.clone());
    set_glossy(&mut h, 0.8);
    h.get_by_label("Reset all").click();
    h.run_steps(2);
    assert!(
        last(&h).is_some_and(|t| t.contains("back to the material as loaded")),
        "{:?}",
        last(&h)
    );
    h.get_by_label("Redo").click();
    h.run_steps(2);
    assert_eq!(last(&h).as_deref(), Some("redid the glossy edit"));
    h.get_by_label("Undo").click();
    h.run_steps(2);
    assert_eq!(last(&h).as_deref(), Some("undid the glossy edit"));
    set_glossy(&mut h, 0.6);
    assert_eq!(last(&h), None, "an edit retires the earlier message");
    assert_eq!(h.state().messages.len(), 0);
}

/// Help names every control on the screen (its accessible label appears in Help's text), and
/// the texts of the controls themselves are the ones Help explains.
#[test]
fn help_names_every_control() {
    let Some(mut h) = harness("help_names_every_control") else {
        return;
    };
    h.state_mut().ui_state.env_enabled = true;
    h.run_steps(2);
    let mut help = String::new();
    for (k, v) in softpca_editor::panels::help::SHORTCUTS
        .iter()
        .chain(&softpca_editor::panels::help::CONTROLS)
        .chain(&softpca_editor::panels::help::VIEWS)
    {
        help.push_str(k);
        help.push(' ');
        help.push_str(v);
        help.push('\n');
    }
    let help = help.to_lowercase();
    // Attribute sliders and their pins are explained as groups ("pin" once).
    assert!(help.contains("pin (the padlock beside each slider)"));
    let skip: Vec<String> = Attribute::ALL
        .iter()
        .flat_map(|a| [a.label().to_string(), format!("pin {}", a.label())])
        .collect();
    let mut missing = Vec::new();
    for role in [
        Role::Button,
        Role::CheckBox,
        Role::Slider,
        Role::ComboBox,
        Role::TextInput,
    ] {
        for node in h.query_all_by_role(role) {
            let Some(label) = node.accesskit_node().label() else {
                continue;
            };
            let label = label.trim().to_lowercase();
            // Attribute sliders and the material browser's entries are explained as groups.
            let in_browser = node.rect().left() < softpca_editor::layout::BROWSER_W;
            if label.is_empty() || in_browser || skip.contains(&label) {
                continue;
            }
            if !help.contains(&label) {
                missing.push(label);
            }
        }
    }
    missing.sort();
    missing.dedup();
    assert!(
        missing.is_empty(),
        "controls Help does not name: {missing:?}"
    );
}

/// The first frame with the environment on (one batch) is already smooth: within a few percent
/// of the converged image, where a single batch of the quadrature alone is a field of blotches.
#[test]
fn environment_lighting_is_smooth_from_the_first_frame() {
    let Some((_a, device, queue)) =
        common::device_or_skip("environment_lighting_is_smooth_from_the_first_frame")
    else {
        return;
    };
    let (_env, split, mut r) = common::sky_renderer(&device, &queue);
    let m = softpca_editor::material::AnalyticMaterial {
        kd: [0.05, 0.05, 0.05],
        ks: 0.8,
        exponent: 120.0,
    };
    let t = softpca_editor::material::tabulate_analytic(&m, brdf_core::merl::Grid::COARSE);
    r.upload_table(&device, &queue, Slot::Edited, Some(&t))
        .expect("upload");
    let params = softpca_editor::preview::uniforms::ShadeParams {
        lights: split.lights.clone(),
        env_lighting: true,
        background_rgb: [0.0; 3],
        ..Default::default()
    };
    let size = 96u32;
    let render = |r: &mut softpca_editor::preview::sphere::SphereRenderer, batches| {
        r.render_offscreen_after(&device, &queue, Slot::Edited, &params, size, None, batches)
            .expect("render")
    };
    let converged = render(&mut r, u32::MAX);
    let first = render(&mut r, 1);
    // Relative RMS over the sphere's inner disc (the rim's sub-pixel coverage differs).
    let n = size as usize;
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for (i, (a, b)) in first.iter().zip(&converged).enumerate() {
        let (x, y) = (
            ((i % n) as f64 + 0.5) / n as f64 * 2.0 - 1.0,
            ((i / n) as f64 + 0.5) / n as f64 * 2.0 - 1.0,
        );
        if x * x + y * y > 0.8 {
            continue;
        }
        for c in 0..3 {
            num += f64::from(a[c] - b[c]).powi(2);
            den += f64::from(b[c]).powi(2);
        }
    }
    let rel = (num / den.max(1e-30)).sqrt();
    println!("first frame vs converged: relative RMS {rel:.4}");
    assert!(rel < 0.03, "first frame relative RMS {rel:.4}");
}

/// Without a display, with `RUST_BACKTRACE=1` (as many Rust users have), the editor says why
/// in one sentence and exits with status 1: no backtrace.
#[cfg(all(unix, not(target_os = "macos")))]
#[test]
fn without_a_display_the_error_is_one_sentence() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_softpca-editor"))
        .arg("--demo-backend")
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env("RUST_BACKTRACE", "1")
        .output()
        .expect("run the editor");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(lines[0].contains("no display"), "{err}");
    assert!(
        !err.contains("backtrace") && !err.contains("Stack"),
        "{err}"
    );
}
