//! Held-out checks of the sweep calibration: fit the global timing (bin width, zone offsets) on
//! one part of the records and score only the others, so the agreement figures are not judged on
//! the records that were fitted.

use super::dataset::{Record, ZONES};
use super::fit::{Calibration, Model, Preparation, Score, calibrate_on, score};

/// How a sweep's calibration records are divided into a fitting part and a scored part.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Split {
    /// Records sorted by distance; every other one (ranks 0, 2, 4, ...) fits, the rest are scored.
    Alternate,
    /// Records at or below `fit_max_m` fit; those beyond are scored (extrapolation in distance).
    NearFitsFar { fit_max_m: f64 },
}

/// The fitted and the scored records of `records` under `split`.
pub fn divide<'a>(records: &[&'a Record], split: Split) -> (Vec<&'a Record>, Vec<&'a Record>) {
    let mut sorted: Vec<&Record> = records.to_vec();
    sorted.sort_by(|a, b| a.distance_m.total_cmp(&b.distance_m));
    match split {
        Split::Alternate => {
            let (fit, scored): (Vec<_>, Vec<_>) = sorted
                .iter()
                .enumerate()
                .partition(|(rank, _)| rank % 2 == 0);
            (
                fit.into_iter().map(|(_, r)| *r).collect(),
                scored.into_iter().map(|(_, r)| *r).collect(),
            )
        }
        Split::NearFitsFar { fit_max_m } => sorted
            .into_iter()
            .partition(|r| r.distance_m <= fit_max_m + 1e-9),
    }
}

/// Fit on one part and score every zone of the other part (raw histograms).
pub fn held_out_scores(
    model: &Model,
    records: &[&Record],
    split: Split,
    width_range_s: (f64, f64),
) -> (Calibration, Vec<Score>, usize) {
    let (fit, scored) = divide(records, split);
    let cal = calibrate_on(model, &fit, width_range_s);
    let scores = scored
        .iter()
        .flat_map(|r| {
            (0..ZONES)
                .filter_map(|z| score(model, r, z, &cal, Preparation::Raw))
                .collect::<Vec<_>>()
        })
        .collect();
    (cal, scores, fit.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(distance_m: f64) -> Record {
        Record {
            distance_m,
            hists: Vec::new(),
            reference: Vec::new(),
        }
    }

    #[test]
    fn alternate_split_takes_every_other_record_by_distance() {
        let owned: Vec<Record> = [0.3, 0.1, 0.4, 0.2, 0.5].map(record).into();
        let refs: Vec<&Record> = owned.iter().collect();
        let (fit, scored) = divide(&refs, Split::Alternate);
        let d = |v: &[&Record]| v.iter().map(|r| r.distance_m).collect::<Vec<_>>();
        assert_eq!(d(&fit), vec![0.1, 0.3, 0.5]);
        assert_eq!(d(&scored), vec![0.2, 0.4]);
    }

    #[test]
    fn near_fits_far_split_is_by_distance() {
        let owned: Vec<Record> = [0.3, 0.1, 0.25, 0.2].map(record).into();
        let refs: Vec<&Record> = owned.iter().collect();
        let (fit, scored) = divide(&refs, Split::NearFitsFar { fit_max_m: 0.25 });
        assert_eq!(fit.len(), 3);
        assert_eq!(
            scored.iter().map(|r| r.distance_m).collect::<Vec<_>>(),
            vec![0.3]
        );
    }
}
