//! Time to reach an error: from a method's (wall seconds, error) runs at increasing effort, the
//! wall time at which its error first falls to a target, interpolated on log-log axes between
//! the last run above the target and the first run at or below it.

/// How a method fared against an error target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeToError {
    /// Reached: the interpolated wall time, and the measured time of the first run that did.
    Reached {
        interpolated_s: f64,
        first_run_s: f64,
    },
    /// Not reached by any run: the smallest error seen and the time of that run.
    NotReached { best_error: f64, at_s: f64 },
}

/// `runs` in order of increasing effort, each (wall seconds, error).
pub fn time_to_error(runs: &[(f64, f64)], target: f64) -> Option<TimeToError> {
    let first = runs.iter().position(|&(_, e)| e <= target);
    match first {
        Some(0) => Some(TimeToError::Reached {
            interpolated_s: runs[0].0,
            first_run_s: runs[0].0,
        }),
        Some(i) => {
            let ((t0, e0), (t1, e1)) = (runs[i - 1], runs[i]);
            let valid = t0 > 0.0 && t1 > 0.0 && e0 > 0.0 && e1 > 0.0 && e0 != e1;
            let interpolated_s = if valid {
                // log t linear in log e between the two runs.
                let f = (target.ln() - e0.ln()) / (e1.ln() - e0.ln());
                (t0.ln() + f * (t1.ln() - t0.ln())).exp()
            } else {
                t1
            };
            Some(TimeToError::Reached {
                interpolated_s,
                first_run_s: t1,
            })
        }
        None => runs
            .iter()
            .copied()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(at_s, best_error)| TimeToError::NotReached { best_error, at_s }),
    }
}

impl std::fmt::Display for TimeToError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            TimeToError::Reached {
                interpolated_s,
                first_run_s,
            } => write!(
                f,
                "{interpolated_s:.3e} s (interpolated; first run below: {first_run_s:.3e} s)"
            ),
            TimeToError::NotReached { best_error, at_s } => {
                write!(f, "not reached (best {best_error:.3e} at {at_s:.3e} s)")
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_on_log_log_axes_between_the_runs_around_the_target() {
        // Error falling as 1/sqrt(t): 1e-2 at 1 s, 1e-3 at 100 s; 3.16e-3 lies at 10 s.
        let runs = [(0.01, 1e-1), (1.0, 1e-2), (100.0, 1e-3)];
        let Some(TimeToError::Reached {
            interpolated_s,
            first_run_s,
        }) = time_to_error(&runs, 10f64.powf(-2.5))
        else {
            panic!("reached")
        };
        assert!((interpolated_s - 10.0).abs() < 1e-9, "{interpolated_s}");
        assert_eq!(first_run_s, 100.0);
        assert_eq!(
            time_to_error(&runs, 1e-4),
            Some(TimeToError::NotReached {
                best_error: 1e-3,
                at_s: 100.0
            })
        );
        assert_eq!(
            time_to_error(&runs, 0.5),
            Some(TimeToError::Reached {
                interpolated_s: 0.01,
                first_run_s: 0.01
            })
        );
        assert_eq!(time_to_error(&[], 0.5), None);
    }
}
