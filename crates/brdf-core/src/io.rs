//! MERL `.binary` files: read and write, exactly as the reference reader (`BRDFRead.cpp`) lays
//! them out, for any grid size.
//!
//! # Format
//! - Header: three little-endian `i32` dims `(nθh, nθd, nφd)` — `(90, 90, 180)` for MERL.
//! - Then `3·n` little-endian `f64` (n = product of the dims), channel-major (all R, all G, all B),
//!   each channel in the flat cell order of [`Grid::flat_index`].
//! - Stored value × [`CHANNEL_SCALE`] = BRDF in 1/sr. Negative stored values mark invalid
//!   (below-horizon) samples; any negative channel makes the whole cell invalid. On writing, invalid
//!   cells are stored as −1.0 in all three channels.
//!
//! The reader checks the header and the exact file size (`12 + 24·n` bytes) *before* allocating
//! anything for the data, refuses dims above [`MAX_CELLS`], and reports NaN/Inf with the index of
//! the offending value (or a finite value too large for the table's f32). Writing goes to a temporary
//! file in the target directory that is synced to disk, renamed over the target only once complete,
//! and the directory synced after the rename (a saved file survives a power cut).
//!
//! ```
//! use brdf_core::{io, table::BrdfTable, merl::Grid};
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("lambert.binary");
//! let t = BrdfTable::constant(Grid::new(4, 4, 8).unwrap(), [0.1, 0.2, 0.3], Some(0.0));
//! io::write_merl(&path, &t).unwrap();
//! assert_eq!(io::read_merl(&path).unwrap(), t);
//! ```

use crate::merl::{CHANNEL_SCALE, Grid, INVALID_VALUE};
use crate::table::BrdfTable;
use rayon::prelude::*;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// Size of the header (three `i32`).
pub const HEADER_BYTES: u64 = 12;
/// The largest table the reader accepts, in cells (2^27 ≈ 134 M cells, a 3.2 GB file; MERL has
/// 1.458 M). Larger dims are refused before any allocation.
pub const MAX_CELLS: u64 = 1 << 27;

/// Why a MERL file could not be read or written. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum MerlError {
    /// An operating-system error (missing file, permissions, disk full…).
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The path is a directory.
    #[error("{path}: is a directory, not a MERL .binary file")]
    IsADirectory {
        /// The path.
        path: PathBuf,
    },
    /// The path exists but is not a regular file (socket, device…).
    #[error("{path}: not a regular file")]
    NotAFile {
        /// The path.
        path: PathBuf,
    },
    /// The file is empty.
    #[error("{path}: empty file (a MERL file starts with a 12-byte header)")]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// The file is shorter than its header announces.
    #[error("{path}: truncated: dims {dims:?} need {expected} bytes, the file has {got}")]
    Truncated {
        /// The file.
        path: PathBuf,
        /// The dims read from the header (zeros when the header itself is incomplete).
        dims: [i32; 3],
        /// Bytes needed.
        expected: u64,
        /// Bytes present.
        got: u64,
    },
    /// The file is longer than its header announces.
    #[error("{path}: size mismatch: dims {dims:?} need {expected} bytes, the file has {got}")]
    TrailingBytes {
        /// The file.
        path: PathBuf,
        /// The dims read from the header.
        dims: [i32; 3],
        /// Bytes needed.
        expected: u64,
        /// Bytes present.
        got: u64,
    },
    /// A dimension is zero or negative.
    #[error("{path}: bad header: dims {dims:?} must all be positive (MERL: [90, 90, 180])")]
    BadDims {
        /// The file.
        path: PathBuf,
        /// The dims read.
        dims: [i32; 3],
    },
    /// The dims describe a table larger than [`MAX_CELLS`] (or their product overflows).
    #[error(
        "{path}: bad header: dims {dims:?} describe {cells} cells, more than the {max} this reader accepts"
    )]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The dims read.
        dims: [i32; 3],
        /// Product of the dims (saturated).
        cells: u64,
        /// [`MAX_CELLS`].
        max: u64,
    },
    /// A stored value is NaN or infinite.
    #[error(
        "{path}: value {index} (channel {channel}, cell {cell}) is not finite ({value}); \
         MERL files hold finite numbers, negative for invalid samples"
    )]
    NotFinite {
        /// The file.
        path: PathBuf,
        /// Index of the value among the `3·n` stored doubles.
        index: usize,
        /// Channel 0 = R, 1 = G, 2 = B.
        channel: usize,
        /// Flat cell index.
        cell: usize,
        /// The value.
        value: f64,
    },
    /// A stored value is finite but its physical value (× [`CHANNEL_SCALE`]) does not fit the
    /// table's 32-bit floats.
    #[error(
        "{path}: value {index} (channel {channel}, cell {cell}) is {value}, too large for a BRDF \
         table (above {max:e} 1/sr after scaling)",
        max = f32::MAX
    )]
    ValueTooLarge {
        /// The file.
        path: PathBuf,
        /// Index of the value among the `3·n` stored doubles.
        index: usize,
        /// Channel 0 = R, 1 = G, 2 = B.
        channel: usize,
        /// Flat cell index.
        cell: usize,
        /// The value.
        value: f64,
    },
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> MerlError + '_ {
    move |source| MerlError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Expected file size for a grid: `12 + 24·cells`.
pub fn expected_file_size(grid: Grid) -> u64 {
    HEADER_BYTES + 24 * grid.cell_count() as u64
}

/// Validate a header's dims: the grid and the exact file size they imply.
pub fn grid_from_dims(path: &Path, dims: [i32; 3]) -> Result<(Grid, u64), MerlError> {
    if dims.iter().any(|d| *d <= 0) {
        return Err(MerlError::BadDims {
            path: path.to_path_buf(),
            dims,
        });
    }
    let cells = (dims[0] as u64)
        .checked_mul(dims[1] as u64)
        .and_then(|v| v.checked_mul(dims[2] as u64))
        .unwrap_or(u64::MAX);
    if cells > MAX_CELLS {
        return Err(MerlError::TooLarge {
            path: path.to_path_buf(),
            dims,
            cells,
            max: MAX_CELLS,
        });
    }
    let grid = Grid::new(dims[0] as usize, dims[1] as usize, dims[2] as usize).ok_or(
        MerlError::TooLarge {
            path: path.to_path_buf(),
            dims,
            cells,
            max: MAX_CELLS,
        },
    )?;
    Ok((grid, HEADER_BYTES + 24 * cells))
}

/// Read a MERL `.binary` file (any grid size) into a table in physical units.
pub fn read_merl(path: impl AsRef<Path>) -> Result<BrdfTable, MerlError> {
    let path = path.as_ref();
    let meta = std::fs::metadata(path).map_err(io_err(path))?;
    if meta.is_dir() {
        return Err(MerlError::IsADirectory {
            path: path.to_path_buf(),
        });
    }
    if !meta.is_file() {
        return Err(MerlError::NotAFile {
            path: path.to_path_buf(),
        });
    }
    let mut file = std::fs::File::open(path).map_err(io_err(path))?;
    let size = file.metadata().map_err(io_err(path))?.len();
    read_merl_from_reader(&mut file, size, path)
}

/// Decode the bytes of a whole MERL file held in memory (`name` only names it in errors), with
/// the same checks as [`read_merl`].
pub fn read_merl_from_bytes(bytes: &[u8], name: &Path) -> Result<BrdfTable, MerlError> {
    let mut reader = bytes;
    read_merl_from_reader(&mut reader, bytes.len() as u64, name)
}

/// Decode a MERL file from a reader that yields exactly `size` bytes (`name` only names it in
/// errors). The header and `size` are checked against each other before anything is allocated for
/// the data, so a header asking for more than [`MAX_CELLS`] cells, or for more bytes than `size`,
/// is refused without allocating; a reader that ends early gives [`MerlError::Truncated`].
pub fn read_merl_from_reader(
    reader: &mut impl Read,
    size: u64,
    name: &Path,
) -> Result<BrdfTable, MerlError> {
    let path = name;
    if size == 0 {
        return Err(MerlError::Empty {
            path: path.to_path_buf(),
        });
    }
    let mut header = [0u8; HEADER_BYTES as usize];
    if size < HEADER_BYTES {
        return Err(MerlError::Truncated {
            path: path.to_path_buf(),
            dims: [0; 3],
            expected: HEADER_BYTES,
            got: size,
        });
    }
    if let Err(e) = reader.read_exact(&mut header) {
        if e.kind() == std::io::ErrorKind::UnexpectedEof {
            return Err(MerlError::Truncated {
                path: path.to_path_buf(),
                dims: [0; 3],
                expected: HEADER_BYTES,
                got: 0,
            });
        }
        return Err(io_err(path)(e));
    }
    let dims = [0usize, 1, 2].map(|i| {
        i32::from_le_bytes([
            header[4 * i],
            header[4 * i + 1],
            header[4 * i + 2],
            header[4 * i + 3],
        ])
    });
    let (grid, expected) = grid_from_dims(path, dims)?;
    if size < expected {
        return Err(MerlError::Truncated {
            path: path.to_path_buf(),
            dims,
            expected,
            got: size,
        });
    }
    if size > expected {
        return Err(MerlError::TrailingBytes {
            path: path.to_path_buf(),
            dims,
            expected,
            got: size,
        });
    }
    decode_stream(path, grid, reader, dims, expected)
}

/// Decode the data part (after the header) of a MERL file while reading it: the file is read in
/// blocks into one small reused buffer and converted straight into the table, so no second
/// file-sized buffer is allocated (fresh pages are what dominates the cost of a naive read).
fn decode_stream(
    path: &Path,
    grid: Grid,
    file: &mut impl Read,
    dims: [i32; 3],
    expected: u64,
) -> Result<BrdfTable, MerlError> {
    const BLOCK_VALUES: usize = 1 << 17; // 1 MiB of f64 per read
    let n = grid.cell_count();
    let mut values: Vec<f32> = Vec::with_capacity(3 * n);
    let mut buf = vec![0u8; 8 * BLOCK_VALUES.min(3 * n)];
    let mut done = 0usize; // values converted so far
    for (ch, &scale) in CHANNEL_SCALE.iter().enumerate() {
        let channel_end = (ch + 1) * n;
        while done < channel_end {
            let take = BLOCK_VALUES.min(channel_end - done);
            let bytes = &mut buf[..8 * take];
            if let Err(e) = file.read_exact(bytes) {
                if e.kind() == std::io::ErrorKind::UnexpectedEof {
                    // The file shrank between the size check and the read.
                    return Err(MerlError::Truncated {
                        path: path.to_path_buf(),
                        dims,
                        expected,
                        got: HEADER_BYTES + 8 * done as u64,
                    });
                }
                return Err(io_err(path)(e));
            }
            let mut all_in_range = true;
            values.extend(bytes.chunks_exact(8).map(|b| {
                let raw = f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]);
                if raw >= 0.0 {
                    let v = (raw * scale) as f32;
                    // Also catches NaN (never ≥ 0) below: a finite double whose physical value
                    // overflows f32 would become +∞ in the table.
                    all_in_range &= v.is_finite();
                    v
                } else {
                    all_in_range &= raw.is_finite();
                    INVALID_VALUE
                }
            }));
            if !all_in_range {
                let (i, value) = bytes
                    .chunks_exact(8)
                    .map(|b| f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]))
                    .enumerate()
                    .find(|(_, v)| {
                        !v.is_finite() || (*v >= 0.0 && !((v * scale) as f32).is_finite())
                    })
                    .unwrap_or((0, f64::NAN));
                let index = done + i;
                let (channel, cell) = (index / n, index % n);
                if value.is_finite() {
                    return Err(MerlError::ValueTooLarge {
                        path: path.to_path_buf(),
                        index,
                        channel,
                        cell,
                        value,
                    });
                }
                return Err(MerlError::NotFinite {
                    path: path.to_path_buf(),
                    index,
                    channel,
                    cell,
                    value,
                });
            }
            done += take;
        }
    }
    // A cell is invalid when any channel is.
    const CHUNK: usize = 1 << 14;
    let (r, gb) = values.split_at_mut(n);
    let (g, b) = gb.split_at_mut(n);
    r.par_chunks_mut(CHUNK)
        .zip(g.par_chunks_mut(CHUNK))
        .zip(b.par_chunks_mut(CHUNK))
        .for_each(|((r, g), b)| {
            for ((r, g), b) in r.iter_mut().zip(g.iter_mut()).zip(b.iter_mut()) {
                if *r < 0.0 || *g < 0.0 || *b < 0.0 {
                    *r = INVALID_VALUE;
                    *g = INVALID_VALUE;
                    *b = INVALID_VALUE;
                }
            }
        });
    Ok(BrdfTable::from_normalized_unchecked(grid, values))
}

/// Encode a table as the bytes of a MERL file (header + data).
pub fn encode_merl(table: &BrdfTable) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(expected_file_size(table.grid()) as usize);
    // Writing into a Vec cannot fail.
    let _ = encode_merl_into(table, &mut bytes);
    bytes
}

/// Values encoded per block by [`encode_merl_into`] (1 MiB of f64).
const ENCODE_BLOCK_VALUES: usize = 1 << 17;

/// Encode a table as a MERL file into a writer, block by block through one reused 1 MiB buffer
/// (no file-sized buffer: its fresh pages cost as much as the write itself). The bytes are those of
/// [`encode_merl`].
pub fn encode_merl_into(table: &BrdfTable, out: &mut impl Write) -> std::io::Result<()> {
    const CHUNK: usize = 1 << 13;
    let grid = table.grid();
    let n = grid.cell_count();
    let mut header = [0u8; HEADER_BYTES as usize];
    for (i, d) in [grid.theta_h_res, grid.theta_d_res, grid.phi_d_res]
        .iter()
        .enumerate()
    {
        header[4 * i..4 * i + 4].copy_from_slice(&(*d as i32).to_le_bytes());
    }
    out.write_all(&header)?;
    let mut buf = vec![0u8; 8 * ENCODE_BLOCK_VALUES.min(n)];
    for (ch, in_ch) in table.values().chunks(n).enumerate() {
        let scale = CHANNEL_SCALE[ch];
        for block in in_ch.chunks(ENCODE_BLOCK_VALUES) {
            let bytes = &mut buf[..8 * block.len()];
            bytes
                .par_chunks_mut(8 * CHUNK)
                .zip(block.par_chunks(CHUNK))
                .for_each(|(o, inp)| {
                    for (o, v) in o.chunks_exact_mut(8).zip(inp) {
                        let raw = if *v < 0.0 {
                            -1.0f64
                        } else {
                            f64::from(*v) / scale
                        };
                        o.copy_from_slice(&raw.to_le_bytes());
                    }
                });
            out.write_all(bytes)?;
        }
    }
    Ok(())
}

/// Write `bytes` to `path` atomically and durably: a temporary file in the same directory, synced
/// to disk (`fsync`), renamed over `path`, then the directory synced, so once this returns the new
/// contents survive a crash or power cut, and at no time is a partial file under `path`. A new
/// file gets mode 0644 (an existing one keeps its permissions).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), MerlError> {
    if path.is_dir() {
        return Err(MerlError::IsADirectory {
            path: path.to_path_buf(),
        });
    }
    persist_bytes(path, bytes).map_err(io_err(path))
}

/// The atomic, durable write behind [`write_atomic`], with a plain I/O error.
pub(crate) fn persist_bytes(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    persist_with(path, |f| f.write_all(bytes))
}

/// Atomic, durable write of whatever `write` puts into the temporary file (see [`write_atomic`]).
pub(crate) fn persist_with(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> std::io::Result<()> {
    if path.is_dir() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::IsADirectory,
            "is a directory",
        ));
    }
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut tmp = tempfile::Builder::new()
        .prefix(".softpca-")
        .suffix(".tmp")
        .tempfile_in(&dir)?;
    write(tmp.as_file_mut())?;
    let perms = match std::fs::metadata(path) {
        Ok(m) => m.permissions(),
        Err(_) => default_permissions(tmp.as_file())?,
    };
    tmp.as_file().set_permissions(perms)?;
    // Data and size on disk before the name points at them...
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    // ...and the rename itself on disk before we report success.
    sync_dir(&dir)
}

#[cfg(unix)]
fn sync_dir(dir: &Path) -> std::io::Result<()> {
    std::fs::File::open(dir)?.sync_all()
}

#[cfg(not(unix))]
fn sync_dir(_dir: &Path) -> std::io::Result<()> {
    // Directories cannot be opened for syncing here; NTFS journals the rename itself.
    Ok(())
}

#[cfg(unix)]
fn default_permissions(_f: &std::fs::File) -> std::io::Result<std::fs::Permissions> {
    use std::os::unix::fs::PermissionsExt;
    Ok(std::fs::Permissions::from_mode(0o644))
}

#[cfg(not(unix))]
fn default_permissions(f: &std::fs::File) -> std::io::Result<std::fs::Permissions> {
    Ok(f.metadata()?.permissions())
}

/// Write a table as a MERL `.binary` file, atomically and durably like [`write_atomic`] (invalid
/// cells stored as −1), encoding straight into the temporary file.
pub fn write_merl(path: impl AsRef<Path>, table: &BrdfTable) -> Result<(), MerlError> {
    let path = path.as_ref();
    if path.is_dir() {
        return Err(MerlError::IsADirectory {
            path: path.to_path_buf(),
        });
    }
    persist_with(path, |f| encode_merl_into(table, f)).map_err(io_err(path))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::merl::Cell;

    fn lcg(s: &mut u64) -> f32 {
        *s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*s >> 40) as f32 / (1u64 << 24) as f32
    }

    fn random_table(grid: Grid, seed: u64) -> BrdfTable {
        let mut s = seed;
        let mut t = BrdfTable::constant(grid, [0.0; 3], Some(0.0));
        for flat in 0..grid.cell_count() {
            if t.is_valid(flat) {
                let v = lcg(&mut s) * 10.0;
                t.set_cell(flat, Some([v, v * 0.5 + 1e-6, lcg(&mut s) * 1e-3]));
            }
        }
        t
    }

    fn write_raw(path: &Path, dims: [i32; 3], values: &[f64]) {
        let mut b = Vec::new();
        for d in dims {
            b.extend_from_slice(&d.to_le_bytes());
        }
        for v in values {
            b.extend_from_slice(&v.to_le_bytes());
        }
        std::fs::write(path, b).unwrap();
    }

    #[test]
    fn round_trip_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        for (i, g) in [Grid::COARSE, Grid::new(3, 5, 7).unwrap()]
            .iter()
            .enumerate()
        {
            let t = random_table(*g, 42 + i as u64);
            let p = dir.path().join(format!("t{i}.binary"));
            write_merl(&p, &t).unwrap();
            assert_eq!(
                std::fs::metadata(&p).unwrap().len(),
                12 + 24 * g.cell_count() as u64
            );
            let back = read_merl(&p).unwrap();
            assert_eq!(back.grid(), *g);
            assert_eq!(back.values(), t.values(), "bit-exact round trip");
            // And the bytes written again are identical.
            assert_eq!(encode_merl(&back), std::fs::read(&p).unwrap());
        }
    }

    #[test]
    fn layout_matches_the_format() {
        let g = Grid::new(2, 3, 4).unwrap();
        let mut t = BrdfTable::constant(g, [0.0; 3], None);
        let c = Cell {
            theta_h_idx: 1,
            theta_d_idx: 2,
            phi_d_idx: 3,
        };
        let flat = g.flat_index(c);
        assert_eq!(flat, 3 + 2 * 4 + 12);
        t.set_cell(flat, Some([1.0, 2.0, 3.0]));
        t.set_cell(0, None);
        let b = encode_merl(&t);
        assert_eq!(&b[0..12], &[2, 0, 0, 0, 3, 0, 0, 0, 4, 0, 0, 0]);
        let at = |i: usize| f64::from_le_bytes(b[12 + 8 * i..20 + 8 * i].try_into().unwrap());
        let n = 24;
        assert_eq!(at(flat), 1500.0);
        assert!((at(n + flat) - 2.0 * 1500.0 / 1.15).abs() < 1e-9);
        assert!((at(2 * n + flat) - 3.0 * 1500.0 / 1.66).abs() < 1e-9);
        for ch in 0..3 {
            assert_eq!(at(ch * n), -1.0, "invalid stored as -1");
        }
    }

    #[test]
    fn negative_in_one_channel_invalidates_the_cell() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("neg.binary");
        let mut v = vec![1.0f64; 3 * 8];
        v[8 + 5] = -0.5;
        write_raw(&p, [2, 2, 2], &v);
        let t = read_merl(&p).unwrap();
        assert_eq!(t.cell_rgb(5), None);
        assert_eq!(t.channel(2)[5], INVALID_VALUE);
        assert_eq!(t.valid_count(), 7);
    }

    #[test]
    fn bad_inputs_give_typed_errors() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let missing = d.join("missing.binary");
        assert!(matches!(read_merl(&missing), Err(MerlError::Io { .. })));
        assert!(matches!(read_merl(d), Err(MerlError::IsADirectory { .. })));
        let empty = d.join("empty.binary");
        std::fs::write(&empty, b"").unwrap();
        assert!(matches!(read_merl(&empty), Err(MerlError::Empty { .. })));
        let short = d.join("short.binary");
        std::fs::write(&short, [90u8, 0, 0]).unwrap();
        assert!(matches!(
            read_merl(&short),
            Err(MerlError::Truncated { .. })
        ));
        let trunc = d.join("trunc.binary");
        write_raw(&trunc, [90, 90, 180], &[0.0; 100]);
        match read_merl(&trunc) {
            Err(MerlError::Truncated { expected, got, .. }) => {
                assert_eq!(expected, 34_992_012);
                assert_eq!(got, 12 + 800);
            }
            other => panic!("{other:?}"),
        }
        let long = d.join("long.binary");
        write_raw(&long, [1, 1, 2], &[0.0; 7]);
        assert!(matches!(
            read_merl(&long),
            Err(MerlError::TrailingBytes { .. })
        ));
        let neg = d.join("negdims.binary");
        write_raw(&neg, [90, -90, 180], &[0.0; 3]);
        assert!(matches!(read_merl(&neg), Err(MerlError::BadDims { .. })));
        let zero = d.join("zerodims.binary");
        write_raw(&zero, [0, 90, 180], &[]);
        assert!(matches!(read_merl(&zero), Err(MerlError::BadDims { .. })));
        let huge = d.join("huge.binary");
        write_raw(&huge, [100_000, 100_000, 100_000], &[0.0; 3]);
        assert!(matches!(read_merl(&huge), Err(MerlError::TooLarge { .. })));
        let huge2 = d.join("huge2.binary");
        write_raw(&huge2, [i32::MAX, i32::MAX, i32::MAX], &[]);
        assert!(matches!(read_merl(&huge2), Err(MerlError::TooLarge { .. })));
        let nan = d.join("nan.binary");
        let mut v = vec![1.0f64; 24];
        v[17] = f64::NAN;
        v[20] = f64::INFINITY;
        write_raw(&nan, [2, 2, 2], &v);
        match read_merl(&nan) {
            Err(MerlError::NotFinite {
                index,
                channel,
                cell,
                ..
            }) => assert_eq!((index, channel, cell), (17, 2, 1)),
            other => panic!("{other:?}"),
        }
        // Every message names the file.
        for p in [&missing, &empty, &trunc, &huge, &nan] {
            let msg = read_merl(p).unwrap_err().to_string();
            assert!(msg.contains(&*p.to_string_lossy()), "{msg}");
        }
    }

    #[test]
    fn bytes_and_reader_entries_match_the_file_reader() {
        let dir = tempfile::tempdir().unwrap();
        let t = random_table(Grid::new(3, 5, 7).unwrap(), 9);
        let p = dir.path().join("t.binary");
        write_merl(&p, &t).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!(bytes, encode_merl(&t), "streamed write = encode_merl");
        let mut streamed = Vec::new();
        encode_merl_into(&t, &mut streamed).unwrap();
        assert_eq!(streamed, bytes);
        let name = Path::new("mem.binary");
        assert_eq!(read_merl_from_bytes(&bytes, name).unwrap(), t);
        // Bad input in memory gives the same typed errors as on disk.
        assert!(matches!(
            read_merl_from_bytes(&[], name),
            Err(MerlError::Empty { .. })
        ));
        assert!(matches!(
            read_merl_from_bytes(&bytes[..bytes.len() - 1], name),
            Err(MerlError::Truncated { .. })
        ));
        // A reader that yields less than the size it announced.
        let mut short = &bytes[..40];
        assert!(matches!(
            read_merl_from_reader(&mut short, bytes.len() as u64, name),
            Err(MerlError::Truncated { .. })
        ));
        let mut short = &bytes[..5];
        assert!(matches!(
            read_merl_from_reader(&mut short, bytes.len() as u64, name),
            Err(MerlError::Truncated { .. })
        ));
    }

    #[test]
    fn finite_values_too_large_for_f32_are_refused() {
        // 1e300 is a finite double, but 1e300/1500 does not fit an f32: it must not become +inf.
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("big.binary");
        let mut v = vec![1.0f64; 24];
        v[9] = 1e300;
        write_raw(&p, [2, 2, 2], &v);
        match read_merl(&p) {
            Err(MerlError::ValueTooLarge {
                index,
                channel,
                cell,
                ..
            }) => assert_eq!((index, channel, cell), (9, 1, 1)),
            other => panic!("{other:?}"),
        }
        // The largest value that fits is accepted (f32::MAX 1/sr in red = f32::MAX·1500 stored).
        v[9] = 1.0;
        v[0] = f64::from(f32::MAX) * 1500.0 * (1.0 - 1e-9);
        write_raw(&p, [2, 2, 2], &v);
        let t = read_merl(&p).unwrap();
        assert!(t.values()[0].is_finite() && t.values()[0] > 3.0e38);
        // Negative huge values are just invalid cells, negative infinity is not finite.
        v[0] = -1e300;
        write_raw(&p, [2, 2, 2], &v);
        assert_eq!(read_merl(&p).unwrap().cell_rgb(0), None);
        v[0] = f64::NEG_INFINITY;
        write_raw(&p, [2, 2, 2], &v);
        assert!(matches!(read_merl(&p), Err(MerlError::NotFinite { .. })));
    }

    #[test]
    fn write_is_atomic_and_refuses_directories() {
        let dir = tempfile::tempdir().unwrap();
        let t = BrdfTable::constant(Grid::new(2, 2, 2).unwrap(), [0.5; 3], None);
        assert!(matches!(
            write_merl(dir.path(), &t),
            Err(MerlError::IsADirectory { .. })
        ));
        let p = dir.path().join("x.binary");
        write_merl(&p, &t).unwrap();
        write_merl(&p, &t).unwrap();
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "no temp files left: {names:?}");
        let missing_dir = dir.path().join("no/such/dir/x.binary");
        assert!(matches!(
            write_merl(&missing_dir, &t),
            Err(MerlError::Io { .. })
        ));
    }
}
