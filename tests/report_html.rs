//! report.html and report.json from hand-built reports (a one-channel scope record, a 9-zone
//! histogram record, a 121-record 9-zone sweep) whose curves are closed-form pulses, not the
//! comparison's output: the page is self-contained (nothing fetched, no script), shows the
//! figures it was given at a sensible precision, keeps a long sweep small, and, in headless
//! Chromium with the network shut off, draws every plot it promises.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;
use tprf::compare::report::{
    ChannelMetrics, ChannelReport, CompareReport, FittedParameter, HeadlineFigure, HeldOutReport,
    LayerShare, NamedCurve, RecordReport, ReportAxis, ReportProvenance, SweepReport, SweepRow,
};
use tprf::report::html::{palette, report_html, report_json};

const C: f64 = 299_792_458.0;

fn provenance(kind: &str) -> ReportProvenance {
    ReportProvenance {
        capture_path: format!("captures/{kind}-example"),
        capture_sha256: "3f1a".repeat(16),
        capture_kind: kind.into(),
        scene_path: "scenes/plane.json".into(),
        scene_sha256: "9bc0".repeat(16),
        sensor: if kind == "scope" {
            "apd-scope"
        } else {
            "tmf8820"
        }
        .into(),
        method: "cells".into(),
        effort: "cell size 0.125 m, eye grid 64".into(),
        render_error: "relative standard error of the window total 0.02%".into(),
        left_out: "bounces beyond 3".into(),
        noise_model: if kind == "scope" {
            "Gaussian, sigma from the baseline"
        } else {
            "Poisson deviance"
        }
        .into(),
        render_seconds: 0.412,
        compare_seconds: 0.0031,
        created_utc: "2026-12-19T01:00:00Z".into(),
    }
}

fn fitted(name: &str, value: f64, std_error: f64, unit: &str) -> FittedParameter {
    FittedParameter {
        name: name.into(),
        value,
        std_error,
        ci95: [value - 1.96 * std_error, value + 1.96 * std_error],
        unit: unit.into(),
    }
}

/// What a test channel looks like: a Gaussian return at `peak_s` and a later exponential
/// second bounce, on `bins` bins of `width_s` from `start_s`, above a floor.
struct Pulse {
    start_s: f64,
    width_s: f64,
    bins: usize,
    peak_s: f64,
    sigma_s: f64,
    amplitude: f64,
    floor: f64,
    /// Noise standard deviation as a function of the expected value (Poisson or constant).
    noise: fn(f64) -> f64,
    /// Phase of the deterministic "noise" (a sine), so zones differ.
    phase: f64,
}

fn channel(
    name: &str,
    grid: Option<[usize; 2]>,
    unit: &str,
    p: &Pulse,
    m: ChannelMetrics,
) -> ChannelReport {
    let centre = |i: usize| p.start_s + (i as f64 + 0.5) * p.width_s;
    let direct: Vec<f64> = (0..p.bins)
        .map(|i| p.amplitude * (-0.5 * ((centre(i) - p.peak_s) / p.sigma_s).powi(2)).exp())
        .collect();
    let second: Vec<f64> = (0..p.bins)
        .map(|i| {
            let x = centre(i) - p.peak_s - 0.2e-9;
            if x > 0.0 {
                0.15 * p.amplitude * (-x / 1.5e-9).exp() * (1.0 - (-x / 0.3e-9).exp())
            } else {
                0.0
            }
        })
        .collect();
    let fit: Vec<f64> = (0..p.bins)
        .map(|i| p.floor + direct[i] + second[i])
        .collect();
    let wiggle: Vec<f64> = (0..p.bins)
        .map(|i| 0.9 * (1.3 * i as f64 + p.phase).sin())
        .collect();
    let measured: Vec<f64> = (0..p.bins)
        .map(|i| fit[i] + wiggle[i] * (p.noise)(fit[i]))
        .collect();
    ChannelReport {
        name: name.into(),
        grid_position: grid,
        axis: ReportAxis {
            start_s: p.start_s,
            width_s: p.width_s,
            calibrated: true,
        },
        unit: unit.into(),
        measured,
        fitted: fit,
        residual: wiggle,
        layers: vec![
            NamedCurve {
                name: "direct".into(),
                values: direct,
            },
            NamedCurve {
                name: "second bounce".into(),
                values: second,
            },
        ],
        floor: p.floor,
        parameters: vec![
            fitted("gain", 1.0234, 0.0061, ""),
            fitted("floor", p.floor, p.floor * 0.03, unit),
            fitted("time offset", 1.2346e-10, 3.1e-12, "s"),
        ],
        metrics: m,
        layer_shares: vec![
            LayerShare {
                window_s: [p.peak_s - 1e-9, p.peak_s + 1e-9],
                shares: vec![("direct".into(), 0.852), ("second bounce".into(), 0.121)],
            },
            LayerShare {
                window_s: [p.peak_s + 1e-9, p.peak_s + 4e-9],
                shares: vec![("direct".into(), 0.203), ("second bounce".into(), 0.694)],
            },
        ],
        warnings: Vec::new(),
    }
}

fn metrics(pearson_r: f64, peak_error_bins: f64, bin_s: f64) -> ChannelMetrics {
    ChannelMetrics {
        rmse: 3.71,
        nrmse: 0.0123,
        pearson_r,
        goodness_per_dof: 1.07,
        dof: 125,
        peak_error_bins,
        peak_error_ps: peak_error_bins * bin_s * 1e12,
        peak_error_path_mm: peak_error_bins * bin_s * C * 1e3,
        emd_bins: 0.081,
    }
}

/// One scope shot: CH1 in volts, 400 samples of 100 ps, a 18 mV return.
fn scope_report() -> CompareReport {
    let pulse = Pulse {
        start_s: -2e-9,
        width_s: 1e-10,
        bins: 400,
        peak_s: 8e-9,
        sigma_s: 0.6e-9,
        amplitude: 0.018,
        floor: 0.0005,
        noise: |_| 0.0003,
        phase: 0.0,
    };
    let mut ch = channel("CH1", None, "V", &pulse, metrics(0.99871, -0.031, 1e-10));
    ch.metrics.rmse = 0.00031;
    let mut report = CompareReport::new(
        "Scope shot 3 against scenes/plane.json".into(),
        provenance("scope"),
    );
    report.headline = vec![
        HeadlineFigure {
            label: "Pearson r".into(),
            value: 0.99871,
            unit: "".into(),
        },
        HeadlineFigure {
            label: "peak time error".into(),
            value: -3.1e-12,
            unit: "s".into(),
        },
    ];
    report.records.push(RecordReport {
        label: "shot 3".into(),
        parameters: BTreeMap::new(),
        channels: vec![ch],
    });
    report
        .warnings
        .push("the render's relative error (2.1%) is larger than the measurement noise".into());
    report
}

/// The 9 zones of a TMF8820-like record at `distance_m`: 128 bins of 250 ps.
fn zones(
    distance_m: f64,
    record: usize,
    worst: &dyn Fn(usize, usize) -> (f64, f64),
) -> Vec<ChannelReport> {
    (0..9)
        .map(|z| {
            let pulse = Pulse {
                start_s: 0.0,
                width_s: 2.5e-10,
                bins: 128,
                peak_s: 2.0 * distance_m / C + 1.0e-9 + z as f64 * 2e-11,
                sigma_s: 0.35e-9,
                amplitude: 900.0 * (0.1 / distance_m).powi(2).min(4.0),
                floor: 12.0,
                noise: |v| v.max(1.0).sqrt(),
                phase: z as f64 + record as f64 * 0.1,
            };
            let (r, peak) = worst(record, z);
            channel(
                &format!("zone {}", z + 1),
                Some([z / 3, z % 3]),
                "counts",
                &pulse,
                metrics(r, peak, 2.5e-10),
            )
        })
        .collect()
}

fn ordinary(_: usize, z: usize) -> (f64, f64) {
    (0.9993 - 0.0001 * z as f64, 0.01 * (z as f64 - 4.0))
}

fn histogram_report() -> CompareReport {
    let mut report = CompareReport::new(
        "TMF8820 record 17 against scenes/plane.json".into(),
        provenance("histogram"),
    );
    let mut channels = zones(0.2, 17, &ordinary);
    channels[3]
        .warnings
        .push("the time offset is ill-conditioned (condition number 3.2e7)".into());
    report.records.push(RecordReport {
        label: "record 17".into(),
        parameters: BTreeMap::from([("distance_m".to_string(), 0.2)]),
        channels,
    });
    report.headline = vec![HeadlineFigure {
        label: "centre zone |peak error|".into(),
        value: 0.012,
        unit: "bins".into(),
    }];
    report
}

/// Record 37's zone 4 has the sweep's largest peak error (0.41 bins) and record 88's zone 2
/// its lowest Pearson r (0.9901): the two records a reader must see besides the first, middle
/// and last.
fn sweep_worst(record: usize, z: usize) -> (f64, f64) {
    match (record, z) {
        (37, 3) => (0.9985, 0.41),
        (88, 1) => (0.9901, 0.02),
        _ => ordinary(record, z),
    }
}

const SWEEP_RECORDS: usize = 121;

fn sweep_report() -> CompareReport {
    sweep_of(SWEEP_RECORDS)
}

/// A sweep of `records` records from 0.10 m in steps of 2.5 mm, 9 zones each.
fn sweep_of(records: usize) -> CompareReport {
    let mut report = CompareReport::new(
        "TMF8820 plane sweep 0.10-0.40 m".into(),
        provenance("histogram"),
    );
    let mut rows = Vec::new();
    for k in 0..records {
        let distance = 0.10 + 0.0025 * k as f64;
        let mut channels = zones(distance, k, &sweep_worst);
        if k % 10 == 0 {
            channels[0]
                .warnings
                .push("the fitted floor is at its bound (0 counts)".into());
        }
        for c in &channels {
            rows.push(SweepRow {
                record: format!("record {k}"),
                value: distance,
                channel: c.name.clone(),
                metrics: c.metrics,
                gain: 1.0 + 0.02 * (k as f64 * 0.3).sin(),
                floor: 12.0 + 0.5 * (k as f64 * 0.2).cos(),
            });
        }
        report.records.push(RecordReport {
            label: format!("record {k}"),
            parameters: BTreeMap::from([("distance_m".to_string(), distance)]),
            channels,
        });
    }
    report.sweep = Some(SweepReport {
        parameter: "distance_m".into(),
        parameter_unit: "m".into(),
        rows,
        global: vec![
            fitted("bin width", 2.4987e-10, 2.1e-13, "s"),
            fitted("time offset", 1.0023e-9, 4.2e-12, "s"),
        ],
        summary: vec![HeadlineFigure {
            label: "centre zone median |peak error|".into(),
            value: 0.0321,
            unit: "bins".into(),
        }],
        held_out: Some(HeldOutReport {
            split: "fitted on 0.10-0.25 m, scored on 0.25-0.40 m".into(),
            global: vec![fitted("bin width", 2.4991e-10, 3.0e-13, "s")],
            summary: vec![HeadlineFigure {
                label: "held-out centre zone median |peak error|".into(),
                value: 0.0457,
                unit: "bins".into(),
            }],
        }),
        apart: vec![HeadlineFigure {
            label: "near records (< 0.10 m) median |peak error|".into(),
            value: 0.61,
            unit: "bins".into(),
        }],
        geometry: None,
    });
    report
}

fn count(html: &str, needle: &str) -> usize {
    html.matches(needle).count()
}

#[test]
fn the_page_fetches_nothing_and_runs_no_script() {
    for report in [scope_report(), histogram_report(), sweep_report()] {
        let html = report_html(&report);
        for forbidden in [
            "http", "src=", "url(", "@import", "<script", "<link", "<iframe",
        ] {
            assert!(
                !html.to_lowercase().contains(forbidden),
                "{}: the page contains {forbidden:?}",
                report.title
            );
        }
        assert!(html.starts_with("<!DOCTYPE html>"));
    }
}

#[test]
fn every_plot_of_each_report_is_in_the_page() {
    // One channel: curve + residual (one SVG) and the stack.
    assert_eq!(
        count(&report_html(&scope_report()), "<svg class=\"plot\""),
        2
    );
    // Nine zones: a curve panel and a stack per zone.
    assert_eq!(
        count(&report_html(&histogram_report()), "<svg class=\"plot\""),
        18
    );
    // A long sweep: seven figures against distance, and 5 drawn records of 9 zones x 2.
    assert_eq!(
        count(&report_html(&sweep_report()), "<svg class=\"plot\""),
        7 + 5 * 18
    );
}

#[test]
fn warnings_come_first_and_a_repeated_one_is_listed_once() {
    let html = report_html(&sweep_report());
    let warning = html.find("the fitted floor is at its bound").unwrap();
    assert!(warning < html.find("<svg").unwrap());
    assert_eq!(count(&html, "the fitted floor is at its bound"), 1);
    assert!(
        html.contains("(13 channels: record 0 / zone 1, record 10 / zone 1, record 20 / zone 1, record 30 / zone 1 and 9 more)"),
        "the grouped warning should count and name its channels"
    );
    let html = report_html(&scope_report());
    assert!(html.find("larger than the measurement noise").unwrap() < html.find("<svg").unwrap());
    let quiet = {
        let mut r = scope_report();
        r.warnings.clear();
        report_html(&r)
    };
    assert!(quiet.contains("No warnings"));
}

#[test]
fn figures_are_shown_with_their_units_at_the_precision_of_their_errors() {
    let html = report_html(&scope_report());
    // 1.2346e-10 ± 3.1e-12 s: the error's second digit is 0.1 ps.
    assert!(html.contains("123.5 ± 3.1 ps"), "time offset");
    assert!(html.contains("[117.4, 129.5] ps"), "its 95% interval");
    assert!(html.contains("1.0234 ± 0.0061"), "gain");
    // Volts of a few tens of millivolts are labelled in mV; the time axis in ns.
    assert!(html.contains(">mV</text>"));
    assert!(html.contains(">time (ns)</text>"));
    // Headline tiles and metrics.
    assert!(html.contains("0.99871"));
    assert!(html.contains("−3.100 ps") || html.contains("−3.1 ps"));
    assert!(
        html.contains("85.2%") && html.contains("69.4%"),
        "layer shares"
    );
    // Provenance: both hashes in full, method and effort, render error, what was left out.
    for s in [
        "3f1a".repeat(16),
        "9bc0".repeat(16),
        "cell size 0.125 m, eye grid 64".into(),
        "relative standard error of the window total 0.02%".into(),
        "bounces beyond 3".into(),
        "Gaussian, sigma from the baseline".into(),
        "412 ms".into(),
    ] {
        assert!(html.contains(&s), "provenance should show {s}");
    }
}

#[test]
fn a_long_sweep_draws_a_chosen_few_records_says_which_and_stays_small() {
    let report = sweep_report();
    let html = report_html(&report);
    assert!(
        html.len() < 2_000_000,
        "report.html is {} bytes",
        html.len()
    );
    let note = "Curves are drawn for 5 of the 121 records: record 0 (first), record 37 (largest \
                |peak error|, +0.410 bins in zone 4), record 60 (middle), record 88 (lowest \
                Pearson r, 0.99010 in zone 2), record 120 (last).";
    assert!(
        html.contains(note),
        "the note saying which records are drawn"
    );
    for k in [0, 37, 60, 88, 120] {
        assert_eq!(
            count(&html, &format!("<h3>record {k}</h3>")),
            1,
            "record {k}"
        );
    }
    assert_eq!(count(&html, "<section class=\"record\">"), 5);
    // In-sample, held-out and apart figures each in their own place.
    let in_sample = html.find("In-sample summary").unwrap();
    let held = html.find("<h3>Held out</h3>").unwrap();
    let apart = html.find("Reported apart").unwrap();
    assert!(in_sample < held && held < apart);
    assert!(html[held..apart].contains("held-out centre zone median |peak error|"));
    assert!(!html[in_sample..held].contains("held-out"));
    assert!(html[apart..].contains("near records (&lt; 0.10 m)"));
    // Every row is in the table (121 x 9).
    assert!(html.contains("All 1089 rows"));
    assert_eq!(count(&html, "<tr><td>record "), 1089);
    // The swept value in its own unit, as on the plots' axis.
    assert!(html.contains("Scene parameters: distance_m = 0.1000 m"));
    assert!(html.contains("<td class=\"n\">0.1025 m</td>"));
}

#[test]
fn a_sweep_of_more_rows_than_the_table_lists_keeps_the_centre_zones() {
    // 200 records x 9 zones = 1800 rows: past what the page lists.
    let html = report_html(&sweep_of(200));
    assert!(html.contains("200 of the 1800 rows (zone 5; report.json holds every row)"));
    assert_eq!(count(&html, "<tr><td>record "), 200);
    assert!(
        html.len() < 2_000_000,
        "report.html is {} bytes",
        html.len()
    );
}

#[test]
fn report_json_is_the_whole_report_and_reads_back() {
    let report = sweep_report();
    let json = report_json(&report);
    let back: CompareReport = serde_json::from_str(&json).unwrap();
    assert_eq!(back, report);
    assert!(
        json.contains("\n  \"format_version\": 1,"),
        "pretty-printed"
    );
}

#[test]
fn text_from_the_report_is_escaped() {
    let mut report = scope_report();
    report.title = "<script>alert(1)</script> & co".into();
    report.records[0].channels[0].name = "CH<1>".into();
    let html = report_html(&report);
    assert!(!html.contains("<script>"));
    assert!(html.contains("&lt;script&gt;alert(1)&lt;/script&gt; &amp; co"));
    assert!(html.contains("CH&lt;1&gt;"));
}

#[test]
fn curves_with_gaps_and_no_bins_still_make_a_page() {
    let mut report = scope_report();
    let ch = &mut report.records[0].channels[0];
    ch.measured[10] = f64::NAN;
    ch.fitted[11] = f64::INFINITY;
    ch.residual[12] = f64::NAN;
    ch.metrics.pearson_r = f64::NAN;
    let html = report_html(&report);
    assert!(
        !html.contains("NaN") && !html.contains("inf"),
        "non-finite values are never printed"
    );
    // A malformed axis (no bin width) must not put "NaN" coordinates in the SVG either.
    let mut no_width = scope_report();
    no_width.records[0].channels[0].axis.width_s = f64::NAN;
    assert!(!report_html(&no_width).contains("NaN"));
    let mut empty = scope_report();
    let ch = &mut empty.records[0].channels[0];
    ch.measured.clear();
    ch.fitted.clear();
    ch.residual.clear();
    ch.layers.clear();
    let html = report_html(&empty);
    assert_eq!(
        count(&html, "no bins in this channel"),
        2,
        "both plots say why they are empty"
    );
    let mut unsplit = scope_report();
    unsplit.records[0].channels[0].layers.clear();
    assert!(report_html(&unsplit).contains("no per-bounce split in this report"));
}

// ---- Headless Chromium: the page as a browser draws it ----

/// A decoded screenshot, RGB.
struct Image {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
}

impl Image {
    fn at(&self, x: usize, y: usize) -> [u8; 3] {
        let i = 3 * (y * self.width + x);
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }
}

fn decode(path: &Path) -> Image {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    // A 1280 x 16000 RGB screenshot is 61 MB, near the decoder's default limit.
    let limits = png::Limits { bytes: 1 << 30 };
    let mut decoder = png::Decoder::new_with_limits(file, limits);
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => panic!("unexpected screenshot colour type {other:?}"),
    };
    let (width, height) = (info.width as usize, info.height as usize);
    let mut rgb = Vec::with_capacity(width * height * 3);
    for px in buf[..info.buffer_size()].chunks_exact(channels) {
        rgb.extend_from_slice(&px[..3]);
    }
    Image { width, height, rgb }
}

/// The bounding box (x0, y0, x1, y1 inclusive) of a connected run of one exact colour.
type Box4 = (usize, usize, usize, usize);

/// Every 4-connected component of pixels of exactly `colour`, with its pixel count.
fn components(img: &Image, colour: [u8; 3]) -> Vec<(Box4, usize)> {
    let mut seen = vec![false; img.width * img.height];
    let mut found = Vec::new();
    for start in 0..img.width * img.height {
        if seen[start] || img.at(start % img.width, start / img.width) != colour {
            continue;
        }
        seen[start] = true;
        let mut stack = vec![start];
        let (mut x0, mut y0, mut x1, mut y1, mut n) = (usize::MAX, usize::MAX, 0, 0, 0);
        while let Some(p) = stack.pop() {
            let (x, y) = (p % img.width, p / img.width);
            (x0, y0, x1, y1, n) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y), n + 1);
            let mut visit = |q: usize| {
                if !seen[q] && img.at(q % img.width, q / img.width) == colour {
                    seen[q] = true;
                    stack.push(q);
                }
            };
            if x > 0 {
                visit(p - 1);
            }
            if x + 1 < img.width {
                visit(p + 1);
            }
            if y > 0 {
                visit(p - img.width);
            }
            if y + 1 < img.height {
                visit(p + img.width);
            }
        }
        found.push(((x0, y0, x1, y1), n));
    }
    found
}

/// The plot frames: components of the frame colour that are whole rectangle outlines at
/// least 60 x 30 pixels (text anti-aliasing can hit the colour in a stray pixel, never in a
/// ring).
fn frames(img: &Image) -> Vec<Box4> {
    let c = palette::FRAME;
    components(img, [c.0, c.1, c.2])
        .into_iter()
        .filter(|&((x0, y0, x1, y1), n)| {
            let (w, h) = (x1 - x0 + 1, y1 - y0 + 1);
            let ring = 2 * (w + h) - 4;
            w >= 60 && h >= 30 && n >= ring * 98 / 100 && n <= ring + ring / 10
        })
        .map(|(b, _)| b)
        .collect()
}

/// Pixels inside `b` (frame excluded) within a small distance of `colour`.
fn pixels_near(img: &Image, b: Box4, colour: palette::Rgb) -> usize {
    let target = [colour.0 as i32, colour.1 as i32, colour.2 as i32];
    let mut n = 0;
    for y in b.1 + 1..b.3 {
        for x in b.0 + 1..b.2 {
            let p = img.at(x, y);
            let d2: i32 = (0..3).map(|k| (p[k] as i32 - target[k]).pow(2)).sum();
            if d2 <= 30 * 30 {
                n += 1;
            }
        }
    }
    n
}

/// What a plot draws, told by its colours: a curve (the fitted simulation, or a sweep's
/// highlighted channel, in one colour), a residual strip, or a per-bounce stack.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Drawn {
    Curve,
    Residual,
    Stack,
}

/// Enough pixels of a series' colour to say it was drawn, not a stray anti-aliased pixel.
const DRAWN_PIXELS: usize = 40;

fn classify(img: &Image, b: Box4) -> Option<Drawn> {
    let counts = [
        (Drawn::Curve, pixels_near(img, b, palette::FITTED)),
        (Drawn::Residual, pixels_near(img, b, palette::RESIDUAL)),
        (Drawn::Stack, pixels_near(img, b, palette::layer(0))),
    ];
    counts
        .iter()
        .filter(|(_, n)| *n >= DRAWN_PIXELS)
        .max_by_key(|(_, n)| *n)
        .map(|(d, _)| *d)
}

/// Screenshot `report` through tools/screenshot-report.sh in a `height`-pixel window and
/// check it: both page bars visible (so the window covered the whole page), and exactly the
/// expected number of curve, residual and stack plots, each with its series drawn inside.
fn check_in_chromium(
    name: &str,
    report: &CompareReport,
    height: usize,
    expected: [(Drawn, usize); 3],
) {
    let dir = tempfile::tempdir().unwrap();
    let html = dir.path().join(format!("{name}.html"));
    let png = dir.path().join(format!("{name}.png"));
    std::fs::write(&html, report_html(report)).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/screenshot-report.sh");
    let out = Command::new("bash")
        .arg(&script)
        .arg(&html)
        .arg(&png)
        .arg("1280")
        .arg(height.to_string())
        .output()
        .expect("cannot run bash");
    assert_ne!(
        out.status.code(),
        Some(3),
        "chromium is not installed: this test needs Debian's chromium (apt-get install chromium)"
    );
    assert!(
        out.status.success(),
        "{name}: the screenshot failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // To look at what was checked: REPORT_HTML_KEEP=DIR keeps the page and its screenshot.
    if let Some(keep) = std::env::var_os("REPORT_HTML_KEEP") {
        std::fs::create_dir_all(&keep).unwrap();
        std::fs::copy(&html, Path::new(&keep).join(format!("{name}.html"))).unwrap();
        std::fs::copy(&png, Path::new(&keep).join(format!("{name}.png"))).unwrap();
    }
    let img = decode(&png);
    assert_eq!(
        (img.width, img.height),
        (1280, height),
        "{name}: screenshot size"
    );

    // Not blank: a good share of the page is ink, and the two page bars are there, the
    // bottom one above the window's end (so nothing of the page was cut off).
    let ink = img
        .rgb
        .chunks_exact(3)
        .filter(|p| p[0] < 128 && p[1] < 128 && p[2] < 128)
        .count();
    assert!(
        ink > 20_000,
        "{name}: only {ink} dark pixels: the page looks blank"
    );
    let bar = palette::PAGE_BAR;
    let bars: Vec<Box4> = components(&img, [bar.0, bar.1, bar.2])
        .into_iter()
        .filter(|&((x0, _, x1, _), n)| x1 - x0 > 1000 && n > 5000)
        .map(|(b, _)| b)
        .collect();
    assert_eq!(
        bars.len(),
        2,
        "{name}: the top and bottom page bars (window too short?)"
    );
    assert!(
        bars[1].3 + 1 < height,
        "{name}: the page reaches the window's end: make it taller"
    );

    let found = frames(&img);
    let mut kinds: Vec<Drawn> = Vec::new();
    for b in &found {
        match classify(&img, *b) {
            Some(kind) => kinds.push(kind),
            None => panic!("{name}: the plot framed at {b:?} has no series drawn in it"),
        }
    }
    for (kind, n) in expected {
        assert_eq!(
            kinds.iter().filter(|k| **k == kind).count(),
            n,
            "{name}: {kind:?} plots drawn ({} frames found in all)",
            found.len()
        );
    }
}

#[test]
#[ignore = "needs Debian's chromium (apt-get install chromium); run with --ignored"]
fn chromium_draws_every_plot_of_a_scope_record() {
    check_in_chromium(
        "scope",
        &scope_report(),
        2200,
        [(Drawn::Curve, 1), (Drawn::Residual, 1), (Drawn::Stack, 1)],
    );
}

#[test]
#[ignore = "needs Debian's chromium (apt-get install chromium); run with --ignored"]
fn chromium_draws_every_zone_of_a_histogram_record() {
    check_in_chromium(
        "histogram",
        &histogram_report(),
        4200,
        [(Drawn::Curve, 9), (Drawn::Residual, 9), (Drawn::Stack, 9)],
    );
}

#[test]
#[ignore = "needs Debian's chromium (apt-get install chromium); run with --ignored"]
fn chromium_draws_every_plot_of_a_long_sweep() {
    // Seven sweep figures (the highlighted channel in the fitted colour) and 5 drawn records.
    check_in_chromium(
        "sweep",
        &sweep_report(),
        16000,
        [
            (Drawn::Curve, 7 + 5 * 9),
            (Drawn::Residual, 5 * 9),
            (Drawn::Stack, 5 * 9),
        ],
    );
}
