//! Linear-RGB images read from OpenEXR with bounded allocation (environment maps, renders).
//!
//! [`read_rgb_exr`] decodes the first RGB(A) layer of an OpenEXR stream. Every layer's size is
//! checked against a caller-given limit on both sides *before* the pixels are allocated, so a
//! header that announces a huge image is refused rather than trusted. Samples that are NaN, infinite
//! or negative are stored as 0 (radiance is finite and non-negative).
//!
//! ```
//! use brdf_core::hdr_image::{RgbImage, read_rgb_exr};
//! let img = RgbImage { width: 4, height: 2, rgb: vec![[0.5, 1.0, 2.0]; 8] };
//! let mut bytes = std::io::Cursor::new(Vec::new());
//! img.write_exr(&mut bytes).unwrap();
//! bytes.set_position(0);
//! assert_eq!(read_rgb_exr(bytes, 16, false).unwrap(), img);
//! ```

use std::io::{Read, Seek, SeekFrom, Write};

/// A row-major linear-RGB image.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels (row 0 first).
    pub height: usize,
    /// `width · height` linear RGB values, row-major.
    pub rgb: Vec<[f32; 3]>,
}

/// Why an OpenEXR image could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ExrReadError {
    /// The stream is not an OpenEXR file, or its header is broken.
    #[error("not a readable OpenEXR file: {0}")]
    NotExr(#[source] exr::error::Error),
    /// The file holds no layer.
    #[error("OpenEXR file has no layers")]
    NoLayers,
    /// A layer is 0 pixels wide or high.
    #[error("empty image ({width}×{height})")]
    Empty {
        /// Width of the layer.
        width: usize,
        /// Height of the layer.
        height: usize,
    },
    /// A layer exceeds the size limit.
    #[error("{width}×{height} is larger than the {max_side}-pixel limit per side")]
    TooLarge {
        /// Width of the layer.
        width: usize,
        /// Height of the layer.
        height: usize,
        /// The limit.
        max_side: usize,
    },
    /// The pixels could not be decoded (no RGB layer, corrupt or truncated data).
    #[error("could not decode RGB channels: {0}")]
    Decode(#[source] exr::error::Error),
    /// Seeking back to the start of the stream failed.
    #[error("{0}")]
    Io(#[from] std::io::Error),
}

/// Read the first RGB(A) layer (largest resolution level) of an OpenEXR stream. Refuses, before
/// allocating any pixels, a file with a layer wider or higher than `max_side`. `parallel` lets the
/// decoder decompress blocks on several threads.
pub fn read_rgb_exr(
    mut reader: impl Read + Seek,
    max_side: usize,
    parallel: bool,
) -> Result<RgbImage, ExrReadError> {
    use exr::prelude::*;
    let meta = exr::meta::MetaData::read_from_buffered(&mut reader, false)
        .map_err(ExrReadError::NotExr)?;
    if meta.headers.is_empty() {
        return Err(ExrReadError::NoLayers);
    }
    for header in meta.headers.iter() {
        let (width, height) = (header.layer_size.width(), header.layer_size.height());
        if width == 0 || height == 0 {
            return Err(ExrReadError::Empty { width, height });
        }
        if width > max_side || height > max_side {
            return Err(ExrReadError::TooLarge {
                width,
                height,
                max_side,
            });
        }
    }
    reader.seek(SeekFrom::Start(0))?;
    let create = |resolution: Vec2<usize>, _: &RgbaChannels| {
        // Bounded by the checks above (the decoder only yields layers of the headers read there);
        // a resolution outside them yields an empty image, refused below.
        let (w, h) = (resolution.width(), resolution.height());
        let n = if w <= max_side && h <= max_side {
            w * h
        } else {
            0
        };
        RgbImage {
            width: w,
            height: h,
            rgb: vec![[0.0; 3]; n],
        }
    };
    let set = |img: &mut RgbImage, position: Vec2<usize>, (r, g, b, _a): (f32, f32, f32, f32)| {
        let clean = |v: f32| if v.is_finite() { v.max(0.0) } else { 0.0 };
        if position.x() < img.width
            && let Some(px) = img.rgb.get_mut(position.y() * img.width + position.x())
        {
            *px = [clean(r), clean(g), clean(b)];
        }
    };
    let read = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(create, set)
        .first_valid_layer()
        .all_attributes();
    let image = if parallel {
        read.from_unbuffered(reader)
    } else {
        read.non_parallel().from_unbuffered(reader)
    }
    .map_err(ExrReadError::Decode)?;
    let img = image.layer_data.channel_data.pixels;
    if img.rgb.len() != img.width * img.height || img.rgb.is_empty() {
        return Err(ExrReadError::TooLarge {
            width: img.width,
            height: img.height,
            max_side,
        });
    }
    Ok(img)
}

impl RgbImage {
    /// Write as an RGB OpenEXR stream (32-bit float samples).
    pub fn write_exr(&self, out: &mut (impl Write + Seek)) -> Result<(), exr::error::Error> {
        use exr::prelude::*;
        let (w, h) = (self.width, self.height);
        let channels = SpecificChannels::rgb(|p: Vec2<usize>| {
            let c = self.rgb.get(p.y() * w + p.x()).copied().unwrap_or([0.0; 3]);
            (c[0], c[1], c[2])
        });
        Image::from_channels((w, h), channels)
            .write()
            .non_parallel()
            .to_buffered(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    fn encoded(img: &RgbImage) -> Vec<u8> {
        let mut c = Cursor::new(Vec::new());
        img.write_exr(&mut c).unwrap();
        c.into_inner()
    }

    #[test]
    fn round_trip_and_cleaning() {
        let mut img = RgbImage {
            width: 5,
            height: 3,
            rgb: (0..15).map(|i| [i as f32, 0.5 * i as f32, 1e3]).collect(),
        };
        let bytes = encoded(&img);
        for parallel in [false, true] {
            assert_eq!(read_rgb_exr(Cursor::new(&bytes), 5, parallel).unwrap(), img);
        }
        img.rgb[2] = [f32::NAN, -3.0, f32::INFINITY];
        let back = read_rgb_exr(Cursor::new(encoded(&img)), 8, false).unwrap();
        assert_eq!(back.rgb[2], [0.0, 0.0, 0.0]);
        assert_eq!(back.rgb[3], img.rgb[3]);
    }

    #[test]
    fn oversized_and_broken_files_are_refused() {
        let img = RgbImage {
            width: 9,
            height: 2,
            rgb: vec![[1.0; 3]; 18],
        };
        let bytes = encoded(&img);
        assert!(matches!(
            read_rgb_exr(Cursor::new(&bytes), 8, false),
            Err(ExrReadError::TooLarge {
                width: 9,
                height: 2,
                max_side: 8
            })
        ));
        // Every layer is checked, not only the first: a small non-RGB first layer must not let
        // a large RGB layer behind it through (the editor's loader checked only the first).
        use exr::prelude::*;
        let small = Layer::new(
            (2, 2),
            LayerAttributes::named("depth"),
            Encoding::UNCOMPRESSED,
            AnyChannels::sort(SmallVec::from_vec(vec![AnyChannel::new(
                "Z",
                FlatSamples::F32(vec![0.5; 4]),
            )])),
        );
        let big = Layer::new(
            (9, 2),
            LayerAttributes::named("rgb"),
            Encoding::UNCOMPRESSED,
            SpecificChannels::rgb(|_p: Vec2<usize>| (1.0f32, 1.0f32, 1.0f32)),
        );
        let mut c = Cursor::new(Vec::new());
        Image::empty(ImageAttributes::new(IntegerBounds::from_dimensions((9, 2))))
            .with_layer(small)
            .with_layer(big)
            .write()
            .non_parallel()
            .to_buffered(&mut c)
            .unwrap();
        c.set_position(0);
        assert!(matches!(
            read_rgb_exr(c, 8, false),
            Err(ExrReadError::TooLarge { width: 9, .. })
        ));
        assert!(matches!(
            read_rgb_exr(Cursor::new(b"not an exr file".to_vec()), 8, false),
            Err(ExrReadError::NotExr(_))
        ));
        assert!(matches!(
            read_rgb_exr(Cursor::new(&bytes[..bytes.len() / 2]), 16, false),
            Err(ExrReadError::Decode(_) | ExrReadError::NotExr(_))
        ));
    }
}
