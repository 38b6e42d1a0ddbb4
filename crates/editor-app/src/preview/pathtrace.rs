//! The "path traced" preview of one sphere (A and B each have one, so both are rendered the
//! same way): brdf-core's Monte Carlo renderer ([`brdf_core::pathtrace`]: the table's
//! importance sampler and the environment's, one-sample MIS) refined progressively on a
//! background thread, plus the key and fill lights evaluated exactly ([`brdf_core::render`]: a
//! directional light needs no sampling), over the backdrop the GPU preview draws.
//!
//! Nothing of it runs on a frame: a scene change (another table version, light, environment or
//! strength) cancels the running worker and, once the user is not dragging, starts a new one
//! that builds the sampler ([`TableSampler::new`], a few hundred ms on the MERL grid) and the
//! environment's tables, then adds passes of [`SPP_PER_PASS`] samples per pixel up to
//! [`MAX_SPP`], sending the running mean after each pass. The frame only polls the channel and
//! uploads the newest image as a texture.
//!
//! The environment is the whole map (not the GPU preview's split into a smooth part and a few
//! bright lights), so the two previews can be compared: see the editor test
//! `gpu_environment_lighting_matches_the_path_tracer`.

use super::envmap::PreviewEnv;
use brdf_core::envmap::{EnvMap, EnvSampler};
use brdf_core::glam::DVec3;
use brdf_core::pathtrace::{PathTraceOptions, Strategy, choose_brdf_fraction, pixel_radiance};
use brdf_core::render::{DirectionalLight, LinearImage, RenderOptions, pixel_normal, render_table};
use brdf_core::sampling::rng::SplitMix64;
use brdf_core::sampling::{SamplerOptions, TableSampler};
use brdf_core::table::BrdfTable;
use brdf_core::table::Interpolation;
use rayon::prelude::*;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError, channel};

/// Samples per pixel added by one pass.
pub const SPP_PER_PASS: usize = 4;
/// Where refinement stops.
pub const MAX_SPP: usize = 1024;

/// What is rendered.
#[derive(Clone)]
pub struct Scene {
    /// The (edited) table.
    pub table: Arc<BrdfTable>,
    /// The environment (radiance already scaled by the strength), if lit by one.
    pub env: Option<Arc<EnvMap>>,
    /// Directional lights: view-space direction towards the light and RGB irradiance.
    pub lights: Vec<([f32; 3], [f32; 3])>,
    /// What is drawn behind the sphere (the map the GPU preview shows there, radiance scaled
    /// by the strength), or `None` for the flat background.
    pub backdrop: Option<Arc<EnvMap>>,
    /// Image side in pixels.
    pub size: usize,
}

/// The newest estimate.
#[derive(Clone, Debug)]
pub struct Estimate {
    /// Linear radiance, `size²` (lights exact, environment the running mean).
    pub image: LinearImage,
    /// Environment samples per pixel so far (0 without an environment).
    pub spp: usize,
    /// Refinement has ended (all of [`MAX_SPP`], or nothing to refine).
    pub done: bool,
    /// The pixels off the sphere hold the backdrop's radiance (else the flat background).
    pub backdrop: bool,
}

/// A background refinement of one [`Scene`].
pub struct Refinement {
    /// Identifies the scene (compared by the app to know when to restart).
    pub key: u64,
    cancel: Arc<AtomicBool>,
    rx: Receiver<Estimate>,
    /// The newest estimate received.
    pub latest: Option<Estimate>,
    finished: bool,
}

impl Drop for Refinement {
    fn drop(&mut self) {
        self.cancel.store(true, Ordering::Relaxed);
    }
}

/// The lights as brdf-core's renderer takes them.
fn directional(lights: &[([f32; 3], [f32; 3])]) -> Vec<DirectionalLight> {
    lights
        .iter()
        .map(|(d, e)| {
            let d = DVec3::new(d[0] as f64, d[1] as f64, d[2] as f64).normalize_or(DVec3::Z);
            DirectionalLight {
                theta_deg: d.z.clamp(-1.0, 1.0).acos().to_degrees(),
                phi_deg: d.y.atan2(d.x).to_degrees(),
                irradiance: e.map(f64::from),
            }
        })
        .collect()
}

/// Render `scene` progressively, calling `send` after the lights and after each pass; stops
/// early when `cancel` is set or `send` returns false. Runs on the calling thread (and rayon's
/// pool); deterministic in the scene.
pub fn refine(scene: &Scene, cancel: &AtomicBool, send: &mut dyn FnMut(Estimate) -> bool) {
    let n = scene.size.max(1);
    let mut lights = render_table(
        &scene.table,
        Interpolation::Nearest,
        &RenderOptions {
            size: n,
            lights: directional(&scene.lights),
            exposure_ev: 0.0,
        },
    );
    let backdrop = scene.backdrop.is_some();
    if let Some(map) = scene.backdrop.as_deref() {
        paint_backdrop(&mut lights, map);
    }
    let Some(env) = scene.env.as_deref() else {
        send(Estimate {
            image: lights,
            spp: 0,
            done: true,
            backdrop,
        });
        return;
    };
    if !send(Estimate {
        image: lights.clone(),
        spp: 0,
        done: false,
        backdrop,
    }) {
        return;
    }
    let sampler = TableSampler::new(scene.table.clone(), &SamplerOptions::default());
    let env_sampler = EnvSampler::new(env);
    if cancel.load(Ordering::Relaxed) {
        return;
    }
    let c = choose_brdf_fraction(&sampler, env, &env_sampler, n, 0);
    let mut sum = vec![[0.0f64; 3]; n * n];
    let mut spp = 0;
    for pass in 0..MAX_SPP / SPP_PER_PASS {
        let options = PathTraceOptions {
            size: n,
            spp: SPP_PER_PASS,
            seed: pass as u64,
            strategy: Strategy::MisMixture,
            exposure_ev: 0.0,
            brdf_fraction: Some(c),
        };
        sum.par_chunks_mut(n).enumerate().for_each(|(py, row)| {
            if cancel.load(Ordering::Relaxed) {
                return;
            }
            for (px, acc) in row.iter_mut().enumerate() {
                let Some(normal) = pixel_normal(px, py, n) else {
                    continue;
                };
                let mut rng = SplitMix64::for_stream(options.seed, (py * n + px) as u64);
                let l = pixel_radiance(&sampler, env, &env_sampler, normal, &options, &mut rng);
                for k in 0..3 {
                    acc[k] += l[k];
                }
            }
        });
        if cancel.load(Ordering::Relaxed) {
            return;
        }
        spp += SPP_PER_PASS;
        let passes = (pass + 1) as f64;
        let mut image = lights.clone();
        for (px, s) in image.rgb.iter_mut().zip(&sum) {
            for k in 0..3 {
                px[k] += (s[k] / passes) as f32;
            }
        }
        if !send(Estimate {
            image,
            spp,
            done: spp >= MAX_SPP,
            backdrop,
        }) {
            return;
        }
    }
}

/// Put `map`'s backdrop ([`PreviewEnv::backdrop`]) in the pixels off the sphere.
fn paint_backdrop(image: &mut LinearImage, map: &EnvMap) {
    let n = image.width.max(1);
    for (i, (px, on)) in image.rgb.iter_mut().zip(&image.mask).enumerate() {
        if *on {
            continue;
        }
        let x = ((i % n) as f32 + 0.5) / n as f32 * 2.0 - 1.0;
        let y = 1.0 - ((i / n) as f32 + 0.5) / n as f32 * 2.0;
        *px = map.backdrop([x, y]);
    }
}

impl Refinement {
    /// Start refining `scene` on a new thread; `ctx` is asked to repaint after each estimate.
    pub fn start(key: u64, scene: Scene, ctx: Option<egui::Context>) -> Refinement {
        let cancel = Arc::new(AtomicBool::new(false));
        let (tx, rx) = channel();
        let flag = cancel.clone();
        let spawned = std::thread::Builder::new()
            .name("softpca-path-trace".into())
            .spawn(move || {
                refine(&scene, &flag, &mut |e| {
                    let ok = tx.send(e).is_ok();
                    if let Some(c) = &ctx {
                        c.request_repaint();
                    }
                    ok && !flag.load(Ordering::Relaxed)
                });
            });
        if let Err(e) = spawned {
            tracing::error!("could not start the path tracing thread: {e}");
        }
        Refinement {
            key,
            cancel,
            rx,
            latest: None,
            finished: false,
        }
    }

    /// Take the newest estimate sent since the last poll; true when there is a new one.
    pub fn poll(&mut self) -> bool {
        let mut fresh = false;
        loop {
            match self.rx.try_recv() {
                Ok(e) => {
                    self.finished = e.done;
                    self.latest = Some(e);
                    fresh = true;
                }
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    self.finished = true;
                    break;
                }
            }
        }
        fresh
    }

    /// Still refining (more estimates to come).
    pub fn refining(&self) -> bool {
        !self.finished
    }
}

/// The app's side of the path-traced preview: the running refinement and the texture showing
/// its newest estimate.
#[derive(Default)]
pub struct PathTracedPreview {
    /// The refinement of the scene shown (or being started).
    pub refinement: Option<Refinement>,
    /// The newest estimate as a texture.
    pub texture: Option<egui::TextureHandle>,
    /// The key of the scene whose estimate the texture shows.
    pub shown_key: Option<u64>,
    /// Samples per pixel of the estimate shown.
    pub shown_spp: usize,
    /// The exposure the texture was made with.
    shown_exposure: f32,
}

impl PathTracedPreview {
    /// Poll the refinement and upload a new estimate (or the same at another exposure).
    pub fn update_texture(
        &mut self,
        ctx: &egui::Context,
        exposure_ev: f32,
        slot: super::sphere::Slot,
    ) {
        let Some(r) = &mut self.refinement else {
            return;
        };
        let fresh = r.poll();
        let Some(e) = &r.latest else {
            return;
        };
        if !fresh && self.shown_exposure == exposure_ev && self.texture.is_some() {
            return;
        }
        let img = color_image(&e.image, exposure_ev, [0.045; 3], e.backdrop);
        match &mut self.texture {
            Some(t) => t.set(img, egui::TextureOptions::LINEAR),
            None => {
                self.texture = Some(ctx.load_texture(
                    format!("path-traced preview {slot:?}"),
                    img,
                    egui::TextureOptions::LINEAR,
                ));
            }
        }
        self.shown_key = Some(r.key);
        self.shown_spp = e.spp;
        self.shown_exposure = exposure_ev;
    }

    /// Still refining the scene shown.
    pub fn refining(&self) -> bool {
        self.refinement.as_ref().is_some_and(|r| r.refining())
    }
}

/// An egui image of an estimate: exposure `2^ev`, sRGB; off the sphere the image's own
/// backdrop, exposed like the sphere (`backdrop`), or the flat display colour `background`
/// (linear, not exposed), as the GPU preview draws them.
pub fn color_image(
    image: &LinearImage,
    exposure_ev: f32,
    background: [f32; 3],
    backdrop: bool,
) -> egui::ColorImage {
    let k = 2f64.powf(f64::from(exposure_ev));
    let enc = |v: f64| (brdf_core::render::srgb_oetf(v).clamp(0.0, 1.0) * 255.0).round() as u8;
    let pixels = image
        .rgb
        .iter()
        .zip(&image.mask)
        .map(|(c, &on)| {
            let lit = on || backdrop;
            let c = if lit { *c } else { background };
            let k = if lit { k } else { 1.0 };
            egui::Color32::from_rgb(
                enc(c[0] as f64 * k),
                enc(c[1] as f64 * k),
                enc(c[2] as f64 * k),
            )
        })
        .collect();
    egui::ColorImage {
        size: [image.width, image.height],
        pixels,
        source_size: egui::vec2(image.width as f32, image.height as f32),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Under a constant environment of radiance 1 a Lambertian of albedo ρ reflects exactly ρ:
    /// the refinement converges to it, and a set cancel flag stops it before the first pass.
    #[test]
    fn white_furnace_and_cancel() {
        let rho = 0.5f32;
        let table = Arc::new(BrdfTable::constant(
            brdf_core::merl::Grid::COARSE,
            [rho / std::f32::consts::PI; 3],
            None,
        ));
        let scene = Scene {
            table,
            env: Some(Arc::new(EnvMap::constant(32, 16, [1.0; 3]))),
            lights: Vec::new(),
            size: 16,
            backdrop: None,
        };
        let never = AtomicBool::new(false);
        let mut last = None;
        let mut count = 0;
        refine(&scene, &never, &mut |e| {
            count += 1;
            let stop = e.spp >= 64;
            last = Some(e);
            !stop
        });
        let e = last.expect("estimates");
        assert_eq!(e.spp, 64);
        assert_eq!(count, 1 + 64 / SPP_PER_PASS);
        let centre = e.image.rgb[8 * 16 + 8][0];
        assert!((centre - rho).abs() < 0.02, "{centre}");
        let cancelled = AtomicBool::new(true);
        let mut got = Vec::new();
        refine(&scene, &cancelled, &mut |e| {
            got.push(e.spp);
            true
        });
        assert_eq!(
            got,
            vec![0],
            "only the lights' image before the cancel is seen"
        );
    }
}
