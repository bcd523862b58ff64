//! The path renderer reports progress as each work item ends, spread over the render, not in
//! bursts after each batch: a progress bar fed one burst per batch after a long wait takes its
//! rate from too few steps and its estimate does not settle (it read 4 h for a 16 s render).

mod common;

use std::sync::Mutex;
use std::time::Instant;
use tprf::render::{DEFAULT_MAX_DEPTH, Method, RenderSettings, render};

#[test]
fn progress_arrives_while_the_render_runs() {
    let scene = common::load("scenes/plane.json");
    // 64 items of 4096 samples on one worker: one batch, so before the fix every report came
    // in one burst at the very end.
    let settings = RenderSettings {
        samples: 64 * 4096,
        seed: 1,
        max_bounces: 2,
        max_depth: DEFAULT_MAX_DEPTH,
        ..Default::default()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let reports: Mutex<Vec<(Instant, u64)>> = Mutex::new(Vec::new());
    let started = Instant::now();
    pool.install(|| {
        render(&scene, Method::Path, &settings, &|n| {
            reports.lock().unwrap().push((Instant::now(), n));
        })
    })
    .unwrap();
    let ended = Instant::now();
    let reports = reports.into_inner().unwrap();
    let samples: u64 = reports.iter().map(|r| r.1).sum();
    assert_eq!(samples, settings.samples, "every sample is reported once");
    assert_eq!(reports.len(), 64);
    // The first report comes after the first item, not after all of them: within the first
    // quarter of the render (an item is 1/64 of it), and the reports span most of it.
    let total = (ended - started).as_secs_f64();
    let first = (reports[0].0 - started).as_secs_f64();
    let span = (reports[63].0 - reports[0].0).as_secs_f64();
    assert!(
        first < 0.25 * total && span > 0.5 * total,
        "first report at {first:.4} s, reports spanning {span:.4} s of a {total:.4} s render"
    );
}

/// The cells method says each phase and bounce as it ends: the fixed phases first, in order,
/// then every bounce the series computed (1, 2, ... as many as the note says), each before the
/// render returns; and the bound it prints carries the TPRF's unit.
#[test]
fn the_cells_method_reports_its_phases_and_bounces_as_they_end() {
    use tprf::render::{PhaseReport, render_reporting};
    let scene = common::load("scenes/corner.json");
    let settings = RenderSettings {
        max_bounces: 4,
        ..Default::default()
    };
    let reports: Mutex<Vec<(Instant, PhaseReport)>> = Mutex::new(Vec::new());
    let (tprf, _) = render_reporting(&scene, Method::Cells, &settings, &|_| {}, &|r| {
        reports.lock().unwrap().push((Instant::now(), r));
    })
    .unwrap();
    let ended = Instant::now();
    let reports = reports.into_inner().unwrap();
    let names: Vec<&str> = reports
        .iter()
        .filter_map(|(_, r)| match r {
            PhaseReport::Phase { name, .. } => Some(*name),
            PhaseReport::Bounce { .. } => None,
        })
        .collect();
    assert_eq!(
        names[..4],
        ["tessellation", "direct light", "links", "gather kernels"],
        "{names:?}"
    );
    let bounces: Vec<usize> = reports
        .iter()
        .filter_map(|(_, r)| match r {
            PhaseReport::Bounce { k, .. } => Some(*k),
            PhaseReport::Phase { .. } => None,
        })
        .collect();
    assert!(!bounces.is_empty());
    assert_eq!(bounces, (1..=bounces.len()).collect::<Vec<_>>());
    let note = &tprf.left_out.note;
    assert!(
        note.contains(&format!("{} bounces computed", bounces.len())),
        "{note}"
    );
    assert!(reports.iter().all(|(t, _)| *t <= ended));
    // The first phase ends well before the render does: the reports are not one burst at the end.
    assert!(reports[0].0 < reports.last().unwrap().0, "{reports:?}");
    // The corner's transfer contracts, so the note states a bound, in the values' unit.
    assert!(tprf.left_out.energy_bound.is_some(), "{note}");
    assert!(
        note.contains(&format!("{} inside the window", tprf.quantity.unit())),
        "{note}"
    );
}

/// `tprf check --method cells` estimates what a render costs from its plan (counts of shadow
/// rays, links, kernels and bounces times rates measured on a 2-core machine): on four scenes of
/// different kinds (an open corner, two rooms through a door, a point-lit plane seen by 9 zones)
/// the faster of two renders on the same 2 workers is within a factor of 4 of the estimate either way
/// (about 3 was measured when the rates were set; the rest is room for a loaded CI machine).
#[test]
fn the_cells_cost_estimate_is_within_a_factor_of_four_of_a_measured_render() {
    use tprf::render::cells_plan;
    const FACTOR: f64 = 4.0;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    for (scene, cell_size_m, eye_grid) in [
        ("scenes/corner.json", 0.5, 8),
        ("scenes/corner.json", 0.25, 16),
        ("scenes/two-rooms.json", 0.5, 8),
        ("scenes/tmf8820-plane.json", 0.125, 64),
    ] {
        let loaded = common::load(scene);
        let settings = RenderSettings {
            cell_size_m,
            eye_grid,
            ..Default::default()
        };
        // The faster of two renders: a machine busy with other work slows one down.
        let (plan, measured) = pool.install(|| {
            let plan = cells_plan(&loaded, &settings).unwrap();
            let timed = || {
                let started = Instant::now();
                render(&loaded, Method::Cells, &settings, &|_| {}).unwrap();
                started.elapsed().as_secs_f64()
            };
            (plan, timed().min(timed()))
        });
        let cost = &plan.cost;
        assert_eq!(cost.workers, 2);
        let ratio = measured / cost.total_s;
        assert!(
            (1.0 / FACTOR..=FACTOR).contains(&ratio),
            "{scene} at {cell_size_m} m / grid {eye_grid}: measured {measured:.3} s, estimated {:.3} s ({cost:?})",
            cost.total_s
        );
    }
}

/// After each bounce the cells method says what is left: the bound on the rest, falling bounce
/// by bounce towards what the stop waits for, and about how many bounces remain, which from
/// bounce 3 on is within 2 (or half) of how many the series then took, and 0 at the last.
#[test]
fn the_cells_method_says_how_many_bounces_are_left() {
    use tprf::render::{BounceOutlook, PhaseReport, render_reporting};
    let scene = common::load("scenes/corner.json");
    let settings = RenderSettings {
        cell_size_m: 0.25,
        eye_grid: 16,
        ..Default::default()
    };
    let outlooks: Mutex<Vec<(usize, BounceOutlook)>> = Mutex::new(Vec::new());
    render_reporting(&scene, Method::Cells, &settings, &|_| {}, &|r| {
        if let PhaseReport::Bounce { k, left } = r {
            outlooks.lock().unwrap().push((k, left));
        }
    })
    .unwrap();
    let outlooks = outlooks.into_inner().unwrap();
    let last = outlooks.len();
    assert!(last >= 5, "{outlooks:?}");
    assert_eq!(outlooks[last - 1].1.bounces_left, Some(0), "{outlooks:?}");
    for pair in outlooks.windows(2) {
        assert!(pair[1].1.bound < pair[0].1.bound, "{outlooks:?}");
    }
    for (k, left) in &outlooks[2..last - 1] {
        let actual = last - k;
        let said = left
            .bounces_left
            .expect("a contracting transfer says how many");
        assert!(
            said.abs_diff(actual) <= 2.max(actual / 2),
            "after bounce {k}: said {said} more, {actual} followed ({outlooks:?})"
        );
        assert!(left.bound > left.target, "{outlooks:?}");
    }
}
