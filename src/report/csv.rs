//! `cells.csv` (one row per cell), `summary.csv` (one row per variant,
//! layout, agent and θ) and, with `[costs]`, `costs.csv` (one row per
//! variant, layout and agent). Floats have six decimals; undefined values
//! are empty fields.

use crate::decision::MeanFigure;
use crate::metrics::Metric;
use crate::report::analysis::{Analysis, ConfigAnalysis, VariantAnalysis};
use crate::report::costs::{cheapest, CostRow};
use crate::report::format::csv_float;

/// Statistics `summary.csv` gives for every metric, as column suffixes.
/// `estimate` is the figure the interval is of (a rate, pooled ratio or
/// mean); `mean` is the mean of the per-shift values.
const STATISTICS: [&str; 7] = ["estimate", "mean", "std", "se", "cv_pct", "ci_lo", "ci_hi"];

/// Keys of a configuration: variant, stage (`tuning`, `deployed` or
/// `population`), layout, containers, agent, theta.
const CONFIG_COLUMNS: [&str; 6] = ["variant", "stage", "layout", "containers", "agent", "theta"];

fn config_fields(variant: &VariantAnalysis, config: &ConfigAnalysis) -> Vec<String> {
    vec![
        variant.name.clone(),
        config.answer.map_or("tuning", |a| a.name()).to_string(),
        config.layout.clone(),
        config.containers.to_string(),
        config.agent.to_string(),
        config.theta.map_or_else(String::new, |t| t.to_string()),
    ]
}

fn configs(analysis: &Analysis) -> impl Iterator<Item = (&VariantAnalysis, &ConfigAnalysis)> {
    analysis
        .variants
        .iter()
        .flat_map(|variant| variant.configs.iter().map(move |config| (variant, config)))
}

/// Cell keys, rollouts and the mean of every metric over the rollouts.
pub(crate) fn cells(analysis: &Analysis) -> String {
    let header = CONFIG_COLUMNS
        .iter()
        .chain(&["seed", "rollouts"])
        .map(|s| s.to_string())
        .chain(Metric::ALL.iter().map(|m| m.name().to_string()));
    let rows = configs(analysis).flat_map(|(variant, config)| {
        config.cells.iter().map(move |cell| {
            let mut fields = config_fields(variant, config);
            fields.push(cell.seed.to_string());
            fields.push(cell.rollouts.to_string());
            fields.extend(cell.metrics.iter().map(|s| csv_float(s.mean)));
            fields
        })
    });
    document(header.collect(), rows)
}

/// Per configuration: episodes, θ\* flags and every metric's statistics.
pub(crate) fn summary(analysis: &Analysis) -> String {
    let header = CONFIG_COLUMNS
        .iter()
        .chain(&["episodes", "theta_star", "protocol_theta_star"])
        .map(|s| s.to_string())
        .chain(Metric::ALL.iter().flat_map(|m| {
            STATISTICS
                .iter()
                .map(move |statistic| format!("{}_{statistic}", m.name()))
        }));
    let rows = configs(analysis).map(|(variant, config)| {
        let mut fields = config_fields(variant, config);
        fields.push(config.episodes.to_string());
        fields.push(config.theta_star.to_string());
        fields.push(config.protocol_theta_star.to_string());
        for metric in &config.metrics {
            let s = &metric.summary;
            fields.extend(
                [
                    metric.estimate,
                    s.mean,
                    s.std,
                    s.se,
                    s.cv_pct,
                    metric.ci.lo,
                    metric.ci.hi,
                ]
                .map(csv_float),
            );
        }
        fields
    });
    document(header.collect(), rows)
}

/// Per variant, agent, layout and inflow multiplier tried: the verdict of
/// the controller to install there, and the layout's bracket of the limit.
pub(crate) fn headroom(analysis: &Analysis) -> String {
    let header = [
        "variant",
        "agent",
        "layout",
        "containers",
        "presses",
        "multiplier",
        "verdict",
        "shifts",
        "deciding_targets",
        "holds",
        "fails",
        "search_finished",
    ]
    .map(String::from)
    .to_vec();
    let optional = |k: Option<f64>| k.map_or_else(String::new, csv_float);
    let rows = analysis.variants.iter().flat_map(|variant| {
        variant.headroom.iter().flat_map(move |row| {
            row.tried.iter().map(move |point| {
                vec![
                    variant.name.clone(),
                    row.agent.to_string(),
                    row.layout.clone(),
                    row.containers.to_string(),
                    row.presses.to_string(),
                    csv_float(point.multiplier),
                    point.verdict.name().to_string(),
                    point.shifts.to_string(),
                    point
                        .deciding
                        .iter()
                        .map(|t| t.name())
                        .collect::<Vec<_>>()
                        .join(" "),
                    optional(row.holds),
                    optional(row.fails),
                    (!row.searching).to_string(),
                ]
            })
        })
    });
    document(header, rows)
}

/// Per variant, layout and agent: the deployed policy's cost per shift and
/// per year with their intervals, whether the layout meets every target,
/// and whether it is the cheapest doing so for its agent and over all.
pub(crate) fn costs(analysis: &Analysis) -> String {
    let header = [
        "variant",
        "layout",
        "containers",
        "presses",
        "agent",
        "shifts",
        "verdict",
        "meets_targets",
        "fixed_per_shift",
        "cost_per_shift",
        "cost_per_shift_ci_lo",
        "cost_per_shift_ci_hi",
        "cost_per_year",
        "cost_per_year_ci_lo",
        "cost_per_year_ci_hi",
        "cheapest_for_agent",
        "cheapest_overall",
    ]
    .map(String::from)
    .to_vec();
    let rows = analysis.variants.iter().flat_map(|variant| {
        let overall = cheapest(&variant.costs, None);
        variant.costs.iter().map(move |row| {
            let figure = &row.figure;
            let year = |part: fn(&MeanFigure) -> f64| {
                figure
                    .per_year
                    .as_ref()
                    .map_or_else(String::new, |y| csv_float(part(y)))
            };
            let is = |chosen: Option<&CostRow>| chosen.is_some_and(|c| std::ptr::eq(c, row));
            vec![
                variant.name.clone(),
                row.layout.clone(),
                row.containers.to_string(),
                row.presses.to_string(),
                row.agent.to_string(),
                row.shifts.to_string(),
                row.verdict.name().to_string(),
                row.meets_targets().to_string(),
                csv_float(figure.fixed_per_shift),
                csv_float(figure.per_shift.estimate),
                csv_float(figure.per_shift.ci.lo),
                csv_float(figure.per_shift.ci.hi),
                year(|y| y.estimate),
                year(|y| y.ci.lo),
                year(|y| y.ci.hi),
                is(cheapest(&variant.costs, Some(row.agent))).to_string(),
                is(overall).to_string(),
            ]
        })
    });
    document(header, rows)
}

pub(crate) fn document(header: Vec<String>, rows: impl Iterator<Item = Vec<String>>) -> String {
    std::iter::once(header)
        .chain(rows)
        .map(|fields| {
            let mut line = fields
                .iter()
                .map(|f| quote(f))
                .collect::<Vec<_>>()
                .join(",");
            line.push('\n');
            line
        })
        .collect()
}

/// RFC 4180: a field with a comma, quote or line break is quoted.
fn quote(field: &str) -> String {
    if field.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", field.replace('"', "\"\""))
    } else {
        field.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_with_separators_are_quoted() {
        assert_eq!(quote("plain"), "plain");
        assert_eq!(quote("a,b"), "\"a,b\"");
        assert_eq!(quote("say \"hi\""), "\"say \"\"hi\"\"\"");
    }
}
