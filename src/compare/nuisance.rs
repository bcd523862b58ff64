//! Maximum-likelihood fit of the nuisance parameters that relate a simulated curve to a measured
//! one: a gain g, a background floor b and a time offset s (bins, continuous), with the model
//! m_i = g x sim_i(delayed by s) + b.
//!
//! The noise model sets the likelihood: Poisson for photon counts (the fit minimises the
//! deviance), Gaussian with a known standard deviation for volts (least squares; the level can be
//! estimated from the record's own baseline with [`baseline_sigma`]). For a fixed offset the
//! gain and floor are found by Newton steps (closed form for Gaussian noise); the offset by a
//! scan of the profile likelihood and a golden-section refinement. Uncertainties are the inverse
//! of the Fisher information at the estimate (the likelihood's expected curvature), which is
//! also what [`cramer_rao`] evaluates at a known truth.

use super::shift::ShiftableCurve;

/// How the measured values scatter about their expectation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NoiseModel {
    /// Counts: variance equal to the mean.
    Poisson,
    /// Additive Gaussian noise of this standard deviation (the measurement's unit), known exactly
    /// (`sigma_dof` None) or estimated with that many degrees of freedom (then the intervals use
    /// Student's t instead of the normal quantile).
    Gaussian {
        sigma: f64,
        sigma_dof: Option<usize>,
    },
}

/// What the fit may vary and where it looks for the offset.
#[derive(Debug, Clone, PartialEq)]
pub struct FitSettings {
    /// The offsets tried, in bins (positive: the measurement is later than the simulation).
    pub shift_range_bins: (f64, f64),
    /// Scan step of the offset before refinement, bins.
    pub scan_step_bins: f64,
    /// Fit a background floor (otherwise it is held at 0).
    pub fit_background: bool,
}

impl Default for FitSettings {
    fn default() -> Self {
        FitSettings {
            shift_range_bins: (-10.0, 10.0),
            scan_step_bins: 0.25,
            fit_background: true,
        }
    }
}

/// Parameter order in vectors and matrices.
pub const GAIN: usize = 0;
pub const BACKGROUND: usize = 1;
pub const SHIFT: usize = 2;

/// The fitted nuisance parameters, their covariance, and how well the model explains the data.
#[derive(Debug, Clone, PartialEq)]
pub struct NuisanceFit {
    pub gain: f64,
    pub background: f64,
    pub shift_bins: f64,
    /// Inverse Fisher information in the order gain, background, shift (the background's row and
    /// column are zero when it is not fitted).
    pub covariance: [[f64; 3]; 3],
    /// Poisson deviance, or chi-square for Gaussian noise.
    pub goodness: f64,
    /// Degrees of freedom: bins minus fitted parameters.
    pub dof: usize,
    /// The fitted model, bin by bin.
    pub model: Vec<f64>,
    /// Largest over smallest eigenvalue of the correlation form of the Fisher information.
    pub condition_number: f64,
    /// Why the result should be read with care (ill-conditioned, offset at the range's end, ...).
    pub warnings: Vec<String>,
    /// Standard errors per half-width of a 95% interval (see [`NuisanceFit::half_widths_95`]).
    pub quantile_95: f64,
}

impl NuisanceFit {
    /// One standard error of each parameter (gain, background, shift).
    pub fn std_errors(&self) -> [f64; 3] {
        [0, 1, 2].map(|k| self.covariance[k][k].max(0.0).sqrt())
    }

    /// Half-widths of the 95% intervals: 1.96 standard errors, or Student's t quantile when the
    /// noise level was estimated.
    pub fn half_widths_95(&self) -> [f64; 3] {
        self.std_errors().map(|e| e * self.quantile_95)
    }
}

/// The two-sided 95% quantile of Student's t with `dof` degrees of freedom (the normal's 1.96 for
/// None), by the Cornish-Fisher expansion in 1 / dof (within 0.2% of tables from 5 dof up).
pub fn quantile_95(dof: Option<usize>) -> f64 {
    let z = 1.959_963_984_540_054;
    match dof {
        None => z,
        Some(nu) => {
            let nu = nu.max(1) as f64;
            let z3 = z * z * z;
            let z5 = z3 * z * z;
            let z7 = z5 * z * z;
            z + (z3 + z) / (4.0 * nu)
                + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * nu * nu)
                + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * nu * nu * nu)
        }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    #[error(
        "the simulation has {simulated} fine bins, not {per_bin} for each of the {measured} measured bins"
    )]
    LengthMismatch {
        measured: usize,
        simulated: usize,
        per_bin: usize,
    },
    #[error("need at least 4 bins to fit gain, background and offset, got {0}")]
    TooShort(usize),
    #[error("bin {bin}: {what} is {value}, not a finite number{extra}")]
    BadValue {
        bin: usize,
        what: &'static str,
        value: f64,
        extra: &'static str,
    },
    #[error("the simulated curve is zero everywhere: there is nothing to fit a gain or offset to")]
    EmptySimulation,
    #[error("Gaussian noise needs a positive, finite sigma, got {0}")]
    BadSigma(f64),
    #[error("the offset range {0:?} bins is empty or not finite")]
    BadRange((f64, f64)),
}

/// Noise level of a record from a stretch of its baseline (no signal): the standard deviation
/// about the mean after dropping points more than 5 robust sigmas (1.4826 MAD) from the median,
/// so a stray spike does not inflate it while clean noise keeps the full efficiency of the
/// sample standard deviation. Returns the level and its degrees of freedom (points kept - 1),
/// ready for [`NoiseModel::Gaussian`].
pub fn baseline_sigma(baseline: &[f64]) -> Option<(f64, usize)> {
    if baseline.len() < 3 || baseline.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(|a, b| a.total_cmp(b));
        let n = v.len();
        if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        }
    };
    let centre = median(&mut baseline.to_vec());
    let robust =
        1.482_602_218_505_602 * median(&mut baseline.iter().map(|v| (v - centre).abs()).collect());
    let kept: Vec<f64> = baseline
        .iter()
        .copied()
        .filter(|v| robust == 0.0 || (v - centre).abs() <= 5.0 * robust)
        .collect();
    if kept.len() < 3 {
        return None;
    }
    let n = kept.len() as f64;
    let mean = kept.iter().sum::<f64>() / n;
    let sd = (kept.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    Some((sd, kept.len() - 1))
}

/// Smallest expectation a Poisson bin may take, as a fraction of the mean count: keeps the log
/// finite where the model would otherwise predict exactly nothing.
const POISSON_FLOOR: f64 = 1e-12;

/// The negative log-likelihood (up to a data-only constant) of the measurement under `model`.
fn nll(
    measured: &[f64],
    template: &[f64],
    (gain, background): (f64, f64),
    noise: NoiseModel,
    floor: f64,
) -> f64 {
    let model = template.iter().map(|t| gain * t + background);
    match noise {
        NoiseModel::Poisson => measured
            .iter()
            .zip(model)
            .map(|(&h, m)| {
                let m = m.max(floor);
                m - h * m.ln()
            })
            .sum(),
        NoiseModel::Gaussian { sigma, .. } => {
            measured
                .iter()
                .zip(model)
                .map(|(&h, m)| (h - m) * (h - m))
                .sum::<f64>()
                / (2.0 * sigma * sigma)
        }
    }
}

/// Gain and floor of `template` to `measured` by least squares weighted by the Poisson variance
/// (1 / max(h, 1)): one pass, no iteration. The Poisson fit's starting point, and the TMF8820
/// calibration's per-record fit.
pub fn weighted_gain_floor(measured: &[f64], template: &[f64]) -> (f64, f64) {
    let (gain, floor, _) =
        WeightedRegression::of(measured, template, NoiseModel::Poisson).solve(true);
    (gain, floor)
}

/// Gain and background for a fixed template, maximising the likelihood.
fn fit_linear(
    measured: &[f64],
    template: &[f64],
    noise: NoiseModel,
    fit_background: bool,
    floor: f64,
) -> (f64, f64) {
    // Weighted least squares first: the exact answer for Gaussian noise and the Newton start for
    // Poisson.
    let (mut g, mut b, _) = WeightedRegression::of(measured, template, noise).solve(fit_background);
    if let NoiseModel::Gaussian { .. } = noise {
        return (g, b);
    }
    // Poisson: Newton on the deviance in (g, b), starting inside the region where every
    // expectation is positive, halving steps that would leave it or not decrease the objective.
    g = g.max(0.0);
    if fit_background {
        b = b.max(floor);
    }
    // The objective at (g, b), None where an expectation would be negative (or zero with a
    // count in the bin).
    let objective = |g: f64, b: f64| -> Option<f64> {
        let feasible = template.iter().zip(measured).all(|(&t, &h)| {
            let m = g * t + b;
            m > 0.0 || m == 0.0 && h == 0.0
        });
        feasible.then(|| nll(measured, template, (g, b), noise, floor))
    };
    let Some(mut current) = objective(g, b) else {
        return (g, b);
    };
    for _ in 0..100 {
        let (mut gg, mut gb, mut hgg, mut hgb, mut hbb) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (&t, &h) in template.iter().zip(measured) {
            let m = (g * t + b).max(floor);
            let r = 1.0 - h / m;
            let c = h / (m * m);
            gg += r * t;
            gb += r;
            hgg += c * t * t;
            hgb += c * t;
            hbb += c;
        }
        let (dg, db) = if fit_background {
            let det = hgg * hbb - hgb * hgb;
            if det.abs() <= 1e-300 {
                break;
            }
            (-(hbb * gg - hgb * gb) / det, -(hgg * gb - hgb * gg) / det)
        } else {
            if hgg <= 0.0 {
                break;
            }
            (-gg / hgg, 0.0)
        };
        let mut step = 1.0;
        let mut improved = false;
        while step > 1e-6 {
            let (ng, nb) = (g + step * dg, b + step * db);
            if ng >= 0.0
                && let Some(value) = objective(ng, nb)
                && value <= current
            {
                let done = (current - value).abs() <= 1e-12 * current.abs().max(1.0);
                (g, b, current) = (ng, nb, value);
                improved = !done;
                break;
            }
            step *= 0.5;
        }
        if !improved {
            break;
        }
    }
    (g, b)
}

/// Weighted sums for the regression of a measurement h on a template t (and a constant), with
/// weights 1 / max(h, 1) for counts (the Poisson variance, floored) and 1 for Gaussian noise.
struct WeightedRegression {
    stt: f64,
    st: f64,
    s1: f64,
    sth: f64,
    sh: f64,
    shh: f64,
}

impl WeightedRegression {
    fn of(measured: &[f64], template: &[f64], noise: NoiseModel) -> Self {
        let mut r = WeightedRegression {
            stt: 0.0,
            st: 0.0,
            s1: 0.0,
            sth: 0.0,
            sh: 0.0,
            shh: 0.0,
        };
        for (&t, &h) in template.iter().zip(measured) {
            let w = match noise {
                NoiseModel::Poisson => 1.0 / h.max(1.0),
                NoiseModel::Gaussian { .. } => 1.0,
            };
            r.stt += w * t * t;
            r.st += w * t;
            r.s1 += w;
            r.sth += w * t * h;
            r.sh += w * h;
            r.shh += w * h * h;
        }
        r
    }

    /// The best gain and background (background 0 when not fitted) and the weighted residual
    /// sum of squares they leave.
    fn solve(&self, fit_background: bool) -> (f64, f64, f64) {
        let r = self;
        if fit_background {
            let det = r.stt * r.s1 - r.st * r.st;
            if det.abs() <= 1e-300 {
                let b = r.sh / r.s1;
                return (0.0, b, r.shh - b * r.sh);
            }
            let g = (r.sth * r.s1 - r.st * r.sh) / det;
            let b = (r.stt * r.sh - r.st * r.sth) / det;
            (g, b, r.shh - g * r.sth - b * r.sh)
        } else if r.stt > 0.0 {
            let g = r.sth / r.stt;
            (g, 0.0, r.shh - g * r.sth)
        } else {
            (0.0, 0.0, r.shh)
        }
    }
}

/// The weighted least-squares misfit of the best (g, b) for a template: cheap (one pass, no
/// iteration), used to scan for the offset's basin before the likelihood itself is refined.
fn scan_misfit(measured: &[f64], template: &[f64], noise: NoiseModel, fit_background: bool) -> f64 {
    WeightedRegression::of(measured, template, noise)
        .solve(fit_background)
        .2
}

/// The Fisher information of (gain, background, shift) for the model g x t(s) + b, given the
/// template t and its shift derivative, at expectations `model`.
fn fisher(
    template: &[f64],
    derivative: &[f64],
    gain: f64,
    model: &[f64],
    noise: NoiseModel,
    floor: f64,
) -> [[f64; 3]; 3] {
    let mut f = [[0.0; 3]; 3];
    for i in 0..template.len() {
        let w = match noise {
            NoiseModel::Poisson => 1.0 / model[i].max(floor),
            NoiseModel::Gaussian { sigma, .. } => 1.0 / (sigma * sigma),
        };
        let grad = [template[i], 1.0, gain * derivative[i]];
        for a in 0..3 {
            for b in 0..3 {
                f[a][b] += w * grad[a] * grad[b];
            }
        }
    }
    f
}

/// Inverse of a symmetric positive-definite matrix restricted to the parameters in `active`
/// (the others get zero rows and columns), with the condition number of its correlation form.
fn invert(f: &[[f64; 3]; 3], active: &[usize]) -> Option<([[f64; 3]; 3], f64)> {
    let n = active.len();
    // Correlation form: scale by 1 / sqrt(diagonal) so units do not enter the condition number.
    let scale: Vec<f64> = active.iter().map(|&k| f[k][k].sqrt()).collect();
    if scale.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return None;
    }
    let mut m = vec![vec![0.0; n]; n];
    for (a, &ka) in active.iter().enumerate() {
        for (b, &kb) in active.iter().enumerate() {
            m[a][b] = f[ka][kb] / (scale[a] * scale[b]);
        }
    }
    // Cholesky of the correlation matrix.
    let mut l = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            if i == j {
                let d = m[i][i] - s;
                if d <= 0.0 {
                    return None;
                }
                l[i][i] = d.sqrt();
            } else {
                l[i][j] = (m[i][j] - s) / l[j][j];
            }
        }
    }
    // Inverse column by column: solve L L^T x = e_k.
    let mut inv = vec![vec![0.0; n]; n];
    for k in 0..n {
        let mut y = vec![0.0; n];
        for i in 0..n {
            let s: f64 = (0..i).map(|j| l[i][j] * y[j]).sum();
            y[i] = (if i == k { 1.0 } else { 0.0 } - s) / l[i][i];
        }
        let mut x = vec![0.0; n];
        for i in (0..n).rev() {
            let s: f64 = (i + 1..n).map(|j| l[j][i] * x[j]).sum();
            x[i] = (y[i] - s) / l[i][i];
        }
        for i in 0..n {
            inv[i][k] = x[i];
        }
    }
    let eigen = super::eigen::symmetric_eigen(m).0;
    let (smallest, largest) = eigen.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &e| {
        (lo.min(e), hi.max(e))
    });
    let condition = largest / smallest;
    let mut out = [[0.0; 3]; 3];
    for (a, &ka) in active.iter().enumerate() {
        for (b, &kb) in active.iter().enumerate() {
            out[ka][kb] = inv[a][b] / (scale[a] * scale[b]);
        }
    }
    Some((out, condition))
}

/// Fewer standard errors of gain than this: the record shows no signal to fit.
pub const SIGNIFICANT_SIGMAS: f64 = 5.0;
/// An offset uncertain by more than this many bins is reported as not determined.
pub const UNDETERMINED_SHIFT_BINS: f64 = 1.0;

/// A condition number beyond which the parameters cannot be told apart by this record.
pub const ILL_CONDITIONED: f64 = 1e8;

fn validate(
    measured: &[f64],
    simulated: &[f64],
    per_bin: usize,
    noise: NoiseModel,
    settings: &FitSettings,
) -> Result<(), FitError> {
    if per_bin == 0 || measured.len().checked_mul(per_bin) != Some(simulated.len()) {
        return Err(FitError::LengthMismatch {
            measured: measured.len(),
            simulated: simulated.len(),
            per_bin,
        });
    }
    if measured.len() < 4 {
        return Err(FitError::TooShort(measured.len()));
    }
    let poisson = matches!(noise, NoiseModel::Poisson);
    for (bin, &h) in measured.iter().enumerate() {
        if !h.is_finite() || poisson && h < 0.0 {
            return Err(FitError::BadValue {
                bin,
                what: "the measured value",
                value: h,
                extra: if poisson { " of counts >= 0" } else { "" },
            });
        }
    }
    for (fine, &t) in simulated.iter().enumerate() {
        if !t.is_finite() {
            return Err(FitError::BadValue {
                bin: fine / per_bin,
                what: "the simulated value",
                value: t,
                extra: "",
            });
        }
    }
    if simulated.iter().all(|&t| t == 0.0) {
        return Err(FitError::EmptySimulation);
    }
    if let NoiseModel::Gaussian { sigma, .. } = noise
        && !(sigma.is_finite() && sigma > 0.0)
    {
        return Err(FitError::BadSigma(sigma));
    }
    let (lo, hi) = settings.shift_range_bins;
    if !(lo.is_finite() && hi.is_finite() && lo < hi && settings.scan_step_bins > 0.0) {
        return Err(FitError::BadRange(settings.shift_range_bins));
    }
    Ok(())
}

/// Fit gain, background and offset of `simulated` (noise-free, on `per_bin` fine bins to each
/// measured bin) to `measured`.
pub fn fit_nuisance(
    measured: &[f64],
    simulated: &[f64],
    per_bin: usize,
    noise: NoiseModel,
    settings: &FitSettings,
) -> Result<NuisanceFit, FitError> {
    validate(measured, simulated, per_bin, noise, settings)?;
    let n = measured.len();
    let mean = measured.iter().sum::<f64>() / n as f64;
    let floor = POISSON_FLOOR * mean.abs().max(1.0);
    let curve = ShiftableCurve::new(simulated, per_bin);
    let (mut template, mut derivative) = (vec![0.0; n], vec![0.0; n]);
    let profile = |s: f64, template: &mut [f64], derivative: &mut [f64]| -> (f64, f64, f64) {
        curve.shifted(s, template, derivative);
        let (g, b) = fit_linear(measured, template, noise, settings.fit_background, floor);
        (nll(measured, template, (g, b), noise, floor), g, b)
    };
    // Scan the weighted least-squares misfit (cheap) for the basin, then a golden-section search
    // of the likelihood's profile in the best step's neighbourhood (the profile is smooth but can
    // have several minima a few bins apart: the scan picks the deepest).
    let (lo, hi) = settings.shift_range_bins;
    let steps = ((hi - lo) / settings.scan_step_bins).ceil().max(1.0) as usize;
    let mut best = (f64::INFINITY, lo);
    for k in 0..=steps {
        let s = (lo + k as f64 * settings.scan_step_bins).min(hi);
        curve.shifted(s, &mut template, &mut derivative);
        let value = scan_misfit(measured, &template, noise, settings.fit_background);
        if value < best.0 {
            best = (value, s);
        }
    }
    let ratio = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (
        (best.1 - settings.scan_step_bins).max(lo),
        (best.1 + settings.scan_step_bins).min(hi),
    );
    let mut c = b - ratio * (b - a);
    let mut d = a + ratio * (b - a);
    let mut fc = profile(c, &mut template, &mut derivative).0;
    let mut fd = profile(d, &mut template, &mut derivative).0;
    // 1e-6 bins: far below any offset's uncertainty (the Cramer-Rao sd of a 5000-count record is
    // ~0.03 bins) and below the interpolation's own error.
    while b - a > 1e-6 {
        if fc < fd {
            (b, d, fd) = (d, c, fc);
            c = b - ratio * (b - a);
            fc = profile(c, &mut template, &mut derivative).0;
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + ratio * (b - a);
            fd = profile(d, &mut template, &mut derivative).0;
        }
    }
    let shift = 0.5 * (a + b);
    let (_, gain, background) = profile(shift, &mut template, &mut derivative);
    let model: Vec<f64> = template.iter().map(|t| gain * t + background).collect();

    let goodness = match noise {
        NoiseModel::Poisson => {
            2.0 * measured
                .iter()
                .zip(&model)
                .map(|(&h, &m)| {
                    let m = m.max(floor);
                    let log_term = if h > 0.0 { h * (h / m).ln() } else { 0.0 };
                    log_term - (h - m)
                })
                .sum::<f64>()
        }
        NoiseModel::Gaussian { sigma, .. } => {
            measured
                .iter()
                .zip(&model)
                .map(|(&h, &m)| (h - m) * (h - m))
                .sum::<f64>()
                / (sigma * sigma)
        }
    };
    let active: Vec<usize> = if settings.fit_background {
        vec![GAIN, BACKGROUND, SHIFT]
    } else {
        vec![GAIN, SHIFT]
    };
    let info = fisher(&template, &derivative, gain, &model, noise, floor);
    let mut warnings = Vec::new();
    let (covariance, condition_number) = match invert(&info, &active) {
        Some(x) => x,
        None => {
            warnings.push(
                "the Fisher information is singular: this record cannot tell the parameters apart \
                 (no signal, or the signal does not change with the offset)"
                    .to_string(),
            );
            ([[f64::NAN; 3]; 3], f64::INFINITY)
        }
    };
    if condition_number.is_finite() && condition_number > ILL_CONDITIONED {
        warnings.push(format!(
            "ill-conditioned fit (condition number {condition_number:.1e}): the parameters trade \
             against each other and their uncertainties are large"
        ));
    }
    let edge = 1e-6 * (hi - lo);
    if shift - lo < edge || hi - shift < edge {
        warnings.push(format!(
            "the offset {shift:.4} bins is at the end of the searched range {lo}..{hi} bins: widen it"
        ));
    }
    if gain <= 0.0 {
        warnings.push(
            "the fitted gain is not positive: the simulation does not explain the signal".into(),
        );
    }
    // A likelihood can fit a record perfectly at a wrong offset when the signal is lost in the
    // floor or only its exponential tail is seen (gain and offset then trade); the correlation
    // form's condition number need not show it, the standard errors do.
    let se_gain = covariance[GAIN][GAIN].max(0.0).sqrt();
    let se_shift = covariance[SHIFT][SHIFT].max(0.0).sqrt();
    if gain > 0.0 && se_gain.is_finite() && gain < SIGNIFICANT_SIGMAS * se_gain {
        warnings.push(format!(
            "the signal is not significant in this record: gain {gain:.4e} +- {se_gain:.2e} \
             (below {SIGNIFICANT_SIGMAS} standard errors), so the offset and shape are not \
             determined"
        ));
    }
    if se_shift.is_finite() && se_shift > UNDETERMINED_SHIFT_BINS {
        warnings.push(format!(
            "the offset is not determined by this record: {shift:.3} +- {se_shift:.2} bins"
        ));
    }
    Ok(NuisanceFit {
        gain,
        background,
        shift_bins: shift,
        covariance,
        goodness,
        dof: n.saturating_sub(active.len()),
        model,
        condition_number,
        warnings,
        quantile_95: quantile_95(match noise {
            NoiseModel::Poisson => None,
            NoiseModel::Gaussian { sigma_dof, .. } => sigma_dof,
        }),
    })
}

/// The Cramer-Rao bound (inverse Fisher information) of (gain, background, shift) at known true
/// values: the smallest covariance any unbiased estimator can reach for this record's noise.
pub fn cramer_rao(
    simulated: &[f64],
    per_bin: usize,
    gain: f64,
    background: f64,
    shift_bins: f64,
    noise: NoiseModel,
    fit_background: bool,
) -> Option<[[f64; 3]; 3]> {
    let curve = ShiftableCurve::new(simulated, per_bin);
    let n = curve.len();
    let (mut template, mut derivative) = (vec![0.0; n], vec![0.0; n]);
    curve.shifted(shift_bins, &mut template, &mut derivative);
    let model: Vec<f64> = template.iter().map(|t| gain * t + background).collect();
    let floor = POISSON_FLOOR * (model.iter().sum::<f64>() / n.max(1) as f64).max(1.0);
    let info = fisher(&template, &derivative, gain, &model, noise, floor);
    let active: Vec<usize> = if fit_background {
        vec![GAIN, BACKGROUND, SHIFT]
    } else {
        vec![GAIN, SHIFT]
    };
    invert(&info, &active).map(|(c, _)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_t_quantile_matches_tables() {
        // Two-sided 95% points of Student's t from standard tables.
        for (dof, table) in [(5, 2.570_6), (10, 2.228_1), (29, 2.045_2), (100, 1.984_0)] {
            let q = quantile_95(Some(dof));
            assert!(
                (q / table - 1.0).abs() < 2e-3,
                "{dof} dof: {q} against {table}"
            );
        }
        assert!((quantile_95(None) - 1.959_964).abs() < 1e-6);
    }

    #[test]
    fn the_inverse_is_an_inverse() {
        let f = [[4.0, 1.2, -0.7], [1.2, 3.0, 0.4], [-0.7, 0.4, 2.0]];
        let (inv, condition) = invert(&f, &[0, 1, 2]).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let p: f64 = (0..3).map(|k| f[i][k] * inv[k][j]).sum();
                assert!((p - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
        assert!(condition > 1.0 && condition < 10.0, "{condition}");
    }
}
