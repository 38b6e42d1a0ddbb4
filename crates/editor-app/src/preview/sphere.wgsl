// Lit-sphere preview of a tabulated isotropic BRDF (MERL layout).
//
// Conventions (shared with `sphere.rs` and brdf-core's CPU renderer):
// - Orthographic view of the unit sphere filling the viewport; view space has x right, y up,
//   the viewer on +z looking down −z, so every pixel's outgoing direction is wo_view = (0, 0, 1).
// - Lights are directional: `dir` points from the surface towards the light (view space, unit),
//   `rgb` is the irradiance it delivers to a surface facing it. Outgoing radiance is
//   Σ f(wi, wo) · cos θi · E.
// - The table is MERL's channel-major f32 array (all R, all G, all B) in 1/sr; negative = invalid.
//   Cells are found exactly as the reference MERL reader does (θh through a square root, θd and φd
//   linearly, φd folded into [0, π) by reciprocity, each clamped).
// - Basis mode (recon.x = 1): an edit is evaluated here from its PCA basis instead of being read
//   from a table, so an edit uploads 17 numbers rather than a 17.5 MB table. The bound table is
//   then the original (it says which cells are valid); a valid cell with stored row r gives
//   channel c = scale · max((exp(offset[r] + w·res_c[r] + Σ_k a[k][c]·pc_k[r]) − ε)·inv_cos[r], 0),
//   softpca's `StateEvaluation::Reconstruction` (the CPU table, up to exp's rounding).
// - Two passes. `fs_accum` adds one batch of the shading integral to a per-slot Rgba16Float
//   accumulation image (additive blending): the directional lights exactly, and, with the
//   environment on, `rings × phis` half-vector samples of ∫ f(wi, wo) cos θi L_env(wi) dωi
//   (θh = u²·π/2 as MERL spaces θh, u and φh jittered per batch by an R2 sequence; each sample
//   reads the environment's mip level whose texel covers the sample's share of solid angle over
//   all batches, so the sum is smooth rather than a few point lights). With the environment on,
//   the batches hold the environment's light only; batch 0 also renders the directional lights
//   exactly into their own image and a low-resolution estimate of the environment's light
//   converged in one pass (every batch's samples at once), so the first frame is smooth. Which
//   of the three a draw renders is its vertex range (0–2, 3–5, 6–8). `fs_display` divides by
//   the batches accumulated, blends from the estimate towards the full-resolution sum as its
//   batches come in (all of it once converged), adds the lights, applies exposure, draws the
//   background and encodes sRGB. A batch is rendered only when what it depends on changed or the
//   image is not yet converged, so an idle preview costs a texture read per pixel and a still
//   one sharpens while the user looks.

const PI: f32 = 3.14159265358979;
const HALF_PI: f32 = 1.57079632679490;
const MAX_LIGHTS: u32 = 32u;

struct Light {
    // xyz: unit direction towards the light (view space); w unused.
    dir: vec4<f32>,
    // rgb: irradiance at normal incidence (linear); w unused.
    rgb: vec4<f32>,
}

struct Uniforms {
    // theta_h_res, theta_d_res, phi_d_res, cell_count of the bound table.
    grid: vec4<u32>,
    // x: number of lights, y: 1 = encode sRGB in the shader (non-sRGB target), z: 1 = environment
    // background, w: 1 = a table is bound (0 draws the sphere black).
    flags: vec4<u32>,
    // x: exposure multiplier, y: sphere radius in NDC units, z: environment intensity, w: unused.
    params: vec4<f32>,
    // rgb: linear background colour (when no environment background); a unused.
    background: vec4<f32>,
    // x: 1 = basis mode, y: rows of the basis, z: which basis (0 full, 1 soft; host side), w unused.
    recon: vec4<u32>,
    // x: residual weight w, y: energy scale, z: ε of the log mapping, w unused.
    recon_params: vec4<f32>,
    // a[k].rgb: the edit's coefficients.
    coef: array<vec4<f32>, 5>,
    // x: batch index (accumulation), y: environment rings per batch (0: no environment
    // lighting), z: φ samples per ring, w: mip levels of the environment.
    sampling: vec4<u32>,
    // x: batches that make a converged image, y: batches accumulated (display), z, w unused.
    sampling_params: vec4<f32>,
    lights: array<Light, MAX_LIGHTS>,
}

@group(0) @binding(0) var<uniform> u: Uniforms;
@group(0) @binding(1) var<storage, read> brdf_table: array<f32>;
@group(0) @binding(2) var env_tex: texture_2d<f32>;
@group(0) @binding(6) var env_sampler: sampler;
// Display pass only: the slot's accumulated radiance (sum over batches) and, with the
// environment on, the low-resolution converged estimate of its light (alpha 1 on the sphere)
// and the directional lights' radiance.
@group(0) @binding(7) var accum_tex: texture_2d<f32>;
@group(0) @binding(8) var estimate_tex: texture_2d<f32>;
@group(0) @binding(9) var lights_tex: texture_2d<f32>;

// What an accumulation draw renders (its vertex range / 3).
const PASS_BATCH: u32 = 0u;
const PASS_ESTIMATE: u32 = 1u;
const PASS_LIGHTS: u32 = 2u;
// Basis mode: 8 floats per stored row (offset, inv_cos, pc0..pc4, 0), the flat-cell → row map
// (0xffffffff: not stored) and the material's residual (3 × rows, channel-major).
@group(0) @binding(3) var<storage, read> basis_rows: array<f32>;
@group(0) @binding(4) var<storage, read> row_of_flat: array<u32>;
@group(0) @binding(5) var<storage, read> residual: array<f32>;

const NO_ROW: u32 = 0xffffffffu;

// The edit's value at a valid cell, from the basis (basis mode); 0 where the basis stores nothing.
fn basis_value(flat: u32) -> vec3<f32> {
    let row = row_of_flat[flat];
    if row == NO_ROW {
        return vec3<f32>(0.0);
    }
    let rows = u.recon.y;
    let b = row * 8u;
    let w = u.recon_params.x;
    var m = vec3<f32>(basis_rows[b])
        + w * vec3<f32>(residual[row], residual[rows + row], residual[2u * rows + row]);
    m = m + u.coef[0].rgb * basis_rows[b + 2u];
    m = m + u.coef[1].rgb * basis_rows[b + 3u];
    m = m + u.coef[2].rgb * basis_rows[b + 4u];
    m = m + u.coef[3].rgb * basis_rows[b + 5u];
    m = m + u.coef[4].rgb * basis_rows[b + 6u];
    let v = (exp(m) - vec3<f32>(u.recon_params.z)) * basis_rows[b + 1u];
    return max(v, vec3<f32>(0.0)) * u.recon_params.y;
}

struct VsOut {
    @builtin(position) position: vec4<f32>,
    @location(0) ndc: vec2<f32>,
    // What the accumulation draw renders: PASS_BATCH, PASS_ESTIMATE or PASS_LIGHTS.
    @location(1) @interpolate(flat) pass_kind: u32,
}

@vertex
fn vs_main(@builtin(vertex_index) vertex_index: u32) -> VsOut {
    // One triangle covering the viewport: (−1,−1), (3,−1), (−1,3).
    let v = vertex_index % 3u;
    let x = f32((v << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(v & 2u) * 2.0 - 1.0;
    var out: VsOut;
    out.position = vec4<f32>(x, y, 0.0, 1.0);
    out.ndc = vec2<f32>(x, y);
    out.pass_kind = vertex_index / 3u;
    return out;
}

// Rodrigues rotation of v about a unit axis, as the reference reader does.
fn rotate_vector(v: vec3<f32>, axis: vec3<f32>, angle_rad: f32) -> vec3<f32> {
    let s = sin(angle_rad);
    let c = cos(angle_rad);
    return v * c + axis * (dot(v, axis) * (1.0 - c)) + cross(axis, v) * s;
}

// Rusinkiewicz (θh, θd, φd) of a local-frame direction pair. Elevations use atan2 of the
// tangential length instead of acos(z): identical mathematically, far more precise in f32 near
// the specular peak where the square-root θh indexing is finest.
fn half_diff(wi_local: vec3<f32>, wo_local: vec3<f32>) -> vec3<f32> {
    let h = normalize(wi_local + wo_local);
    let theta_h = atan2(length(h.xy), h.z);
    let phi_h = atan2(h.y, h.x);
    let tmp = rotate_vector(wi_local, vec3<f32>(0.0, 0.0, 1.0), -phi_h);
    let d = rotate_vector(tmp, vec3<f32>(0.0, 1.0, 0.0), -theta_h);
    let theta_d = atan2(length(d.xy), d.z);
    let phi_d = atan2(d.y, d.x);
    return vec3<f32>(theta_h, theta_d, phi_d);
}

fn clamp_index(x: f32, n: u32) -> u32 {
    if !(x > 0.0) {
        return 0u;
    }
    let i = floor(x);
    if i >= f32(n - 1u) {
        return n - 1u;
    }
    return u32(i);
}

// Flat MERL cell index of Rusinkiewicz angles: φd_idx + θd_idx·nφ + θh_idx·nφ·nθd.
fn merl_flat_index(angles: vec3<f32>) -> u32 {
    let n_th = u.grid.x;
    let n_td = u.grid.y;
    let n_pd = u.grid.z;
    var th_idx = 0u;
    if angles.x > 0.0 {
        th_idx = clamp_index(sqrt(angles.x / HALF_PI) * f32(n_th), n_th);
    }
    let td_idx = clamp_index(angles.y / HALF_PI * f32(n_td), n_td);
    var phi_d = angles.z;
    if phi_d < 0.0 {
        phi_d = phi_d + PI;
    }
    let pd_idx = clamp_index(phi_d / PI * f32(n_pd), n_pd);
    return pd_idx + td_idx * n_pd + th_idx * n_pd * n_td;
}

// BRDF (1/sr, RGB) of a local-frame pair; 0 below the horizon, for degenerate pairs and invalid cells.
fn eval_brdf(wi_local: vec3<f32>, wo_local: vec3<f32>) -> vec3<f32> {
    if wi_local.z <= 0.0 || wo_local.z <= 0.0 {
        return vec3<f32>(0.0);
    }
    if dot(wi_local + wo_local, wi_local + wo_local) < 1e-12 {
        return vec3<f32>(0.0);
    }
    let flat = merl_flat_index(half_diff(wi_local, wo_local));
    let n = u.grid.w;
    let r = brdf_table[flat];
    if r < 0.0 {
        return vec3<f32>(0.0);
    }
    if u.recon.x == 1u {
        return basis_value(flat);
    }
    return max(vec3<f32>(r, brdf_table[n + flat], brdf_table[2u * n + flat]), vec3<f32>(0.0));
}

// Lat-long environment lookup at mip level `lod` (trilinear; the texture is Rgba16Float with a
// box-filtered mip chain). Direction convention: y up; u = atan2(x, −z)/(2π) + 1/2, v = acos(y)/π.
fn env_radiance(dir: vec3<f32>, lod: f32) -> vec3<f32> {
    let uu = atan2(dir.x, -dir.z) / (2.0 * PI) + 0.5;
    let vv = acos(clamp(dir.y, -1.0, 1.0)) / PI;
    return textureSampleLevel(env_tex, env_sampler, vec2<f32>(uu, vv), lod).rgb;
}

// Jittered half-vector quadrature of the environment's light reflected towards wo (local frame
// t, b, n), one batch `batch` of `batches`, `rings × u.sampling.z` samples. Per sample the
// weight is its solid angle of half vectors (u uniform per ring, θh = u²·π/2: dωh = sin θh · π u
// · du · dφ) times the Jacobian 4 cos θd from half vector to incoming direction.
fn env_batch(
    t: vec3<f32>,
    b: vec3<f32>,
    n: vec3<f32>,
    wo_local: vec3<f32>,
    rings: u32,
    batch: f32,
    batches: f32,
) -> vec3<f32> {
    let phis = u.sampling.z;
    let j1 = fract(0.5 + batch * 0.7548776662);
    let j2 = fract(0.5 + batch * 0.5698402910);
    let dims = vec2<f32>(textureDimensions(env_tex, 0));
    let texel0 = (2.0 * PI / dims.x) * (PI / dims.y);
    let max_lod = f32(max(u.sampling.w, 1u) - 1u);
    let nr = f32(rings);
    let np = f32(phis);
    var sum = vec3<f32>(0.0);
    for (var i = 0u; i < rings; i = i + 1u) {
        let uh = (f32(i) + j1) / nr;
        let th = uh * uh * HALF_PI;
        let sth = sin(th);
        let cth = cos(th);
        let dwh = sth * PI * uh / nr * (2.0 * PI / np);
        let rot = fract(j2 + f32(i) * 0.6180339887);
        for (var k = 0u; k < phis; k = k + 1u) {
            let ph = 2.0 * PI * (f32(k) + rot) / np;
            let h = vec3<f32>(sth * cos(ph), sth * sin(ph), cth);
            let cd = dot(wo_local, h);
            if cd <= 0.0 {
                continue;
            }
            let wi = 2.0 * cd * h - wo_local;
            if wi.z <= 0.0 {
                continue;
            }
            let dwi = 4.0 * cd * dwh;
            let f = eval_brdf(wi, wo_local);
            if f.r + f.g + f.b <= 0.0 {
                continue;
            }
            let wi_view = t * wi.x + b * wi.y + n * wi.z;
            // The sample's share of solid angle over all batches, in level-0 texels.
            let lod = clamp(0.5 * log2(max(dwi / batches, 1e-12) / texel0), 0.0, max_lod);
            sum = sum + f * wi.z * env_radiance(wi_view, lod) * dwi;
        }
    }
    return sum * u.params.z;
}

// sRGB opto-electronic transfer function of one linear value in [0, 1].
fn srgb_encode(x: f32) -> f32 {
    if x <= 0.0031308 {
        return 12.92 * x;
    }
    return 1.055 * pow(x, 1.0 / 2.4) - 0.055;
}

// Shaded linear radiance (before exposure) of the sphere point at NDC position p (|p| ≤ 1), as
// `pass_kind` renders it: without the environment a batch is the lights; with it a batch is
// this batch's environment samples, the estimate every batch's at once, the lights pass the
// directional lights alone.
fn shade_sphere(p: vec2<f32>, pass_kind: u32) -> vec3<f32> {
    let n = vec3<f32>(p.x, p.y, sqrt(max(1.0 - dot(p, p), 0.0)));
    // Any tangent frame works for an isotropic BRDF; this one is continuous over the visible half.
    var up = vec3<f32>(0.0, 1.0, 0.0);
    if abs(n.y) > 0.999 {
        up = vec3<f32>(1.0, 0.0, 0.0);
    }
    let t = normalize(cross(up, n));
    let b = cross(n, t);
    let wo_view = vec3<f32>(0.0, 0.0, 1.0);
    let wo_local = vec3<f32>(dot(wo_view, t), dot(wo_view, b), dot(wo_view, n));
    var rgb = vec3<f32>(0.0);
    let env_on = u.sampling.y > 0u;
    if env_on && pass_kind != PASS_LIGHTS {
        let batches = max(u.sampling_params.x, 1.0);
        if pass_kind == PASS_ESTIMATE {
            return env_batch(t, b, n, wo_local, u.sampling.y * u32(batches), 0.0, 1.0);
        }
        return env_batch(t, b, n, wo_local, u.sampling.y, f32(u.sampling.x), batches);
    }
    let count = min(u.flags.x, MAX_LIGHTS);
    for (var i = 0u; i < count; i = i + 1u) {
        let l = u.lights[i];
        let wi_local = vec3<f32>(dot(l.dir.xyz, t), dot(l.dir.xyz, b), dot(l.dir.xyz, n));
        if wi_local.z > 0.0 {
            rgb = rgb + eval_brdf(wi_local, wo_local) * wi_local.z * l.rgb.rgb;
        }
    }
    return rgb;
}

// One batch of the sphere's radiance (before exposure), added to the accumulation image;
// alpha 1 on the sphere.
@fragment
fn fs_accum(in: VsOut) -> @location(0) vec4<f32> {
    let p = in.ndc / u.params.y;
    if dot(p, p) > 1.0 || u.flags.w != 1u {
        return vec4<f32>(0.0);
    }
    return vec4<f32>(max(shade_sphere(p, in.pass_kind), vec3<f32>(0.0)), 1.0);
}

// The accumulated image divided by its batches, exposed, over the background, encoded.
@fragment
fn fs_display(in: VsOut) -> @location(0) vec4<f32> {
    let p = in.ndc / u.params.y;
    var rgb = vec3<f32>(0.0);
    if dot(p, p) > 1.0 {
        if u.flags.z == 1u {
            // A narrow perspective look into the environment behind the sphere.
            let dir = normalize(vec3<f32>(in.ndc.x * 0.5, in.ndc.y * 0.5, -1.0));
            rgb = max(env_radiance(dir, 0.0) * u.params.z * u.params.x, vec3<f32>(0.0));
        } else {
            // The flat background is a display colour: not exposed.
            rgb = u.background.rgb;
        }
    } else if u.flags.w == 1u {
        let dims = textureDimensions(accum_tex);
        let uv = vec2<f32>(in.ndc.x * 0.5 + 0.5, 0.5 - in.ndc.y * 0.5);
        let px = min(vec2<u32>(uv * vec2<f32>(dims)), dims - vec2<u32>(1u));
        let acc = textureLoad(accum_tex, px, 0).rgb;
        var lin = acc / max(u.sampling_params.y, 1.0);
        let target_batches = max(u.sampling_params.x, 1.0);
        if u.sampling.y > 0u {
            if u.sampling_params.y < target_batches {
                // Not converged: from the smooth estimate towards the sum as batches come in.
                let e = textureSampleLevel(estimate_tex, env_sampler, uv, 0.0);
                if e.a > 1e-3 {
                    let w = u.sampling_params.y / target_batches;
                    lin = mix(e.rgb / e.a, lin, w * w);
                }
            }
            lin = lin + textureLoad(lights_tex, px, 0).rgb;
        }
        rgb = max(lin * u.params.x, vec3<f32>(0.0));
    }
    if u.flags.y == 1u {
        let c = clamp(rgb, vec3<f32>(0.0), vec3<f32>(1.0));
        rgb = vec3<f32>(srgb_encode(c.r), srgb_encode(c.g), srgb_encode(c.b));
    }
    return vec4<f32>(rgb, 1.0);
}
