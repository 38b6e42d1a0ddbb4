//! The editor's EXR environment-map decode path (`brdf_core::hdr_image::read_rgb_exr`, which
//! `EnvMap::load_exr` calls) on a byte buffer, with a small side limit so that the bound is what
//! is tested: never panics, never allocates a layer above the limit, and an accepted image has
//! width·height finite non-negative pixels.
#![no_main]

use brdf_core::hdr_image::read_rgb_exr;
use libfuzzer_sys::fuzz_target;

const MAX_SIDE: usize = 256;

fuzz_target!(|data: &[u8]| {
    let Ok(img) = read_rgb_exr(std::io::Cursor::new(data), MAX_SIDE, false) else {
        return;
    };
    assert!(img.width >= 1 && img.height >= 1);
    assert!(img.width <= MAX_SIDE && img.height <= MAX_SIDE);
    assert_eq!(img.rgb.len(), img.width * img.height);
    for px in &img.rgb {
        assert!(px.iter().all(|v| v.is_finite() && *v >= 0.0), "{px:?}");
    }
});
