//! Each press's time within the shift, for layouts of several presses: the
//! `busy_hours`, `free_hours` and `utilisation` metrics are means over the
//! presses, which hide one press doing the work while another waits.

use crate::decision::{mean_figure, MeanFigure};
use crate::metrics::Metric;
use crate::report::analysis::VariantAnalysis;
use crate::report::format;
use crate::report::tables::Table;
use crate::sim::{hours, SECONDS_PER_HOUR};
use crate::sweep::EpisodeRecord;

/// One press's hours over a configuration's shifts: busy and free add up
/// to the shift, and utilisation is the busy share, as the metrics of the
/// same names are for the mean press.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PressTime {
    pub busy_hours: MeanFigure,
    pub free_hours: MeanFigure,
    pub utilisation: MeanFigure,
}

/// Every press's time over `episodes` (one configuration's shifts, of
/// `step_seconds` each step); empty for a layout of one press, whose time
/// the metrics already give.
pub(crate) fn press_times(episodes: &[&EpisodeRecord], step_seconds: f64) -> Vec<PressTime> {
    let presses = episodes
        .first()
        .map_or(0, |e| e.busy_seconds_per_press.len());
    if presses < 2 {
        return Vec::new();
    }
    (0..presses)
        .map(|press| {
            // (busy, shift) hours of each shift; an overflow ends a shift early.
            let shifts: Vec<(f64, f64)> = episodes
                .iter()
                .map(|e| {
                    let busy = e.busy_seconds_per_press[press] / SECONDS_PER_HOUR;
                    (busy, hours(e.metric(Metric::Steps), step_seconds))
                })
                .collect();
            let of = |value: fn((f64, f64)) -> f64| {
                mean_figure(&shifts.iter().map(|&s| value(s)).collect::<Vec<_>>())
            };
            PressTime {
                busy_hours: of(|(busy, _)| busy),
                free_hours: of(|(busy, shift)| shift - busy),
                utilisation: of(|(busy, shift)| 100.0 * busy / shift),
            }
        })
        .collect()
}

/// Per layout of several presses, deployed policy and press: busy and
/// free hours and utilisation with their intervals.
pub(crate) fn table(variant: &VariantAnalysis) -> Option<Table> {
    let rows: Vec<Vec<String>> = variant
        .deployed_configs()
        .flat_map(|config| {
            config.press_times.iter().enumerate().map(|(press, time)| {
                let cell = |metric: Metric, figure: &MeanFigure| {
                    format::mean_ci(metric, figure.estimate, &figure.ci)
                };
                vec![
                    config.layout.clone(),
                    config.agent.to_string(),
                    config.episodes.to_string(),
                    (press + 1).to_string(),
                    cell(Metric::BusyHours, &time.busy_hours),
                    cell(Metric::FreeHours, &time.free_hours),
                    cell(Metric::Utilisation, &time.utilisation),
                ]
            })
        })
        .collect();
    Table::new(
        [
            "layout",
            "agent",
            "shifts",
            "press",
            "busy\n(hours)",
            "free\n(hours)",
            "utilisation\n(%)",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    )
}
