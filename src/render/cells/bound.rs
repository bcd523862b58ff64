//! When to stop: after each bounce, a bound on what the bounces not computed can still add (from
//! the transfer's contraction, or, where it does not contract, an estimate from the observed decay
//! of the flux), the stop rule against `--tol`, and the note that tells the user which it was.

use super::grid::Grid;
use super::patches::Side;
use super::{EyeSample, MAX_ITERATIONS};
use crate::geometry::Vec3;
use crate::render::BounceOutlook;
use rayon::prelude::*;
use std::f64::consts::FRAC_1_PI;

/// What bounds the rest after each bounce: the transfer's contraction factor, the eye value per
/// unit flux leaving a side at most, and each side's shortest way to the eye.
pub(super) struct Remainder {
    contraction: f64,
    eye_per_flux: f64,
    shortest_to_eye: Vec<f64>,
    previous_live_flux: f64,
    /// What was left after the last bounce, for the progress report.
    outlook: BounceOutlook,
}

/// How the iteration ended: the bound (or estimate) on what was left out, and why it stopped.
pub(super) struct Stop {
    pub bound: f64,
    pub iterations: usize,
    /// The bound is an estimate from the flux's decay (the transfer does not provably contract).
    pub estimated: bool,
    /// No radiosity was left that could reach the eye before the window ends.
    pub window_exhausted: bool,
    /// Why the series was cut short of the tolerance, if it was.
    pub cut: Option<Cut>,
}

/// What ended the series before the stop rule did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Cut {
    /// `--max-bounces K`: bounces past `last` were not computed, and the bound covers them.
    LastBounce { last: usize },
    /// No path scattered twice or more can arrive inside the window: every one is at least
    /// `shortest_m` long, the window's budget `budget_m` (see `twice_scattered`).
    NoSecondScattering { shortest_m: f64, budget_m: f64 },
}

impl Remainder {
    pub fn new(sides: &[Side], samples: &[EyeSample], eye: Vec3, contraction: f64) -> Self {
        let mut seen = vec![0.0; sides.len()];
        for s in samples {
            seen[s.side] += s.weight;
        }
        let eye_per_flux = seen
            .iter()
            .zip(sides)
            .map(|(v, s)| v * FRAC_1_PI / s.area)
            .fold(0.0, f64::max);
        let shortest_to_eye = sides
            .iter()
            .map(|s| ((s.center - eye).length() - s.radius()).max(0.0))
            .collect();
        Remainder {
            contraction,
            eye_per_flux,
            shortest_to_eye,
            previous_live_flux: 0.0,
            outlook: BounceOutlook {
                bound: f64::INFINITY,
                target: 0.0,
                bounces_left: None,
            },
        }
    }

    /// What was left after the last bounce [`Self::after_bounce`] saw.
    pub fn outlook(&self) -> BounceOutlook {
        self.outlook
    }

    pub fn contraction(&self) -> f64 {
        self.contraction
    }

    /// The shortest way from side `j` to the eye, metres.
    pub fn shortest_to_eye(&self, j: usize) -> f64 {
        self.shortest_to_eye[j]
    }

    /// Flux of `radiosity` (per side, on `grid`) that can still reach the eye before the window
    /// ends. The sides' shares are computed in parallel and summed in side order on one thread:
    /// a parallel sum would group them by how the work was split, and the last digit of the
    /// bound would depend on the thread count.
    fn live_flux(&self, sides: &[Side], radiosity: &[f64], grid: &Grid) -> f64 {
        let (origin_m, w, grid_len) = grid.triple();
        let per_side: Vec<f64> = (0..sides.len())
            .into_par_iter()
            .map(|j| {
                let last = ((grid.window_end_m - self.shortest_to_eye[j] - origin_m) / w)
                    .ceil()
                    .clamp(0.0, grid_len as f64) as usize;
                sides[j].area
                    * radiosity[j * grid_len..j * grid_len + last]
                        .iter()
                        .sum::<f64>()
            })
            .collect();
        per_side.iter().sum()
    }

    /// After bounce `k` with radiosity R_k and the eye's layers so far: how it ended, if it should
    /// stop here (the rest is within `tolerance` of what the eye has seen inside the window, or
    /// nothing is left, or MAX_ITERATIONS is reached). The light that arrived in the lead bins
    /// before the window does not count: a late window holds a small part of the light, and a
    /// tolerance of all of it would stop short of the window's own.
    pub fn after_bounce(
        &mut self,
        k: usize,
        sides: &[Side],
        radiosity: &[f64],
        grid: &Grid,
        eye_layers: &[Vec<f64>],
        tolerance: f64,
    ) -> Option<Stop> {
        let live_flux = self.live_flux(sides, radiosity, grid);
        let seen_in_window = grid.window_sum(eye_layers);
        let contraction = self.contraction;
        let mut bound = if contraction < 1.0 {
            self.eye_per_flux * live_flux * contraction / (1.0 - contraction)
        } else {
            f64::INFINITY
        };
        // Where the discrete transfer does not provably contract (coarse patches can make its
        // column sums exceed 1), estimate the rest from the observed decay of the live flux
        // instead; the result then says its bound is an estimate.
        let decay = if self.previous_live_flux > 0.0 {
            live_flux / self.previous_live_flux
        } else {
            1.0
        };
        self.previous_live_flux = live_flux;
        let estimate = if decay < 1.0 {
            self.eye_per_flux * live_flux * decay / (1.0 - decay)
        } else {
            f64::INFINITY
        };
        let mut estimated = false;
        if !bound.is_finite() && k >= 3 && estimate <= tolerance * seen_in_window {
            bound = estimate;
            estimated = true;
        }
        let target = tolerance * seen_in_window;
        let stops = live_flux == 0.0 || bound <= target || k >= MAX_ITERATIONS;
        // The rest shrinks by the observed decay of the flux per bounce (the contraction until
        // there is one to observe): the bounces until the bound, or the estimate, is below the
        // target.
        let shown = if bound.is_finite() { bound } else { estimate };
        let rate = if decay < 1.0 && k >= 2 {
            decay
        } else {
            contraction
        };
        self.outlook = BounceOutlook {
            bound: if stops && live_flux == 0.0 {
                0.0
            } else {
                shown
            },
            target,
            bounces_left: if stops {
                Some(0)
            } else {
                bounces_until(shown, target, rate).map(|n| n.min(MAX_ITERATIONS - k))
            },
        };
        if stops {
            let window_exhausted = live_flux == 0.0;
            if window_exhausted {
                bound = 0.0;
            }
            return Some(Stop {
                bound,
                iterations: k,
                estimated,
                window_exhausted,
                cut: None,
            });
        }
        None
    }

    /// The stop after R_k when `--max-bounces` ends the series there, with the eye's layers up
    /// to `last` computed and `k <= last`: the bound after R_k is on the eye's view of R_{k+1},
    /// R_{k+2}, ..., so it covers every bounce past `last`. (If the stop rule would have
    /// stopped here anyway, that stop.)
    #[allow(clippy::too_many_arguments)]
    pub fn at_last_bounce(
        &mut self,
        k: usize,
        last: usize,
        sides: &[Side],
        radiosity: &[f64],
        grid: &Grid,
        eye_layers: &[Vec<f64>],
        tolerance: f64,
    ) -> Stop {
        debug_assert!(k <= last.max(1));
        if let Some(stop) = self.after_bounce(k, sides, radiosity, grid, eye_layers, tolerance) {
            return stop;
        }
        self.outlook.bounces_left = Some(0);
        Stop {
            // Only the contraction bounds the rest; the decay's estimate is no bound.
            bound: if self.contraction < 1.0 {
                self.outlook.bound
            } else {
                f64::INFINITY
            },
            iterations: k,
            estimated: false,
            window_exhausted: false,
            cut: Some(Cut::LastBounce { last }),
        }
    }
}

/// Bounces until `bound`, shrinking by `rate` per bounce, is at most `target` (at least 1);
/// `None` when it does not shrink or is not known.
fn bounces_until(bound: f64, target: f64, rate: f64) -> Option<usize> {
    if !(bound.is_finite() && target > 0.0 && rate > 0.0 && rate < 1.0) {
        return None;
    }
    let n = ((target / bound).ln() / rate.ln()).ceil();
    Some(if n.is_finite() {
        n.max(1.0) as usize
    } else {
        1
    })
}

impl Stop {
    /// The sentence on what was left out, for `LeftOut::note`. The bound covers the bounces of
    /// the discretised transfer as the eye sees the patches' radiosity; the gathers of later
    /// bounces and the tessellation are outside it, and the note says so. Arguments: `sides` patch sides of at most
    /// `cell_size_m`, `culled` patches culled, and the transfer's `contraction`.
    /// `unit` is the TPRF's (the bound is in the values' own unit).
    pub fn note(
        &self,
        sides: usize,
        cell_size_m: f64,
        culled: usize,
        contraction: f64,
        unit: &str,
    ) -> String {
        let (iterations, bound) = (self.iterations, self.bound);
        match self.cut {
            Some(Cut::NoSecondScattering {
                shortest_m,
                budget_m,
            }) => {
                let shortest = if shortest_m.is_finite() {
                    format!("every path scattered twice or more is at least {shortest_m:.4} m long")
                } else {
                    "no two scattering patches face each other".to_string()
                };
                return format!(
                    "deterministic: {} patch sides of at most {} m ({} patches culled: no light path through them arrives in the window), 1 bounce computed: \
                     no light scattered twice can arrive inside the window ({shortest}, and the window ends {budget_m:.4} m of path after the first emission), \
                     so bounces 2 and up add nothing{}; the error of the direct light's eye grid is not bounded, compare a finer --eye-grid",
                    sides,
                    cell_size_m,
                    culled,
                    if bound > 0.0 {
                        format!(
                            "; --max-bounces 0 left out bounce 1, {bound:.3e} {unit} inside the window"
                        )
                    } else {
                        String::new()
                    }
                );
            }
            Some(Cut::LastBounce { last }) => {
                let rest = if bound.is_finite() {
                    format!(
                        "the bounces not computed add at most {bound:.3e} {unit} inside the window: a bound on the remaining bounces of the \
                         discretised (tessellated) transfer (contraction {contraction:.4})"
                    )
                } else {
                    format!(
                        "no bound on the bounces not computed, since the transfer does not contract (factor {contraction:.4} >= 1)"
                    )
                };
                return format!(
                    "deterministic: {} patch sides of at most {} m ({} patches culled: no light path through them arrives in the window), bounces 0 to {last} computed \
                     and no more (--max-bounces {last}); {rest}; the error of the gathers and of the tessellation is not bounded, compare a finer --cell-size and --eye-grid",
                    sides, cell_size_m, culled
                );
            }
            None => {}
        }
        if self.estimated {
            format!(
                "deterministic: {} patch sides of at most {} m ({} patches culled), {} bounces computed; the transfer does not provably \
                 contract here (factor {:.4} >= 1), so the {:.3e} {} left out inside the window is an estimate from the observed decay of the flux, not a bound",
                sides, cell_size_m, culled, iterations, contraction, bound, unit
            )
        } else if self.window_exhausted {
            format!(
                "deterministic: {} patch sides of at most {} m ({} patches culled: no light path through them arrives in the window), {} bounces computed, until no radiosity was left that could reach the eye before the window ends: no bounce of the discretised (tessellated) transfer that arrives inside the window was left out; the error of the gathers and of the tessellation is not bounded, compare a finer --cell-size and --eye-grid",
                sides, cell_size_m, culled, iterations
            )
        } else if bound.is_finite() {
            format!(
                "deterministic: {} patch sides of at most {} m ({} patches culled: no light path through them arrives in the window), {} bounces computed; the bounces not computed add at most {:.3e} {} inside the window: \
                 a bound on the remaining bounces of the discretised (tessellated) transfer (contraction {:.4}); the error of the gathers and of \
                 the tessellation is not bounded, compare a finer --cell-size and --eye-grid",
                sides, cell_size_m, culled, iterations, bound, unit, contraction
            )
        } else {
            format!(
                "deterministic: {} bounces computed; no bound on the rest, since the transfer does not contract (factor {:.4} >= 1)",
                iterations, contraction
            )
        }
    }
}
