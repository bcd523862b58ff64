//! The transfer I = P R between patch sides: for every receiving side the senders it sees, with
//! form factor and delay kernel (`Link`), scaled so each sender passes on the share of its flux
//! that other patches can receive, and the transfer itself over the bins that can still reach
//! the eye inside the window.

use super::form_factor::{self, point_to_polygon};
use super::kernel::DelayKernel;
use super::leaves;
use super::patches::Side;
use super::regions::RegionWalk;
use super::visible;
use crate::render::RenderStats;
use crate::scene::Scene;
use rayon::prelude::*;

/// Two sides whose radii add up to more than this fraction of their centres' distance are
/// dated by their energy-weighted distance (see `energy_weighted_distance`).
const NEAR_PAIR_RATIO: f64 = 0.25;

/// One sender seen by a receiver: form factor and delay kernel.
pub(super) struct Link {
    pub sender: u32,
    pub form_factor: f64,
    /// The exact form factor from the sender's centre to this receiver: over all of a sender's
    /// links these tile what its centre sees, so their sum is the share of its flux that can
    /// land anywhere (1 in a closed room).
    pub sender_view: f64,
    /// Centre-to-centre distance, metres.
    pub delay_m: f64,
    pub kernel: DelayKernel,
}

/// The links between the patch sides, each sender's scaled to what its centre sees, and the
/// contraction factor of the transfer they make with the scattering (the largest albedo times the
/// largest share of a sender's flux passed on): below 1, every bounce carries at most that
/// fraction of the flux of the one before.
pub(super) fn patch_links(
    scene: &Scene,
    sides: &[Side],
    grid_len: usize,
    w: f64,
    stats: &mut RenderStats,
) -> (Vec<Vec<Link>>, f64) {
    let mut links = build_links(
        scene,
        sides,
        sides,
        |j, i| i / 2 == j / 2,
        grid_len,
        w,
        stats,
    );
    let rho_max = sides.iter().map(|s| s.albedo).fold(0.0, f64::max);
    // The reciprocal form factors of the links do not add up to the share of a sender's
    // hemisphere that other patches fill (in a closed box about 0.5% short per bounce, which
    // compounds over a stiff Neumann series), while the factors seen from the sender's centre do
    // by construction: scale each sender's links to that share, and never above 1 (no patch
    // passes on more than it emits), which also makes the transfer contract.
    let (outflow, view) = outflow_and_view(sides, &links, sides.len());
    let scale: Vec<f64> = outflow
        .iter()
        .zip(&view)
        .zip(sides)
        .map(|((o, v), s)| {
            let current = o / s.area;
            if current > 0.0 {
                v.min(1.0) / current
            } else {
                1.0
            }
        })
        .collect();
    links.par_iter_mut().for_each(|list| {
        list.iter_mut()
            .for_each(|l| l.form_factor *= scale[l.sender as usize])
    });
    let (outflow, _) = outflow_and_view(sides, &links, sides.len());
    let spread_max = outflow
        .iter()
        .zip(sides)
        .map(|(o, s)| o / s.area)
        .fold(0.0, f64::max);
    (links, rho_max * spread_max)
}

/// Per sender (of `senders` in all), the flux its `links` deliver to all `receivers` per unit
/// radiosity, and the sum of its links' `sender_view`. Summed in receiver order, one thread.
fn outflow_and_view(
    receivers: &[Side],
    links: &[Vec<Link>],
    senders: usize,
) -> (Vec<f64>, Vec<f64>) {
    let mut outflow = vec![0.0; senders];
    let mut view = vec![0.0; senders];
    for (j, list) in links.iter().enumerate() {
        for l in list {
            outflow[l.sender as usize] += receivers[j].area * l.form_factor;
            view[l.sender as usize] += l.sender_view;
        }
    }
    (outflow, view)
}

/// Links from every sender side to every quarter receiver, each sender's scaled to carry the same
/// flux as its (already scaled) patch links.
pub(super) fn quarter_links_scaled(
    scene: &Scene,
    quarters: &[Side],
    sides: &[Side],
    links: &[Vec<Link>],
    grid_len: usize,
    w: f64,
    stats: &mut RenderStats,
) -> Vec<Vec<Link>> {
    let mut quarter_links = build_links(
        scene,
        quarters,
        sides,
        |q, i| i / 2 == (q / 4) / 2,
        grid_len,
        w,
        stats,
    );
    let (patch_flux, _) = outflow_and_view(sides, links, sides.len());
    let (quarter_flux, _) = outflow_and_view(quarters, &quarter_links, sides.len());
    quarter_links.par_iter_mut().for_each(|list| {
        for l in list.iter_mut() {
            let i = l.sender as usize;
            if quarter_flux[i] > 0.0 {
                l.form_factor *= patch_flux[i] / quarter_flux[i];
            }
        }
    });
    quarter_links
}

/// The time grid as transfers see it: where the window ends (metres of path from the grid's
/// origin), the bin width and the bin count.
pub(super) struct Window {
    pub end_m: f64,
    pub w: f64,
    pub grid_len: usize,
}

impl Window {
    /// I = P R through `links` (per receiver) into `out` (per receiver, overwritten), over the
    /// bins of each sender that hold radiosity (`radiosity.1`) and whose light can still reach
    /// the eye inside the window after the transfer, given each receiver's shortest way to it.
    pub fn transfer(
        &self,
        links: &[Vec<Link>],
        radiosity: (&[f64], &[std::ops::Range<usize>]),
        shortest_to_eye: impl Fn(usize) -> f64 + Sync,
        out: &mut [f64],
    ) {
        let (grid_len, w) = (self.grid_len, self.w);
        out.par_chunks_mut(grid_len).enumerate().for_each(|(j, e)| {
            e.fill(0.0);
            let reach_m = self.end_m - shortest_to_eye(j);
            for link in &links[j] {
                let i = link.sender as usize;
                let source = &radiosity.0[i * grid_len..(i + 1) * grid_len];
                let useful = (((reach_m - link.delay_m) / w).ceil() + 2.0)
                    .clamp(0.0, grid_len as f64) as usize;
                let range = radiosity.1[i].start..radiosity.1[i].end.min(useful);
                link.kernel.apply(source, range, link.form_factor, e);
            }
        });
    }
}

/// The distance between two sides averaged with the weights light passes between them (the
/// point-to-point kernel cos cos / r^2 over pairs of their quarters' centres), or `None` where no
/// pair faces each other. The centres' distance dates the transfer late: between patches that
/// meet at a corner the kernel is largest, and the paths shortest, along the shared edge.
fn energy_weighted_distance(a: &Side, b: &Side) -> Option<f64> {
    let qb = leaves::Leaf::of_side(b).quarter_centres();
    let (weight, weighted) = leaves::Leaf::of_side(a)
        .quarter_centres()
        .iter()
        .map(|&x| form_factor::weighted_distance_sums(x, a.normal, &qb, b.normal))
        .fold((0.0, 0.0), |(w, d), (wx, dx)| (w + wx, d + dx));
    (weight > 0.0).then(|| weighted / weight)
}

/// For every receiving side, the sides it sees with their form factors and delay kernels.
/// `same_patch(j, i)`: whether receiver j and sender i are (parts of) one patch, which cannot
/// send to itself.
fn build_links(
    scene: &Scene,
    receivers: &[Side],
    senders: &[Side],
    same_patch: impl Fn(usize, usize) -> bool + Sync,
    grid_len: usize,
    w: f64,
    stats: &mut RenderStats,
) -> Vec<Vec<Link>> {
    let rays = std::sync::atomic::AtomicU64::new(0);
    let walk = RegionWalk::new(scene);
    let links: Vec<Vec<Link>> = (0..receivers.len())
        .into_par_iter()
        .map(|j| {
            let rj = &receivers[j];
            let mut list = Vec::new();
            if rj.albedo <= 0.0 {
                return list;
            }
            for (i, si) in senders.iter().enumerate() {
                // Senders with radiosity to give, other patches only, facing each other.
                if si.albedo <= 0.0 || same_patch(j, i) {
                    continue;
                }
                let d = si.center - rj.center;
                if si.normal.dot(-d) <= 0.0 || rj.normal.dot(d) <= 0.0 {
                    continue;
                }
                // Reciprocal by construction: average the flux estimate made at j's centre with
                // the one made at i's centre (A_j F(j <- i) = A_i F(i <- j) for exact factors);
                // this halves the excess of centre-point factors between touching patches.
                let at_j = point_to_polygon(rj.center, rj.normal, si.polygon());
                let at_i = point_to_polygon(si.center, si.normal, rj.polygon());
                let form_factor = 0.5 * (at_j + at_i * si.area / rj.area);
                if form_factor <= 0.0 {
                    continue;
                }
                rays.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                if !visible(scene, &walk, rj, si) {
                    continue;
                }
                let dist = d.length();
                let r_hat = d / dist;
                // Far apart, the centres' distance is right to second order in size / distance.
                let near = si.radius() + rj.radius() > NEAR_PAIR_RATIO * dist;
                let delay_m = if near {
                    energy_weighted_distance(rj, si).unwrap_or(dist)
                } else {
                    dist
                };
                let spread = (r_hat.dot(si.edge_a).powi(2)
                    + r_hat.dot(si.edge_b).powi(2)
                    + r_hat.dot(rj.edge_a).powi(2)
                    + r_hat.dot(rj.edge_b).powi(2))
                .sqrt();
                // Keep the spread inside the delays the pair can have: never shorter than the
                // closest the two patches come (adjacent patches at a corner: zero).
                let closest = (dist - si.radius() - rj.radius()).max(0.0);
                let spread = spread.min(2.0 * (delay_m - closest));
                list.push(Link {
                    sender: i as u32,
                    form_factor,
                    sender_view: at_i,
                    delay_m,
                    kernel: DelayKernel::new(delay_m, spread, w, grid_len),
                });
            }
            list
        })
        .collect();
    stats.shadow_rays += rays.into_inner();
    links
}
