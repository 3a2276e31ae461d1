//! The fit report's charts: per container, its standardised increments
//! against the standard normal the fit assumes, and its press times
//! against the fitted line.

use super::RosterFit;
use crate::render::chart::{panel_grid, LineSeries, Panel};

/// Histogram bins of the standardised increments over [-4, 4].
const BINS: usize = 32;
/// Bins of bales in the press chart.
const PRESS_BINS: usize = 8;

/// Columns of panels, so a dozen containers stay legible.
fn columns(panels: usize) -> usize {
    panels.clamp(1, 3)
}

pub fn increments_svg(fit: &RosterFit) -> anyhow::Result<String> {
    let width = 8.0 / BINS as f64;
    let normal: Vec<(f64, f64)> = (0..=80)
        .map(|i| {
            let z = -4.0 + 0.1 * i as f64;
            (
                z,
                (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt(),
            )
        })
        .collect();
    let panels: Vec<Panel> = fit
        .containers
        .iter()
        .map(|c| {
            let z = &c.fill.standardized;
            let mut counts = [0usize; BINS];
            for &value in z {
                if (-4.0..4.0).contains(&value) {
                    counts[((value + 4.0) / width) as usize] += 1;
                }
            }
            let density = counts
                .iter()
                .enumerate()
                .map(|(i, &n)| {
                    (
                        -4.0 + (i as f64 + 0.5) * width,
                        n as f64 / (z.len() as f64 * width),
                    )
                })
                .collect();
            Panel {
                title: format!(
                    "{}: {} increments, σ = {:.3e}/√s",
                    c.name, c.fill.increments, c.fill.sigma.value
                ),
                series: vec![
                    LineSeries {
                        name: "observed density".into(),
                        points: density,
                        err: None,
                    },
                    LineSeries {
                        name: "fitted normal".into(),
                        points: normal.clone(),
                        err: None,
                    },
                ],
                reference: Vec::new(),
                zoom: None,
            }
        })
        .collect();
    panel_grid(
        "Fill increments (Δv − μΔt) / (σ√Δt) against the standard normal",
        "standardised increment",
        &panels,
        columns(panels.len()),
    )
}

pub fn press_svg(fit: &RosterFit) -> anyhow::Result<String> {
    let panels: Vec<Panel> = fit
        .containers
        .iter()
        .map(|c| {
            let p = &c.press;
            let (lo, hi) = p
                .points
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (x, _)| {
                    (a.min(*x), b.max(*x))
                });
            let width = ((hi - lo) / PRESS_BINS as f64).max(f64::MIN_POSITIVE);
            // Binned means with their standard errors: a cloud of points
            // drawn as a line would zigzag.
            let mut bins = vec![Vec::new(); PRESS_BINS];
            for &(x, y) in &p.points {
                let i = (((x - lo) / width) as usize).min(PRESS_BINS - 1);
                bins[i].push((x, y));
            }
            let mut points = Vec::new();
            let mut err = Vec::new();
            for bin in bins.iter().filter(|b| !b.is_empty()) {
                let n = bin.len() as f64;
                let x = bin.iter().map(|p| p.0).sum::<f64>() / n;
                let y = bin.iter().map(|p| p.1).sum::<f64>() / n;
                let se = if bin.len() > 1 {
                    (bin.iter().map(|p| (p.1 - y).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt()
                } else {
                    0.0
                };
                points.push((x, y));
                err.push((y - se, y + se));
            }
            let line = |x: f64| p.offset.value + p.slope.value * x;
            Panel {
                title: format!(
                    "{}: {} emptyings, R² = {:.3}",
                    c.name, p.emptyings, p.r_squared
                ),
                series: vec![
                    LineSeries {
                        name: "measured (mean ± SE per bin)".into(),
                        points,
                        err: Some(err),
                    },
                    LineSeries {
                        name: "fitted offset + slope × bales".into(),
                        points: vec![(lo, line(lo)), (hi, line(hi))],
                        err: None,
                    },
                ],
                reference: Vec::new(),
                zoom: None,
            }
        })
        .collect();
    panel_grid(
        "Press time (s) against bales pressed",
        "bales",
        &panels,
        columns(panels.len()),
    )
}
