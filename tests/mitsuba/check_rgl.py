#!/usr/bin/env python3
"""Mitsuba 3 reads softpca's RGL export and renders what softpca renders.

For each MERL table given, `softpca export --rgl` writes an RGB and a spectral `.bsdf`; Mitsuba 3's
own `measured` plugin then loads them and is compared with softpca's own evaluation of the table
(`softpca lookup --pairs`, nearest cell: the lookup the writer samples by default and the path
tracer uses):

1. eval: Mitsuba's `bsdf.eval` / cos θo at random direction pairs (both uniform on the hemisphere,
   θ ≤ 85°) vs the table: median and 95th percentile of the relative luminance error, median
   angle between the RGB vectors (hue); the spectral file, evaluated at 5 nm steps and
   integrated with Mitsuba's CIE 1931 and D65 tables, vs the RGB file;
2. albedo: at θi = 0°, 30°, 60°, Mitsuba's `bsdf.sample` estimate (mean of its weights) vs a
   stratified cosine-weighted quadrature of the table;
3. sample/pdf: directions drawn by `bsdf.sample` binned on (cos θ, φ) against the bins'
   integrals of `bsdf.pdf` (Pearson χ² with bins merged to ≥ 5 expected samples, and the
   largest relative deviation among well-populated bins);
4. render: a sphere under an environment map, Mitsuba's `path` integrator vs
   `softpca render --path-trace`, relative RMS difference over the sphere's pixels.

Prints one line per check and a JSON summary (--json FILE); exits 1 if a threshold is missed.
Without Mitsuba it prints a SKIPPED line and exits 0, or 1 when --require is given (CI).
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time

# How softpca reads the table (the export's default and the path tracer's lookup).
INTERP = "nearest"

THRESHOLDS = {
    "eval_median_rel": 0.05,
    "eval_p95_rel": 0.25,
    "hue_median_deg": 2.0,
    "spectral_vs_rgb_median_rel": 0.02,
    "albedo_rel": 0.03,
    "render_rel_rms": 0.05,
}


def run(cmd, **kw):
    r = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if r.returncode != 0:
        sys.stderr.write(" ".join(map(str, cmd)) + "\n" + r.stdout + r.stderr)
        raise SystemExit(1)
    return r.stdout


def hemisphere(rng, n, max_theta_deg):
    """Uniform directions on the hemisphere with θ ≤ max_theta."""
    cmin = math.cos(math.radians(max_theta_deg))
    z = rng.uniform(cmin, 1.0, n)
    phi = rng.uniform(0, 2 * math.pi, n)
    r = np.sqrt(1 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def our_eval(softpca, table, wi, wo, work):
    path = os.path.join(work, "pairs.txt")
    np.savetxt(path, np.concatenate([wi, wo], axis=1), fmt="%.9f")
    out = run([softpca, "lookup", table, "--pairs", path, "--interp", INTERP])
    return np.loadtxt(out.splitlines()).reshape(-1, 3)


def lum(rgb):
    return rgb @ np.array([0.2126729, 0.7151522, 0.0721750])


def mitsuba_eval(bsdf, wi, wo):
    ctx = mi.BSDFContext()
    si = mi.SurfaceInteraction3f()
    out = np.zeros((len(wi), 3))
    for k in range(len(wi)):
        si.wi = mi.Vector3f(*wi[k])
        v = bsdf.eval(ctx, si, mi.Vector3f(*wo[k]))
        out[k] = [v[0], v[1], v[2]]
    return out / wo[:, 2:3]


def mitsuba_eval_spectral(bsdf, wi, wo):
    """Spectral eval integrated to linear sRGB with Mitsuba's CIE 1931 and D65 tables."""
    lams = np.arange(360.0, 831.0, 5.0)
    d65 = mi.load_dict({"type": "d65"})
    si = mi.SurfaceInteraction3f()
    weights = []
    for l in lams:
        si.wavelengths = mi.Spectrum([l] * 4)
        e = d65.eval(si)[0]
        xyz = mi.cie1931_xyz(float(l))
        weights.append([e * xyz[0], e * xyz[1], e * xyz[2]])
    weights = np.array(weights)
    weights /= weights[:, 1].sum()
    xyz_to_rgb = np.array([[3.2404542, -1.5371385, -0.4985314],
                           [-0.9692660, 1.8760108, 0.0415560],
                           [0.0556434, -0.2040259, 1.0572252]])
    white = xyz_to_rgb @ weights.sum(axis=0)
    ctx = mi.BSDFContext()
    out = np.zeros((len(wi), 3))
    for k in range(len(wi)):
        si.wi = mi.Vector3f(*wi[k])
        spec = []
        for j in range(0, len(lams), 4):
            chunk = list(lams[j:j + 4]) + [lams[-1]] * (4 - len(lams[j:j + 4]))
            si.wavelengths = mi.Spectrum(chunk)
            v = bsdf.eval(ctx, si, mi.Vector3f(*wo[k]))
            spec.extend([v[i] for i in range(4)][: len(lams[j:j + 4])])
        xyz = np.array(spec) @ weights
        out[k] = (xyz_to_rgb @ xyz) / white
    return out / wo[:, 2:3]


def check_eval(name, softpca, table, rgb_file, spec_file, n, work, rng):
    wi = hemisphere(rng, n, 85.0)
    wo = hemisphere(rng, n, 85.0)
    ours = our_eval(softpca, table, wi, wo, work)
    mi.set_variant("scalar_rgb")
    theirs = mitsuba_eval(mi.load_dict({"type": "measured", "filename": rgb_file}), wi, wo)
    yo, ym = lum(ours), lum(theirs)
    # Relative errors where the table is non-zero; where it is zero (invalid cells) Mitsuba's
    # value is reported against the table's median.
    keep = yo > 0
    rel = np.abs(ym[keep] - yo[keep]) / yo[keep]
    cosang = np.sum(ours[keep] * theirs[keep], axis=1) / (
        np.linalg.norm(ours[keep], axis=1) * np.linalg.norm(theirs[keep], axis=1) + 1e-30)
    hue = np.degrees(np.arccos(np.clip(cosang, -1, 1)))
    mi.set_variant("scalar_spectral")
    m = min(300, n)
    spec = mitsuba_eval_spectral(mi.load_dict({"type": "measured", "filename": spec_file}),
                                 wi[:m], wo[:m])
    ys, yr = lum(spec), lum(theirs[:m])
    ok_s = yr > 0
    spec_rel = np.abs(ys[ok_s] - yr[ok_s]) / yr[ok_s]
    zero_rel = float(ym[~keep].max() / np.median(yo[keep])) if (~keep).any() else 0.0
    res = {
        "pairs": int(keep.sum()),
        "zero_pairs": int((~keep).sum()),
        "zero_pairs_max_rel_to_median": zero_rel,
        "median_rel": float(np.median(rel)),
        "p95_rel": float(np.percentile(rel, 95)),
        "hue_median_deg": float(np.median(hue)),
        "spectral_vs_rgb_median_rel": float(np.median(spec_rel)),
        "spectral_vs_rgb_p95_rel": float(np.percentile(spec_rel, 95)),
    }
    return res


def our_albedo(softpca, table, theta_deg, strata, work):
    """∫ f cos θi dωi by midpoint quadrature over the half vector, θh = u²·π/2 (MERL's θh axis, so
    a sharp highlight is resolved): dωi = 4 (wo·h) dωh, dωh = sin θh · π u du dφh."""
    t = math.radians(theta_deg)
    wo = np.array([math.sin(t), 0.0, math.cos(t)])
    u = (np.arange(strata) + 0.5) / strata
    phi = (np.arange(2 * strata) + 0.5) / (2 * strata) * 2 * math.pi
    uu, pp = np.meshgrid(u, phi, indexing="ij")
    th = uu.ravel() ** 2 * math.pi / 2
    ph = pp.ravel()
    h = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=1)
    oh = h @ wo
    wi = 2 * oh[:, None] * h - wo
    jac = 4 * np.abs(oh) * np.sin(th) * math.pi * uu.ravel() * (1 / strata) * (2 * math.pi / (2 * strata))
    ok = (wi[:, 2] > 0) & (oh > 0)
    f = our_eval(softpca, table, wi[ok], np.tile(wo, (ok.sum(), 1)), work)
    return (f * (wi[ok, 2] * jac[ok])[:, None]).sum(axis=0)


def mitsuba_albedo(bsdf, theta_deg, n, rng):
    t = math.radians(theta_deg)
    ctx = mi.BSDFContext()
    si = mi.SurfaceInteraction3f()
    si.wi = mi.Vector3f(math.sin(t), 0.0, math.cos(t))
    u = rng.random((n, 3))
    acc = np.zeros(3)
    for k in range(n):
        bs, w = bsdf.sample(ctx, si, float(u[k, 0]), mi.Point2f(float(u[k, 1]), float(u[k, 2])))
        acc += [w[0], w[1], w[2]]
    return acc / n


def check_albedo(softpca, table, rgb_file, n, strata, work, rng):
    mi.set_variant("scalar_rgb")
    bsdf = mi.load_dict({"type": "measured", "filename": rgb_file})
    out = {}
    for theta in (0, 30, 60):
        a_ours = our_albedo(softpca, table, theta, strata, work)
        a_mi = mitsuba_albedo(bsdf, theta, n, rng)
        rel = float(abs(lum(a_mi) - lum(a_ours)) / max(lum(a_ours), 1e-12))
        out[str(theta)] = {"ours": a_ours.tolist(), "mitsuba": a_mi.tolist(), "rel": rel}
    return out


def check_sample_pdf(rgb_file, n, rng, theta_deg=40.0, res=(32, 32), sub=4):
    """Bin the half vectors of Mitsuba's samples on (u = √(2θh/π), φh) — the format's own
    parameterisation, which resolves a sharp highlight — and compare each bin's count with the
    integral of Mitsuba's pdf over it: p_h = pdf(ωo)·4(ωi·h), dωh = sin θh·π u du dφh."""
    mi.set_variant("scalar_rgb")
    bsdf = mi.load_dict({"type": "measured", "filename": rgb_file})
    ctx = mi.BSDFContext()
    si = mi.SurfaceInteraction3f()
    t = math.radians(theta_deg)
    wi = np.array([math.sin(t), 0.0, math.cos(t)])
    si.wi = mi.Vector3f(*wi)
    nu, nphi = res
    hist = np.zeros((nu, nphi))
    u = rng.random((n, 3))
    for k in range(n):
        bs, w = bsdf.sample(ctx, si, float(u[k, 0]), mi.Point2f(float(u[k, 1]), float(u[k, 2])))
        if bs.pdf <= 0 or bs.wo[2] <= 0:
            continue
        h = wi + np.array([bs.wo[0], bs.wo[1], bs.wo[2]])
        h /= np.linalg.norm(h)
        uh = math.sqrt(math.acos(min(1.0, h[2])) * 2 / math.pi)
        iu = min(int(uh * nu), nu - 1)
        ip = min(int((math.atan2(h[1], h[0]) + math.pi) / (2 * math.pi) * nphi), nphi - 1)
        hist[iu, ip] += 1
    expected = np.zeros((nu, nphi))
    du, dp = 1.0 / nu, 2 * math.pi / nphi
    for iu in range(nu):
        for ip in range(nphi):
            acc = 0.0
            for a in range(sub):
                for b in range(sub):
                    uh = (iu + (a + 0.5) / sub) * du
                    ph = -math.pi + (ip + (b + 0.5) / sub) * dp
                    th = uh * uh * math.pi / 2
                    h = np.array([math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)])
                    ih = float(wi @ h)
                    wo = 2 * ih * h - wi
                    if ih <= 0 or wo[2] <= 0:
                        continue
                    p = bsdf.pdf(ctx, si, mi.Vector3f(*wo))
                    acc += p * 4 * ih * math.sin(th) * math.pi * uh
            expected[iu, ip] = acc / (sub * sub) * du * dp * n
    # Pearson χ² over bins merged (in order of expected count) to ≥ 5 expected samples.
    order = np.argsort(expected.ravel())
    e, o = expected.ravel()[order], hist.ravel()[order]
    chi2, dof, ce, co = 0.0, 0, 0.0, 0.0
    for ei, oi in zip(e, o):
        ce += ei
        co += oi
        if ce >= 5:
            chi2 += (co - ce) ** 2 / ce
            dof += 1
            ce, co = 0.0, 0.0
    big = expected > 400
    dev = float(np.max(np.abs(hist[big] - expected[big]) / expected[big])) if big.any() else 0.0
    return {
        "samples": n,
        "chi2_per_dof": chi2 / max(dof - 1, 1),
        "dof": dof - 1,
        "pdf_mass": float(expected.sum() / n),
        "max_rel_dev_bins_over_400": dev,
    }


def make_env(path, width=256):
    """A smooth sky (blue-white gradient, brighter towards a sun at ~45° elevation) as EXR."""
    h = width // 2
    v = (np.arange(h) + 0.5) / h
    u = (np.arange(width) + 0.5) / width
    uu, vv = np.meshgrid(u, v)
    theta, phi = vv * math.pi, (uu - 0.5) * 2 * math.pi
    d = np.stack([np.sin(theta) * np.sin(phi), np.cos(theta), -np.sin(theta) * np.cos(phi)], -1)
    sun = np.array([0.45, 0.65, 0.6])
    sun /= np.linalg.norm(sun)
    c = np.clip(d @ sun, -1, 1)
    glow = 6.0 * np.exp((c - 1) / 0.02)
    up = np.clip(d[..., 1], 0, 1)
    sky = np.stack([0.35 + 0.3 * up, 0.45 + 0.3 * up, 0.6 + 0.4 * up], -1)
    ground = np.stack([0.25, 0.2, 0.15]) * np.ones_like(sky)
    img = np.where(d[..., 1:2] > 0, sky, ground) + glow[..., None]
    mi.set_variant("scalar_rgb")
    mi.Bitmap(img.astype(np.float32)).write(path)


def check_render(softpca, table, rgb_file, env, size, spp, work):
    t0 = time.time()
    ours_exr = os.path.join(work, "ours.exr")
    run([softpca, "render", table, "--path-trace", "--env", env, "--spp", str(spp),
         "--size", str(size), "-o", os.path.join(work, "ours.png"),
         "--exr", ours_exr])
    t_ours = time.time() - t0
    mi.set_variant("scalar_rgb")
    # softpca's lat-long u is Mitsuba's rotated by half a turn about the vertical axis.
    scene = mi.load_dict({
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 2, "hide_emitters": True},
        "sensor": {
            "type": "orthographic",
            "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 5], target=[0, 0, 0], up=[0, 1, 0]),
            "sampler": {"type": "independent", "sample_count": spp},
            "film": {"type": "hdrfilm", "width": size, "height": size, "rfilter": {"type": "box"}},
        },
        "env": {"type": "envmap", "filename": env,
                "to_world": mi.ScalarTransform4f().rotate(axis=[0, 1, 0], angle=180)},
        "sphere": {"type": "sphere", "bsdf": {"type": "measured", "filename": rgb_file}},
    })
    t0 = time.time()
    img = np.array(mi.render(scene, spp=spp))[..., :3]
    t_mi = time.time() - t0
    mi.Bitmap(img.astype(np.float32)).write(os.path.join(work, "mitsuba.exr"))
    ours = np.array(mi.Bitmap(ours_exr))[..., :3]
    c = (np.arange(size) + 0.5) / size * 2 - 1
    xx, yy = np.meshgrid(c, -c)
    mask = xx ** 2 + yy ** 2 < 0.97 ** 2
    diff = img[mask] - ours[mask]
    rel = float(np.sqrt(np.mean(diff ** 2)) / np.sqrt(np.mean(ours[mask] ** 2)))
    return {"size": size, "spp": spp, "rel_rms": rel, "mean_ratio": float(img[mask].mean() / ours[mask].mean()),
            "seconds_ours": t_ours, "seconds_mitsuba": t_mi,
            "images": [os.path.join(work, "mitsuba.exr"), ours_exr]}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--softpca", required=True)
    ap.add_argument("tables", nargs="+", help="MERL .binary files")
    ap.add_argument("--pairs", type=int, default=5000)
    ap.add_argument("--albedo-samples", type=int, default=10000)
    ap.add_argument("--albedo-strata", type=int, default=200)
    ap.add_argument("--pdf-samples", type=int, default=40000)
    ap.add_argument("--render-size", type=int, default=32)
    ap.add_argument("--render-spp", type=int, default=1024)
    ap.add_argument("--no-render", action="store_true")
    ap.add_argument("--work", default=None)
    ap.add_argument("--json", default=None)
    ap.add_argument("--require", action="store_true", help="fail (not skip) without Mitsuba")
    ap.add_argument("--export-args", default="", help="extra arguments for softpca export")
    args = ap.parse_args()
    global mi, np
    try:
        import numpy as np
        import mitsuba as mi
        mi.set_variant("scalar_rgb")
        mi.set_variant("scalar_spectral")
    except Exception as e:  # noqa: BLE001
        print(f"SKIPPED: Mitsuba 3 check (mitsuba/numpy not importable: {e}); run scripts/mitsuba-venv.sh")
        return 1 if args.require else 0
    work = args.work or tempfile.mkdtemp(prefix="softpca-mitsuba-")
    os.makedirs(work, exist_ok=True)
    rng = np.random.default_rng(1)
    env = os.path.join(work, "env.exr")
    make_env(env)
    failures, summary = [], {}
    for table in args.tables:
        name = os.path.splitext(os.path.basename(table))[0]
        d = os.path.join(work, name)
        os.makedirs(d, exist_ok=True)
        rgb_file, spec_file = os.path.join(d, name + "_rgb.bsdf"), os.path.join(d, name + "_spec.bsdf")
        extra = args.export_args.split()
        t0 = time.time()
        run([args.softpca, "export", table, "--rgl", "--colour", "rgb", "-o", rgb_file] + extra)
        run([args.softpca, "export", table, "--rgl", "--colour", "spectral", "-o", spec_file] + extra)
        s = {"export_seconds_both": time.time() - t0,
             "bytes_rgb": os.path.getsize(rgb_file), "bytes_spectral": os.path.getsize(spec_file)}
        s["eval"] = check_eval(name, args.softpca, table, rgb_file, spec_file, args.pairs, d, rng)
        s["albedo"] = check_albedo(args.softpca, table, rgb_file, args.albedo_samples, args.albedo_strata, d, rng)
        s["sample_pdf"] = check_sample_pdf(rgb_file, args.pdf_samples, rng)
        if not args.no_render:
            s["render"] = check_render(args.softpca, table, rgb_file, env, args.render_size, args.render_spp, d)
        e, a = s["eval"], s["albedo"]
        checks = [
            ("eval median rel. luminance error", e["median_rel"], THRESHOLDS["eval_median_rel"]),
            ("eval 95th pct rel. luminance error", e["p95_rel"], THRESHOLDS["eval_p95_rel"]),
            ("eval median hue angle (deg)", e["hue_median_deg"], THRESHOLDS["hue_median_deg"]),
            ("spectral vs RGB file median rel. error", e["spectral_vs_rgb_median_rel"], THRESHOLDS["spectral_vs_rgb_median_rel"]),
        ] + [(f"albedo θi={t}° rel. error", a[t]["rel"], THRESHOLDS["albedo_rel"]) for t in a]
        sp = s["sample_pdf"]
        checks.append(("sample/pdf: pdf integrates to (|1 − mass|)", abs(1 - sp["pdf_mass"]), 0.02))
        checks.append(("sample/pdf: χ²/dof", sp["chi2_per_dof"], 1.5))
        if "render" in s:
            checks.append((f"render rel. RMS ({s['render']['spp']} spp)", s["render"]["rel_rms"], THRESHOLDS["render_rel_rms"]))
        for label, value, limit in checks:
            ok = value <= limit
            print(f"{'ok  ' if ok else 'FAIL'} {name}: {label} = {value:.4f} (≤ {limit})")
            if not ok:
                failures.append(f"{name}: {label}")
        summary[name] = s
    if args.json:
        with open(args.json, "w") as f:
            json.dump(summary, f, indent=1)
    if failures:
        print("FAILED: " + "; ".join(failures))
        return 1
    print(f"Mitsuba 3 check passed for {len(args.tables)} materials (work dir {work})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
