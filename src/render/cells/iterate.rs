//! The Neumann series, bounce by bounce: R_k = S I_k (Lambertian scattering, no delay), what the
//! eye sees of R_k, the stop rule, then I_{k+1} = P R_k through the links (or, for I_2 under point
//! lights, gathered straight from the lights), until the bound says the rest is within tolerance.

use super::bound::{Remainder, Stop};
use super::eye::EyeGathers;
use super::grid::active_range;
use super::links::{Link, Window, quarter_links_scaled};
use super::patches::Side;
use super::second_bounce::second_bounce_from_point_lights;
use super::{Context, EyeSample, QUARTER_BOUNCES, QUARTER_LINK_PAIRS_MAX};
use crate::render::{PhaseClock, RenderStats};
use rayon::prelude::*;

/// The iteration's histograms (per side, or per quarter, on the grid).
struct Bounce {
    irradiance: Vec<f64>,
    radiosity: Vec<f64>,
    /// I_k per quarter, where the last transfer computed it (see QUARTER_BOUNCES); the eye's
    /// gather takes it.
    quarter_irradiance: Option<Vec<f64>>,
    /// The quarter links, built at their first use.
    quarter_links: Option<Vec<Vec<Link>>>,
}

/// Run the series from the first irradiance `irradiance` (I_1), adding what the eye sees to
/// `eye_layers`, and say how it stopped.
#[allow(clippy::too_many_arguments)]
pub(super) fn iterate(
    cx: &Context,
    eye: &EyeGathers,
    links: &[Vec<Link>],
    remainder: &mut Remainder,
    irradiance: Vec<f64>,
    eye_layers: &mut [Vec<f64>],
    stats: &mut RenderStats,
    clock: &mut PhaseClock,
) -> Stop {
    let mut bounce = Bounce {
        radiosity: vec![0.0; irradiance.len()],
        irradiance,
        quarter_irradiance: None,
        quarter_links: None,
    };
    let mut k = 1;
    loop {
        scatter(
            cx.sides,
            &bounce.irradiance,
            cx.grid.len,
            &mut bounce.radiosity,
        );
        if let Some(last) = cx.settings.last_bounce {
            if eye.seen_through(cx, k) > last {
                // The eye has every bounce up to `last` (the layers grow by one a step); what
                // R_k leads to is left out, and the bound after R_k covers it.
                let stop = remainder.at_last_bounce(
                    k,
                    last,
                    cx.sides,
                    &bounce.radiosity,
                    &cx.grid,
                    eye_layers,
                    cx.settings.tolerance,
                );
                clock.bounce_done(k, remainder.outlook());
                return stop;
            }
        }
        let quarter_irradiance = bounce.quarter_irradiance.take();
        eye.see(
            cx,
            k,
            &bounce.radiosity,
            quarter_irradiance,
            eye_layers,
            stats,
            clock,
        );
        let stop = match cx.settings.last_bounce {
            // Bounces up to `last` seen, and the bound after R_k covers the rest.
            Some(last) if eye.seen_through(cx, k) >= last && k >= last => {
                Some(remainder.at_last_bounce(
                    k,
                    last,
                    cx.sides,
                    &bounce.radiosity,
                    &cx.grid,
                    eye_layers,
                    cx.settings.tolerance,
                ))
            }
            _ => remainder.after_bounce(
                k,
                cx.sides,
                &bounce.radiosity,
                &cx.grid,
                eye_layers,
                cx.settings.tolerance,
            ),
        };
        clock.bounce_done(k, remainder.outlook());
        if let Some(stop) = stop {
            return stop;
        }
        next_irradiance(cx, k, eye, links, remainder, &mut bounce, stats, clock);
        k += 1;
    }
}

/// R = S I: each side's albedo times its irradiance, bin by bin.
fn scatter(sides: &[Side], irradiance: &[f64], grid_len: usize, radiosity: &mut [f64]) {
    radiosity
        .par_chunks_mut(grid_len)
        .zip(irradiance.par_chunks(grid_len))
        .enumerate()
        .for_each(|(j, (r, e))| {
            let albedo = sides[j].albedo;
            r.iter_mut().zip(e).for_each(|(r, e)| *r = albedo * e);
        });
}

/// I_{k+1} from R_k into `bounce.irradiance`, over the bins that hold radiosity and whose light
/// can still reach the eye inside the window after the transfer (later bins are left out: they
/// cannot); per quarter too for the bounces gathered from quarters.
#[allow(clippy::too_many_arguments)]
fn next_irradiance(
    cx: &Context,
    k: usize,
    eye: &EyeGathers,
    links: &[Vec<Link>],
    remainder: &Remainder,
    bounce: &mut Bounce,
    stats: &mut RenderStats,
    clock: &mut PhaseClock,
) {
    let (sides, grid_len, w) = (cx.sides, cx.grid.len, cx.grid.w);
    let quarters = &eye.quarters;
    if k == 1 && !cx.area_lit {
        // I_2 from the lights through one bounce, gathered at points of each patch the way
        // the eye samples gather bounce 2: the patch-to-patch links would give the patch
        // beside a corner the timing and irradiance of its centre.
        // Each quarter keeps its own I_2, so the gather of bounce 3 can read R_2 at half the
        // patch size (the radiosity peaks beside a corner and under the light, and a patch's
        // mean misses a peak by the square of its size); the patch gets their mean.
        let receivers = quarter_receivers(quarters);
        let mut quarter_irradiance = vec![0.0; quarters.len() * grid_len];
        second_bounce_from_point_lights(
            cx.scene,
            sides,
            &cx.lit_senders,
            &receivers,
            cx.grid.origin_m,
            grid_len,
            w,
            &mut quarter_irradiance,
            stats,
        );
        mean_of_quarters(&quarter_irradiance, grid_len, &mut bounce.irradiance);
        bounce.quarter_irradiance = Some(quarter_irradiance);
        clock.lap(&mut stats.phases, "bounce 2 on patches");
        return;
    }
    let active: Vec<std::ops::Range<usize>> = bounce
        .radiosity
        .par_chunks(grid_len)
        .map(active_range)
        .collect();
    let window = Window {
        end_m: cx.grid.window_end_m - cx.grid.origin_m,
        w,
        grid_len,
    };
    if (2..QUARTER_BOUNCES).contains(&k)
        && eye.quarter_points.is_some()
        && quarters.len() * sides.len() <= QUARTER_LINK_PAIRS_MAX
    {
        // I_{k+1} on each quarter, so the next bounce too is gathered from radiosity at
        // half the patch size (see QUARTER_BOUNCES); the quarter links are built once.
        let quarter_links = bounce.quarter_links.get_or_insert_with(|| {
            quarter_links_scaled(cx.scene, quarters, sides, links, grid_len, w, stats)
        });
        let mut quarter_irradiance = vec![0.0; quarters.len() * grid_len];
        window.transfer(
            quarter_links,
            (&bounce.radiosity, &active),
            |q| remainder.shortest_to_eye(q / 4),
            &mut quarter_irradiance,
        );
        mean_of_quarters(&quarter_irradiance, grid_len, &mut bounce.irradiance);
        bounce.quarter_irradiance = Some(quarter_irradiance);
    } else {
        window.transfer(
            links,
            (&bounce.radiosity, &active),
            |j| remainder.shortest_to_eye(j),
            &mut bounce.irradiance,
        );
    }
    clock.lap(&mut stats.phases, "transfers");
}

/// One receiver at the centre of each of `quarters` (the patch sides' quarters, four per side in
/// order), gathering irradiance for its quarter alone (weight 1; `pixel` is the quarter's index).
fn quarter_receivers(quarters: &[Side]) -> Vec<EyeSample> {
    quarters
        .iter()
        .enumerate()
        .filter(|(_, q)| q.albedo > 0.0)
        .map(|(i, q)| {
            let point = q.center;
            let (ha, hb) = (0.5 * q.edge_a, 0.5 * q.edge_b);
            EyeSample {
                pixel: i,
                weight: 1.0,
                point,
                side: i / 4,
                distance_m: 0.0,
                distance_change_a: 0.0,
                distance_change_b: 0.0,
                edge_points: [point - ha, point + ha, point - hb, point + hb],
                corner_points: [
                    point - ha - hb,
                    point + ha - hb,
                    point - ha + hb,
                    point + ha + hb,
                ],
                to_eye: false,
            }
        })
        .collect()
}

/// Each side's histogram in `sides` set to the mean of its four quarters' in `quarters` (the
/// quarters have equal areas).
fn mean_of_quarters(quarters: &[f64], grid_len: usize, sides: &mut [f64]) {
    sides
        .par_chunks_mut(grid_len)
        .zip(quarters.par_chunks(4 * grid_len))
        .for_each(|(e, four)| {
            e.fill(0.0);
            for part in four.chunks(grid_len) {
                e.iter_mut().zip(part).for_each(|(e, p)| *e += 0.25 * p);
            }
        });
}
