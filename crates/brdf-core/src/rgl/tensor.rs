//! The `tensor_file` container of the RGL format (Mitsuba 3's `TensorFile`, pbrt-v4's `Tensor`).
//!
//! Little-endian: the 12 bytes `tensor_file\0`, version bytes `1, 0`, a `u32` field count, then per
//! field a `u16` name length, the name, a `u16` rank, a `u8` dtype, a `u64` byte offset of the
//! data from the start of the file, and `rank` × `u64` extents; the data follows (contiguous,
//! last extent fastest). Dtype codes: 1 `u8`, 2 `i8`, 3 `u16`, 4 `i16`, 5 `u32`, 6 `i32`,
//! 7 `u64`, 8 `i64`, 9 `f16`, 10 `f32`, 11 `f64`. The writer aligns every field's data to 8 bytes
//! (readers memory-map the file and read the floats in place).

use super::RglFormatError;

/// The 12-byte magic at the start of a tensor file.
pub const MAGIC: &[u8; 12] = b"tensor_file\0";
/// Largest rank accepted for a field.
const MAX_RANK: usize = 8;
/// Dtype code of `u8`.
pub(crate) const DTYPE_U8: u8 = 1;
/// Dtype code of `f32`.
pub(crate) const DTYPE_F32: u8 = 10;

/// Bytes per element of a dtype code, `None` for an unknown code.
fn dtype_size(code: u8) -> Option<usize> {
    match code {
        1 | 2 => Some(1),
        3 | 4 | 9 => Some(2),
        5 | 6 | 10 => Some(4),
        7 | 8 | 11 => Some(8),
        _ => None,
    }
}

/// One field of a tensor file, borrowing its data from the file's bytes.
#[derive(Clone, Debug)]
pub(crate) struct FieldRef<'a> {
    pub name: String,
    pub dtype: u8,
    pub shape: Vec<u64>,
    pub data: &'a [u8],
}

/// A field to write.
pub(crate) struct FieldOut<'a> {
    pub name: &'a str,
    pub dtype: u8,
    pub shape: Vec<u64>,
    pub data: Vec<u8>,
}

impl<'a> FieldOut<'a> {
    /// An `f32` field.
    pub fn f32(name: &'a str, shape: Vec<u64>, values: &[f32]) -> FieldOut<'a> {
        debug_assert_eq!(shape.iter().product::<u64>() as usize, values.len());
        FieldOut {
            name,
            dtype: DTYPE_F32,
            shape,
            data: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
        }
    }

    /// A `u8` field.
    pub fn u8(name: &'a str, values: Vec<u8>) -> FieldOut<'a> {
        FieldOut {
            name,
            dtype: DTYPE_U8,
            shape: vec![values.len() as u64],
            data: values,
        }
    }
}

/// Little-endian cursor over the header, failing with [`RglFormatError::TruncatedHeader`].
struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], RglFormatError> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or(RglFormatError::TruncatedHeader { at: self.pos })?;
        let s = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, RglFormatError> {
        Ok(self.take(1)?[0])
    }
    fn u16(&mut self) -> Result<u16, RglFormatError> {
        let b = self.take(2)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }
    fn u32(&mut self) -> Result<u32, RglFormatError> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn u64(&mut self) -> Result<u64, RglFormatError> {
        let b = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }
}

/// Parse the field table of a tensor file. Every field's data must lie inside `bytes`; nothing
/// is allocated from a size read in the file beyond what the file holds.
pub(crate) fn parse(bytes: &[u8]) -> Result<Vec<FieldRef<'_>>, RglFormatError> {
    if bytes.len() < 18 {
        return Err(RglFormatError::TooSmall { len: bytes.len() });
    }
    if &bytes[..12] != MAGIC {
        return Err(RglFormatError::BadMagic);
    }
    if bytes[12] != 1 || bytes[13] != 0 {
        return Err(RglFormatError::Version {
            major: bytes[12],
            minor: bytes[13],
        });
    }
    let mut c = Cursor { bytes, pos: 14 };
    let count = c.u32()? as usize;
    // Each field header takes at least 13 bytes: a count beyond that is a lie.
    if count > bytes.len() / 13 {
        return Err(RglFormatError::TruncatedHeader { at: 14 });
    }
    let mut fields: Vec<FieldRef<'_>> = Vec::with_capacity(count);
    for _ in 0..count {
        let name_len = c.u16()? as usize;
        let name = String::from_utf8_lossy(c.take(name_len)?).into_owned();
        let rank = c.u16()? as usize;
        let dtype = c.u8()?;
        let offset = c.u64()?;
        if rank > MAX_RANK {
            return Err(RglFormatError::RankTooLarge { field: name, rank });
        }
        let mut shape = Vec::with_capacity(rank);
        for _ in 0..rank {
            shape.push(c.u64()?);
        }
        let elem = dtype_size(dtype).ok_or_else(|| RglFormatError::UnknownDtype {
            field: name.clone(),
            code: dtype,
        })?;
        let len = shape
            .iter()
            .try_fold(elem as u64, |acc, &d| acc.checked_mul(d))
            .ok_or_else(|| RglFormatError::DataOutOfBounds {
                field: name.clone(),
                offset,
                len: u64::MAX,
                file_len: bytes.len() as u64,
            })?;
        let end = offset.checked_add(len).filter(|&e| e <= bytes.len() as u64);
        let Some(end) = end else {
            return Err(RglFormatError::DataOutOfBounds {
                field: name,
                offset,
                len,
                file_len: bytes.len() as u64,
            });
        };
        if fields.iter().any(|f| f.name == name) {
            return Err(RglFormatError::DuplicateField { field: name });
        }
        fields.push(FieldRef {
            data: &bytes[offset as usize..end as usize],
            name,
            dtype,
            shape,
        });
    }
    Ok(fields)
}

/// Encode fields as a tensor file (data aligned to 8 bytes, in the order given).
pub(crate) fn encode(fields: &[FieldOut<'_>]) -> Vec<u8> {
    let header_len: usize = 18
        + fields
            .iter()
            .map(|f| 2 + f.name.len() + 2 + 1 + 8 + 8 * f.shape.len())
            .sum::<usize>();
    let align = |x: usize| x.div_ceil(8) * 8;
    let mut offsets = Vec::with_capacity(fields.len());
    let mut pos = align(header_len);
    for f in fields {
        offsets.push(pos);
        pos = align(pos + f.data.len());
    }
    let mut out = Vec::with_capacity(pos);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    out.extend_from_slice(&(fields.len() as u32).to_le_bytes());
    for (f, &off) in fields.iter().zip(&offsets) {
        out.extend_from_slice(&(f.name.len() as u16).to_le_bytes());
        out.extend_from_slice(f.name.as_bytes());
        out.extend_from_slice(&(f.shape.len() as u16).to_le_bytes());
        out.push(f.dtype);
        out.extend_from_slice(&(off as u64).to_le_bytes());
        for &d in &f.shape {
            out.extend_from_slice(&d.to_le_bytes());
        }
    }
    for (f, &off) in fields.iter().zip(&offsets) {
        out.resize(off, 0);
        out.extend_from_slice(&f.data);
    }
    out.resize(pos, 0);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encode_then_parse_round_trips() {
        let fields = [
            FieldOut::f32("a", vec![2, 3], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]),
            FieldOut::u8("jacobian", vec![1]),
        ];
        let bytes = encode(&fields);
        let back = parse(&bytes).expect("parse");
        assert_eq!(back.len(), 2);
        assert_eq!(back[0].name, "a");
        assert_eq!(back[0].shape, vec![2, 3]);
        assert_eq!(back[0].dtype, DTYPE_F32);
        assert_eq!(&back[0].data[4..8], &2.0f32.to_le_bytes());
        assert_eq!(back[1].data, &[1]);
        let header_end = 18 + (2 + 1 + 2 + 1 + 8 + 16) + (2 + 8 + 2 + 1 + 8 + 8);
        assert!(bytes.len() > header_end + 24);
    }

    #[test]
    fn refuses_bad_headers() {
        let good = encode(&[FieldOut::f32("x", vec![2], &[1.0, 2.0])]);
        assert!(matches!(
            parse(&good[..10]),
            Err(RglFormatError::TooSmall { .. })
        ));
        let mut b = good.clone();
        b[0] = b'T';
        assert!(matches!(parse(&b), Err(RglFormatError::BadMagic)));
        let mut b = good.clone();
        b[12] = 2;
        assert!(matches!(parse(&b), Err(RglFormatError::Version { .. })));
        // Offset beyond the end of the file.
        let mut b = good.clone();
        let off_at = 18 + 2 + 1 + 2 + 1;
        b[off_at..off_at + 8].copy_from_slice(&u64::MAX.to_le_bytes());
        assert!(matches!(
            parse(&b),
            Err(RglFormatError::DataOutOfBounds { .. })
        ));
        // Unknown dtype.
        let mut b = good.clone();
        b[18 + 2 + 1 + 2] = 42;
        assert!(matches!(
            parse(&b),
            Err(RglFormatError::UnknownDtype { code: 42, .. })
        ));
        // Field count larger than the file could hold.
        let mut b = good;
        b[14..18].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(
            parse(&b),
            Err(RglFormatError::TruncatedHeader { .. })
        ));
    }
}
