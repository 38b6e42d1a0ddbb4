//! The RGL measured-material reader (`brdf_core::rgl::read_rgl_bytes`) on a byte buffer: never
//! panics, never allocates beyond the buffer's size, and an accepted file evaluates to finite
//! non-negative values.
#![no_main]

use brdf_core::bxdf::Bxdf;
use brdf_core::glam::DVec3;
use brdf_core::rgl::read_rgl_bytes;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(brdf) = read_rgl_bytes(data) else {
        return;
    };
    let eval = brdf.evaluator();
    for (wo, wi) in [
        (DVec3::new(0.0, 0.0, 1.0), DVec3::new(0.3, 0.1, 0.9)),
        (DVec3::new(0.7, 0.0, 0.7), DVec3::new(-0.6, 0.2, 0.77)),
    ] {
        let v = eval.eval(wo, wi);
        assert!(v.iter().all(|x| x.is_finite() && *x >= 0.0), "{v:?}");
    }
    assert_eq!(read_rgl_bytes(&brdf.to_bytes()).as_ref(), Ok(&brdf));
});
