//! One channel of one record beside its simulation: the nuisance fit, the agreement figures,
//! the residuals in units of the noise, the fitted simulation split by bounce, and each layer's
//! share of the signal, gathered into the report's [`ChannelReport`].

use super::metrics::{agreement, layer_shares};
use super::nuisance::fit_nuisance;
use super::nuisance::{BACKGROUND, FitError, FitSettings, GAIN, NoiseModel, NuisanceFit, SHIFT};
use super::report::{
    ChannelMetrics, ChannelReport, FittedParameter, LayerShare, NamedCurve, ReportAxis,
};
use super::shift::ShiftableCurve;

/// What a channel is compared against: its simulation on fine bins, layer by layer.
pub struct ChannelInput<'a> {
    pub name: String,
    pub grid_position: Option<[usize; 2]>,
    pub axis: ReportAxis,
    /// "counts" or "V".
    pub unit: &'a str,
    pub measured: &'a [f64],
    pub layer_names: &'a [String],
    /// Fine bins, `per_bin` per measured bin.
    pub layers: &'a [Vec<f64>],
    pub total: &'a [f64],
    pub per_bin: usize,
    pub noise: NoiseModel,
    /// The render's relative standard error of this channel's simulated signal.
    pub render_relative_error: f64,
}

/// The fit and the report of one channel.
pub struct ChannelOutcome {
    pub fit: NuisanceFit,
    pub report: ChannelReport,
}

/// The signed residual of each bin in standard deviations: the deviance residual for counts,
/// (measured - model) / sigma for Gaussian noise.
pub fn residuals(measured: &[f64], model: &[f64], noise: NoiseModel) -> Vec<f64> {
    measured
        .iter()
        .zip(model)
        .map(|(&h, &m)| match noise {
            NoiseModel::Poisson => {
                let m = m.max(1e-300);
                let d = if h > 0.0 {
                    2.0 * (h * (h / m).ln() - (h - m))
                } else {
                    2.0 * m
                };
                (h - m).signum() * d.max(0.0).sqrt()
            }
            NoiseModel::Gaussian { sigma, .. } => (h - m) / sigma,
        })
        .collect()
}

/// The windows in which layer shares are reported: the whole record, and the rise, peak and
/// tail of the fitted signal (where the model above its floor first exceeds a tenth of its
/// peak, to the peak's last bin above half of it, and after).
fn share_windows(model: &[f64], floor: f64) -> Vec<(String, std::ops::Range<usize>)> {
    let n = model.len();
    let above: Vec<f64> = model.iter().map(|m| m - floor).collect();
    let peak = above.iter().copied().fold(0.0, f64::max);
    let mut windows = vec![("whole record".to_string(), 0..n)];
    if peak <= 0.0 {
        return windows;
    }
    let first = above.iter().position(|&v| v > 0.1 * peak).unwrap_or(0);
    let top = above
        .iter()
        .enumerate()
        .fold((0, f64::MIN), |b, (i, &v)| if v > b.1 { (i, v) } else { b })
        .0;
    let half_end = (top..n).find(|&i| above[i] < 0.5 * peak).unwrap_or(n);
    if first < top {
        windows.push(("rise".into(), first..top));
    }
    windows.push(("peak".into(), top..half_end.max(top + 1).min(n)));
    if half_end < n {
        windows.push(("tail".into(), half_end..n));
    }
    windows
}

/// Fit and score one channel.
pub fn compare_channel(
    input: &ChannelInput,
    settings: &FitSettings,
) -> Result<ChannelOutcome, FitError> {
    let fit = fit_nuisance(
        input.measured,
        input.total,
        input.per_bin,
        input.noise,
        settings,
    )?;
    let width = input.axis.width_s;
    let a = agreement(input.measured, &fit, width);
    let n = input.measured.len();
    let (mut values, mut slopes) = (vec![0.0; n], vec![0.0; n]);
    let layers: Vec<NamedCurve> = input
        .layer_names
        .iter()
        .zip(input.layers)
        .map(|(name, fine)| {
            ShiftableCurve::new(fine, input.per_bin).shifted(
                fit.shift_bins,
                &mut values,
                &mut slopes,
            );
            NamedCurve {
                name: name.clone(),
                values: values.iter().map(|v| fit.gain * v).collect(),
            }
        })
        .collect();
    let shares = share_windows(&fit.model, fit.background)
        .into_iter()
        .map(|(_, range)| LayerShare {
            window_s: [
                input.axis.start_s + range.start as f64 * width,
                input.axis.start_s + range.end as f64 * width,
            ],
            shares: input
                .layer_names
                .iter()
                .cloned()
                .zip(layer_shares(
                    input.measured,
                    &fit,
                    input.layers,
                    input.per_bin,
                    range,
                ))
                .collect(),
        })
        .collect();
    let se = fit.std_errors();
    let hw = fit.half_widths_95();
    let parameter = |name: &str, k: usize, scale: f64, unit: &str| FittedParameter {
        name: name.into(),
        value: [fit.gain, fit.background, fit.shift_bins][k] * scale,
        std_error: se[k] * scale.abs(),
        ci95: [
            ([fit.gain, fit.background, fit.shift_bins][k] - hw[k]) * scale,
            ([fit.gain, fit.background, fit.shift_bins][k] + hw[k]) * scale,
        ],
        unit: unit.into(),
    };
    let parameters = vec![
        parameter("gain", GAIN, 1.0, "measured / simulated"),
        parameter("floor", BACKGROUND, 1.0, &format!("{} per bin", input.unit)),
        parameter("time offset", SHIFT, 1.0, "bins"),
        parameter("delay", SHIFT, width * 1e12, "ps"),
    ];
    let mut warnings = fit.warnings.clone();
    // The render's own noise against the record's: when the simulation is as uncertain as the
    // measurement, misfit may be the render's.
    let measured_signal: f64 = input.measured.iter().map(|h| h - fit.background).sum();
    let noise_relative = match input.noise {
        NoiseModel::Poisson => 1.0 / measured_signal.abs().max(1.0).sqrt(),
        NoiseModel::Gaussian { sigma, .. } => {
            sigma * (n as f64).sqrt() / measured_signal.abs().max(1e-300)
        }
    };
    if input.render_relative_error > 0.3 * noise_relative {
        warnings.push(format!(
            "the render's own relative error ({:.2e}) is not small against the record's ({:.2e}): render with more samples",
            input.render_relative_error, noise_relative
        ));
    }
    let report = ChannelReport {
        name: input.name.clone(),
        grid_position: input.grid_position,
        axis: input.axis,
        unit: input.unit.into(),
        measured: input.measured.to_vec(),
        fitted: fit.model.clone(),
        residual: residuals(input.measured, &fit.model, input.noise),
        layers,
        floor: fit.background,
        parameters,
        metrics: ChannelMetrics {
            rmse: a.rmse,
            nrmse: a.nrmse,
            pearson_r: a.pearson_r,
            goodness_per_dof: a.goodness_per_dof,
            dof: fit.dof,
            peak_error_bins: a.peak_error_bins,
            peak_error_ps: a.peak_error_ps,
            peak_error_path_mm: a.peak_error_path_mm,
            emd_bins: a.emd_bins,
        },
        layer_shares: shares,
        warnings,
    };
    Ok(ChannelOutcome { fit, report })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deviance_residuals_square_to_the_deviance() {
        let h = [0.0, 3.0, 10.0, 7.0];
        let m = [0.5, 2.0, 12.0, 7.0];
        let r = residuals(&h, &m, NoiseModel::Poisson);
        let deviance: f64 = h
            .iter()
            .zip(&m)
            .map(|(&h, &m)| 2.0 * (if h > 0.0 { h * (h / m).ln() } else { 0.0 } - (h - m)))
            .sum();
        let squares: f64 = r.iter().map(|x| x * x).sum();
        assert!(
            (squares - deviance).abs() < 1e-12,
            "{squares} vs {deviance}"
        );
        assert!(r[0] < 0.0 && r[1] > 0.0 && r[2] < 0.0 && r[3] == 0.0);
    }
}
