//! CSV output: one row per (pixel, bin) with the total, each bounce layer and the standard error.

use super::layer_names;
use crate::tprf::Tprf;
use std::io::Write;

/// Columns: `[pixel|zone,]t_start_s,t_end_s,total,bounce_0,...,bounce_K,beyond_K,total_std_error`.
/// The pixel column appears only for eyes with more than one pixel or zone.
pub fn write_csv<W: Write>(tprf: &Tprf, out: W) -> Result<(), ::csv::Error> {
    let mut w = ::csv::Writer::from_writer(out);
    let multi = tprf.pixels.count() > 1;
    let mut header: Vec<String> = Vec::new();
    if multi {
        header.push(tprf.pixels.kind.to_string());
    }
    header.extend(["t_start_s", "t_end_s", "total"].map(String::from));
    header.extend(layer_names(tprf.max_bounce));
    header.push("total_std_error".to_string());
    w.write_record(&header)?;
    let bins = tprf.axis.count;
    let mut row: Vec<String> = Vec::with_capacity(header.len());
    for pixel in 0..tprf.pixels.count() {
        for b in 0..bins {
            row.clear();
            if multi {
                row.push(pixel.to_string());
            }
            let (t0, t1) = tprf.axis.bin_edges_s(b);
            let k = pixel * bins + b;
            // `{:e}` prints the shortest text that reads back to the same f64.
            row.push(format!("{t0:e}"));
            row.push(format!("{t1:e}"));
            row.push(format!("{:e}", tprf.total[k]));
            for layer in &tprf.layers {
                row.push(format!("{:e}", layer[k]));
            }
            row.push(format!("{:e}", tprf.total_std_error(k)));
            w.write_record(&row)?;
        }
    }
    w.flush()?;
    Ok(())
}
