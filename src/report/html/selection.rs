//! Which records get their curves drawn. A few records are all drawn; a long sweep (121
//! records of 9 zones would be 1089 panels) shows the first, middle and last in sweep order and
//! the worst by peak error and by correlation, each with the reason it was chosen, so the page
//! stays readable and small while report.json keeps every curve.

use super::format::significant;
use super::tables::signed;
use crate::compare::report::CompareReport;

/// Up to this many records, every record's curves are drawn.
pub const ALL_DRAWN_UP_TO: usize = 6;

/// A record whose curves are drawn, and why it was chosen (empty when every record is drawn).
#[derive(Debug, Clone, PartialEq)]
pub struct Drawn {
    pub index: usize,
    pub reasons: Vec<String>,
}

/// The value of the swept parameter for record `index`: from its own parameters, else from its
/// sweep rows; None outside a sweep or when neither has it.
pub fn swept_value(report: &CompareReport, index: usize) -> Option<f64> {
    let sweep = report.sweep.as_ref()?;
    let record = &report.records[index];
    record
        .parameters
        .get(&sweep.parameter)
        .copied()
        .or_else(|| {
            sweep
                .rows
                .iter()
                .find(|r| r.record == record.label)
                .map(|r| r.value)
        })
        .filter(|v| v.is_finite())
}

/// Record indices in sweep order (by the swept value where every record has one, else as
/// listed).
pub fn sweep_order(report: &CompareReport) -> Vec<usize> {
    let mut order: Vec<usize> = (0..report.records.len()).collect();
    let values: Option<Vec<f64>> = order.iter().map(|&i| swept_value(report, i)).collect();
    if let Some(values) = values {
        order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    }
    order
}

/// The record and channel with the most extreme finite value of `key` (`larger_is_worse`
/// picks the maximum, else the minimum), and that value.
fn worst_by(
    report: &CompareReport,
    key: impl Fn(&crate::compare::report::ChannelMetrics) -> f64,
    larger_is_worse: bool,
) -> Option<(usize, String, f64)> {
    let mut worst: Option<(usize, String, f64)> = None;
    for (i, record) in report.records.iter().enumerate() {
        for channel in &record.channels {
            let v = key(&channel.metrics);
            if !v.is_finite() {
                continue;
            }
            let better = match &worst {
                None => true,
                Some((_, _, w)) => (larger_is_worse && v > *w) || (!larger_is_worse && v < *w),
            };
            if better {
                worst = Some((i, channel.name.clone(), v));
            }
        }
    }
    worst
}

/// The records to draw, in sweep order, with their reasons.
pub fn records_to_draw(report: &CompareReport) -> Vec<Drawn> {
    let order = sweep_order(report);
    if order.len() <= ALL_DRAWN_UP_TO {
        return order
            .into_iter()
            .map(|index| Drawn {
                index,
                reasons: Vec::new(),
            })
            .collect();
    }
    let mut picks: Vec<(usize, String)> = vec![
        (order[0], "first".into()),
        (order[order.len() / 2], "middle".into()),
        (order[order.len() - 1], "last".into()),
    ];
    if let Some((i, channel, v)) = worst_by(report, |m| m.peak_error_bins.abs(), true) {
        let signed_error = report.records[i]
            .channels
            .iter()
            .find(|c| c.name == channel)
            .map(|c| c.metrics.peak_error_bins)
            .unwrap_or(v);
        picks.push((
            i,
            format!(
                "largest |peak error|, {} bins in {channel}",
                signed(signed_error, 3)
            ),
        ));
    }
    if let Some((i, channel, v)) = worst_by(report, |m| m.pearson_r, false) {
        picks.push((
            i,
            format!("lowest Pearson r, {} in {channel}", significant(v, 5)),
        ));
    }
    let mut drawn: Vec<Drawn> = Vec::new();
    for (index, reason) in picks {
        match drawn.iter_mut().find(|d| d.index == index) {
            Some(d) => d.reasons.push(reason),
            None => drawn.push(Drawn {
                index,
                reasons: vec![reason],
            }),
        }
    }
    let position = |i: usize| order.iter().position(|&o| o == i).unwrap_or(usize::MAX);
    drawn.sort_by_key(|d| position(d.index));
    drawn
}
