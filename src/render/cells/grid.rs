//! The time grid every histogram of a cells render lives on: the eye's bins extended back to the
//! earliest emission (light can bounce for a while before the window opens), and the fold of the
//! eye's layers from that grid onto the eye's own bins.

use crate::scene::Scene;
use crate::tprf::Tprf;

/// Bins of width `w` from `origin_m` (metres of path), the last `len - lead` of which are the
/// eye's bins; `window_end_m` is where the eye's window ends, on the same scale as `origin_m`.
#[derive(Clone, Copy)]
pub(super) struct Grid {
    pub origin_m: f64,
    pub w: f64,
    /// Bins before the window opens.
    pub lead: usize,
    pub len: usize,
    pub window_end_m: f64,
}

impl Grid {
    /// The grid of `scene`'s eye, aligned with its bins. (Only impulses reach this solver, so the
    /// earliest emission is the smallest delay.)
    pub fn of(scene: &Scene) -> Grid {
        let axis = scene.eye.axis;
        let w = axis.width_m;
        let earliest_m = scene.earliest_emission_m().min(0.0);
        let lead = (((axis.start_m - earliest_m) / w).ceil().max(0.0)) as usize;
        Grid {
            origin_m: axis.start_m - lead as f64 * w,
            w,
            lead,
            len: lead + axis.count,
            window_end_m: axis.end_m(),
        }
    }

    /// The grid as `eye_direct` takes it: origin, bin width, length.
    pub fn triple(&self) -> (f64, f64, usize) {
        (self.origin_m, self.w, self.len)
    }

    /// Copy the eye's layers (per layer, per pixel, `len` bins each) into `tprf`'s bins, which are
    /// the grid's last `len - lead`, and sum its total.
    pub fn fold(&self, eye_layers: &[Vec<f64>], tprf: &mut Tprf) {
        let count = self.len - self.lead;
        let pixels = tprf.pixels.count();
        for (layer, grid) in eye_layers.iter().enumerate() {
            for p in 0..pixels {
                let src = &grid[p * self.len + self.lead..(p + 1) * self.len];
                tprf.layers[layer][p * count..(p + 1) * count].copy_from_slice(src);
            }
        }
        for i in 0..tprf.total.len() {
            tprf.total[i] = tprf.layers.iter().map(|l| l[i]).sum();
        }
    }

    /// What the eye's layers hold inside the window, the lead bins left out (`fold` drops them):
    /// the total the tolerance is a fraction of. Summed layer by layer, pixel by pixel.
    pub fn window_sum(&self, eye_layers: &[Vec<f64>]) -> f64 {
        eye_layers
            .iter()
            .flat_map(|layer| layer.chunks(self.len))
            .flat_map(|pixel| &pixel[self.lead..])
            .sum()
    }
}

/// Bins of `h` that hold anything: transfers and gathers skip the empty head and tail.
pub(super) fn active_range(h: &[f64]) -> std::ops::Range<usize> {
    let first = h.iter().position(|&x| x != 0.0).unwrap_or(h.len());
    let last = h.iter().rposition(|&x| x != 0.0).map_or(first, |i| i + 1);
    first..last
}
