//! `.npy` output (NumPy format version 1.0): the total as a float64 array of shape (H, W, T).
//!
//! Written by hand: the header is one fixed dictionary, and the crates that write `.npy` bring
//! a Python-literal parser along for reading, which we do not need.

use crate::tprf::Tprf;
use std::io::{self, Write};

pub fn write_npy<W: Write>(tprf: &Tprf, mut out: W) -> io::Result<()> {
    let (h, w, t) = (tprf.pixels.height, tprf.pixels.width, tprf.axis.count);
    let dict = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': ({h}, {w}, {t}), }}");
    // Magic (6) + version (2) + header length (2) + header, padded with spaces and ended by a
    // newline so the data starts on a 64-byte boundary.
    let unpadded = 10 + dict.len() + 1;
    let padding = (64 - unpadded % 64) % 64;
    let header_len = dict.len() + padding + 1;
    let header_len_u16 = u16::try_from(header_len)
        .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "npy header too long"))?;
    out.write_all(b"\x93NUMPY\x01\x00")?;
    out.write_all(&header_len_u16.to_le_bytes())?;
    out.write_all(dict.as_bytes())?;
    out.write_all(&vec![b' '; padding])?;
    out.write_all(b"\n")?;
    // Pixels are stored row-major with row 0 at the top, bins innermost: already (H, W, T) order.
    let mut buf = Vec::with_capacity(tprf.total.len() * 8);
    for v in &tprf.total {
        buf.extend_from_slice(&v.to_le_bytes());
    }
    out.write_all(&buf)?;
    out.flush()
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
