//! `.npz` output: the result with its axes, as a zip of `.npy` arrays that `numpy.load` opens
//! (`np.load("x.npz")["total"]`), so a plot needs no knowledge of tprf's other formats.
//!
//! | array | shape | what |
//! | --- | --- | --- |
//! | `total` | (H, W, T) float64 | the value of every pixel and bin (row 0 at the top) |
//! | `total_std_error` | (H, W, T) float64 | its standard error |
//! | `layers` | (L, H, W, T) float64 | each bounce layer: `layers[k]` has `total`'s shape |
//! | `layer_names` | (L,) str | `bounce_0` .. `bounce_K`, `beyond_K` |
//! | `time_edges_s` | (T + 1,) float64 | bin `i` is `[time_edges_s[i], time_edges_s[i + 1])`, seconds |
//! | `units` | () str | the values' unit, e.g. `J m^-2` |
//! | `quantity` | () str | what the values are, e.g. `radiant exposure (flat, cosine-weighted)` |
//!
//! Entries are stored uncompressed, as `numpy.savez` writes them.

use super::layer_names;
use super::npy::{write_f64_array, write_f64_values, write_str_array};
use crate::tprf::Tprf;
use std::io::{self, Seek, Write};
use zip::write::SimpleFileOptions;

pub fn write_npz<W: Write + Seek>(tprf: &Tprf, out: W) -> io::Result<()> {
    let (h, w, t) = (tprf.pixels.height, tprf.pixels.width, tprf.axis.count);
    let layers = tprf.layers.len();
    let mut zip = zip::ZipWriter::new(out);
    let entry = |bytes: usize| {
        SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Stored)
            // Zip64 fields only where an entry may pass 4 GiB (a large (L, H, W, T) array).
            .large_file(bytes >= (u32::MAX as usize) / 2)
    };
    let image_bytes = h * w * t * 8;

    zip.start_file("total.npy", entry(image_bytes))
        .map_err(io::Error::other)?;
    write_f64_array(&mut zip, &[h, w, t], &[&tprf.total])?;

    zip.start_file("total_std_error.npy", entry(image_bytes))
        .map_err(io::Error::other)?;
    let std_error = tprf.total_error.iter().map(|&e| f64::from(e));
    write_f64_values(&mut zip, &[h, w, t], std_error)?;

    let parts: Vec<&[f64]> = tprf.layers.iter().map(Vec::as_slice).collect();
    zip.start_file("layers.npy", entry(layers * image_bytes))
        .map_err(io::Error::other)?;
    write_f64_array(&mut zip, &[layers, h, w, t], &parts)?;

    let names = layer_names(tprf.max_bounce);
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    zip.start_file("layer_names.npy", entry(0))
        .map_err(io::Error::other)?;
    write_str_array(&mut zip, &[names.len()], &names)?;

    let mut edges: Vec<f64> = (0..t).map(|b| tprf.axis.bin_edges_s(b).0).collect();
    if t > 0 {
        edges.push(tprf.axis.bin_edges_s(t - 1).1);
    }
    zip.start_file("time_edges_s.npy", entry(0))
        .map_err(io::Error::other)?;
    write_f64_array(&mut zip, &[edges.len()], &[&edges])?;

    zip.start_file("units.npy", entry(0))
        .map_err(io::Error::other)?;
    write_str_array(&mut zip, &[], &[tprf.quantity.unit()])?;
    zip.start_file("quantity.npy", entry(0))
        .map_err(io::Error::other)?;
    write_str_array(&mut zip, &[], &[tprf.quantity.name()])?;

    let mut out = zip.finish().map_err(io::Error::other)?;
    out.flush()
}
