//! Development probe: export a MERL file to RGL with given resolutions.
use brdf_core::rgl::{RglColour, RglOptions, export_rgl, write_rgl};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let t = brdf_core::read_merl(std::path::Path::new(&a[1])).unwrap();
    let o = RglOptions {
        theta_i_count: a[3].parse().unwrap(),
        vndf_res: a[4].parse().unwrap(),
        sample_res: a[5].parse().unwrap(),
        colour: if a[6] == "rgb" { RglColour::Rgb } else { RglColour::Spectral },
        uniform_fraction: a[7].parse().unwrap(),
        interpolation: if a[8] == "tri" { brdf_core::Interpolation::Trilinear } else { brdf_core::Interpolation::Nearest },
        ..Default::default()
    };
    let t0 = std::time::Instant::now();
    let b = export_rgl(&t, &o, "probe");
    eprintln!("export {:?}", t0.elapsed());
    write_rgl(std::path::Path::new(&a[2]), &b).unwrap();
}
