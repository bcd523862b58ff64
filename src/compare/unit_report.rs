//! A unit fit in the comparison report's shape: the fitted globals as parameter rows, the
//! headline figures of scored records (one channel apart and all channels), a held-out check,
//! and a scored channel as the report draws it (measured, fitted, deviance residuals, layers).

use super::report::{
    ChannelReport, FittedParameter, HeadlineFigure, HeldOutReport, NamedCurve, ReportAxis,
};
use super::sweep::{ChannelScore, SweepFit, SweepRecord};
use super::unit_fit::{Judged, figures};

/// A fit's global parameters as report rows: value, standard error scaled by the misfit (see
/// `SweepFit::scaled_std_errors`) and the 95% interval from it.
pub fn global_parameters(fit: &SweepFit) -> Vec<FittedParameter> {
    named_global_parameters(fit, |c| format!("channel {c}"))
}

/// The same with each channel named by `channel`.
pub fn named_global_parameters(
    fit: &SweepFit,
    channel: impl Fn(usize) -> String,
) -> Vec<FittedParameter> {
    fit.parameter_names_with(channel)
        .into_iter()
        .zip(fit.parameter_values())
        .zip(fit.scaled_std_errors())
        .map(|(((name, unit), value), se)| parameter(&name, value, se, unit))
        .collect()
}

fn parameter(name: &str, value: f64, se: f64, unit: &str) -> FittedParameter {
    FittedParameter {
        name: name.into(),
        value,
        std_error: se,
        ci95: [value - 1.96 * se, value + 1.96 * se],
        unit: unit.into(),
    }
}

/// How the headline figures name what they summarise: one channel apart (its index and name,
/// e.g. the centre of a zone grid) and all channels together.
#[derive(Debug, Clone)]
pub struct FigureNames {
    pub apart: Option<(usize, String)>,
    pub all: String,
    /// How a channel is named in the fitted parameters' rows.
    pub channel: fn(usize) -> String,
}

/// The headline figures of scores: median and p90 absolute peak error and median Pearson r over
/// the return, for the channel named apart and for all channels.
pub fn summary_figures(
    scores: &[(f64, Vec<ChannelScore>)],
    names: &FigureNames,
) -> Vec<HeadlineFigure> {
    let f = |label: String, value: f64, unit: &str| HeadlineFigure {
        label,
        value,
        unit: unit.into(),
    };
    let mut out = Vec::new();
    let mut add = |name: &str, zone: Option<usize>| {
        let g = figures(scores, zone);
        out.push(f(
            format!("{name} median |peak error|"),
            g.abs_peak_error_median,
            "bins",
        ));
        out.push(f(
            format!("{name} p90 |peak error|"),
            g.abs_peak_error_p90,
            "bins",
        ));
        out.push(f(
            format!("{name} median Pearson r over the return"),
            g.pearson_r_median,
            "",
        ));
    };
    if let Some((c, name)) = &names.apart {
        add(name, Some(*c));
    }
    add(&names.all, None);
    out
}

/// A held-out check in the report's shape.
pub fn held_out_report(judged: &Judged, split: String, names: &FigureNames) -> HeldOutReport {
    HeldOutReport {
        split,
        global: named_global_parameters(&judged.fit, names.channel),
        summary: summary_figures(&judged.scores, names),
    }
}

/// Signed deviance residual of each bin: the square root of the bin's Poisson deviance, with
/// the sign of measured minus model.
pub fn deviance_residuals(measured: &[f64], model: &[f64]) -> Vec<f64> {
    measured
        .iter()
        .zip(model)
        .map(|(&h, &m)| {
            let m = m.max(1e-9);
            let d = 2.0 * (if h > 0.0 { h * (h / m).ln() } else { 0.0 } - (h - m));
            (h - m).signum() * d.max(0.0).sqrt()
        })
        .collect()
}

/// One scored channel as the report draws it; `layers` are the curves stacked under the fit
/// (each a layer's share of the signal, on the measured bins).
pub fn channel_report(
    record: &SweepRecord,
    score: &ChannelScore,
    name: String,
    grid_position: Option<[usize; 2]>,
    axis: ReportAxis,
    layers: Vec<NamedCurve>,
) -> ChannelReport {
    let measured = record.channels[score.channel].measured.clone();
    ChannelReport {
        name,
        grid_position,
        axis,
        unit: "counts".into(),
        layers,
        fitted: score.model.clone(),
        residual: deviance_residuals(&measured, &score.model),
        measured,
        floor: score.floor,
        parameters: vec![
            parameter("gain", score.gain, score.gain_floor_std_errors[0], ""),
            parameter(
                "floor",
                score.floor,
                score.gain_floor_std_errors[1],
                "counts",
            ),
        ],
        metrics: score.metrics,
        layer_shares: Vec::new(),
        warnings: Vec::new(),
    }
}
