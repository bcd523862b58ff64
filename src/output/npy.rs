//! `.npy` output (NumPy format version 1.0): the total as a float64 array of shape (H, W, T),
//! and the float64 and string arrays that `.npz` output is made of.
//!
//! Written by hand: the header is one fixed dictionary, and the crates that write `.npy` bring
//! a Python-literal parser along for reading, which we do not need.

use crate::tprf::Tprf;
use std::io::{self, Write};

pub fn write_npy<W: Write>(tprf: &Tprf, out: W) -> io::Result<()> {
    let (h, w, t) = (tprf.pixels.height, tprf.pixels.width, tprf.axis.count);
    // Pixels are stored row-major with row 0 at the top, bins innermost: already (H, W, T) order.
    write_f64_array(out, &[h, w, t], &[&tprf.total])
}

/// One `.npy` array of little-endian float64 in C order, of `shape`, its values given as
/// consecutive parts (the layers of an (L, H, W, T) array, say).
pub(super) fn write_f64_array<W: Write>(
    out: W,
    shape: &[usize],
    parts: &[&[f64]],
) -> io::Result<()> {
    debug_assert_eq!(
        shape.iter().product::<usize>(),
        parts.iter().map(|p| p.len()).sum::<usize>()
    );
    write_f64_values(out, shape, parts.iter().flat_map(|p| p.iter().copied()))
}

/// One `.npy` array of little-endian float64 in C order, of `shape`, from `values` (as many as
/// the shape holds), written through a small buffer: a large array is never copied whole.
pub(super) fn write_f64_values<W: Write>(
    mut out: W,
    shape: &[usize],
    values: impl Iterator<Item = f64>,
) -> io::Result<()> {
    write_header(&mut out, "<f8", shape)?;
    const CHUNK: usize = 8192;
    let mut buf = Vec::with_capacity(CHUNK * 8);
    let mut written = 0usize;
    for v in values {
        written += 1;
        buf.extend_from_slice(&v.to_le_bytes());
        if buf.len() == CHUNK * 8 {
            out.write_all(&buf)?;
            buf.clear();
        }
    }
    out.write_all(&buf)?;
    if written != shape.iter().product::<usize>() {
        // The header promised another count: a reader would misread everything after it.
        return Err(io::Error::other(format!(
            "{written} values written for an array of shape {shape:?}"
        )));
    }
    out.flush()
}

/// One `.npy` array of fixed-width unicode strings (`<U`, UTF-32 little-endian, as numpy stores
/// `str` arrays, which `numpy.load` reads without pickles), of `shape` (`&[]` for a 0-d array).
pub(super) fn write_str_array<W: Write>(
    mut out: W,
    shape: &[usize],
    values: &[&str],
) -> io::Result<()> {
    let width = values
        .iter()
        .map(|v| v.chars().count())
        .max()
        .unwrap_or(0)
        .max(1);
    write_header(&mut out, &format!("<U{width}"), shape)?;
    let mut buf = Vec::with_capacity(values.len() * width * 4);
    for v in values {
        let mut n = 0;
        for c in v.chars() {
            buf.extend_from_slice(&u32::from(c).to_le_bytes());
            n += 1;
        }
        buf.resize(buf.len() + (width - n) * 4, 0);
    }
    out.write_all(&buf)?;
    out.flush()
}

/// Magic, version 1.0, header length and the header dictionary, padded with spaces and ended by
/// a newline so the data start on a 64-byte boundary.
fn write_header<W: Write>(out: &mut W, descr: &str, shape: &[usize]) -> io::Result<()> {
    let dims = match shape {
        [] => String::new(),
        [n] => format!("{n},"),
        _ => shape
            .iter()
            .map(usize::to_string)
            .collect::<Vec<_>>()
            .join(", "),
    };
    let dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': ({dims}), }}");
    // Magic (6) + version (2) + header length (2) + header + newline.
    let unpadded = 10 + dict.len() + 1;
    let padding = (64 - unpadded % 64) % 64;
    let header_len = dict.len() + padding + 1;
    let header_len_u16 = u16::try_from(header_len)
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "npy header too long"))?;
    out.write_all(b"\x93NUMPY\x01\x00")?;
    out.write_all(&header_len_u16.to_le_bytes())?;
    out.write_all(dict.as_bytes())?;
    out.write_all(&vec![b' '; padding])?;
    out.write_all(b"\n")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tprf::{PixelLayout, Quantity, TimeAxis};

    #[test]
    fn header_is_aligned_and_data_follows() {
        let axis = TimeAxis::from_path_m(0.0, 1.0, 3);
        let mut tprf = Tprf::zeros(
            axis,
            PixelLayout {
                width: 2,
                height: 1,
                kind: "pixel",
            },
            Quantity::Radiance,
            1,
        );
        tprf.total[4] = 2.5;
        let mut bytes = Vec::new();
        write_npy(&tprf, &mut bytes).unwrap();
        assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
        let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + header_len) % 64, 0);
        let header = std::str::from_utf8(&bytes[10..10 + header_len]).unwrap();
        assert!(header.contains("'shape': (1, 2, 3)") && header.ends_with('\n'));
        let data = &bytes[10 + header_len..];
        assert_eq!(data.len(), 6 * 8);
        assert_eq!(f64::from_le_bytes(data[32..40].try_into().unwrap()), 2.5);
    }
}
