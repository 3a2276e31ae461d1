//! The estimators of `fit-roster` (docs/fit.md): a container's fill drift
//! and noise from the increments of its fill-level log between emptyings,
//! and its press time's slope and offset by least squares.

use serde::Serialize;

/// A fitted figure and its standard error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    pub value: f64,
    pub se: f64,
}

/// How increments are read from a fill-level log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IncrementRules {
    /// A fall by more than this between two samples is an emptying; the
    /// increment is left out.
    pub drop_threshold: f64,
    /// An increment starting below this many noise standard deviations
    /// (over its interval) above empty is left out: the walk is clipped at
    /// empty there, so such increments are biased upward.
    pub floor_sds: f64,
    /// Fewer usable increments than this is an error.
    pub min_increments: usize,
}

impl Default for IncrementRules {
    fn default() -> Self {
        Self {
            drop_threshold: 5.0,
            floor_sds: 3.0,
            min_increments: 30,
        }
    }
}

/// A container's fill random walk fitted to its increments.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FillFit {
    /// Drift, volume per second.
    pub mu: Estimate,
    /// Noise, volume per sqrt(second).
    pub sigma: Estimate,
    /// Increments the fit used.
    pub increments: usize,
    /// Falls read as emptyings.
    pub emptyings: usize,
    /// Increments left out because they started near empty.
    pub near_empty: usize,
    /// Each used increment standardised by the fit, `(Δv - μΔt) / (σ√Δt)`:
    /// standard normal if the model holds (the fit report's histogram).
    #[serde(skip)]
    pub standardized: Vec<f64>,
    /// The used increment farthest from the fit, for the check that no
    /// reading jumps where noise cannot (`fit::checks`).
    #[serde(skip)]
    pub largest: Jump,
}

/// A used increment standardised by the fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jump {
    /// The index of the sample it ends at.
    pub end: usize,
    pub dt: f64,
    pub dv: f64,
    /// `(Δv - μΔt) / (σ√Δt)`.
    pub z: f64,
}

/// An increment: seconds elapsed, volume change, the volume it started
/// from, and the index of the sample it ends at.
#[derive(Debug, Clone, Copy)]
struct Increment {
    dt: f64,
    dv: f64,
    from: f64,
    end: usize,
}

/// Fits `N(μΔt, σ²Δt)` to the increments between consecutive samples
/// `(time_s, volume)` of one container (sorted by time). Sampling may be
/// irregular: the maximum-likelihood drift is `ΣΔv / ΣΔt`, with standard
/// error `σ / √ΣΔt`; `σ²` is the mean of `(Δv - μΔt)² / Δt` with `n - 1`
/// degrees of freedom, with standard error `σ / √(2(n - 1))`.
pub fn fit_fill(samples: &[(f64, f64)], rules: &IncrementRules) -> Result<FillFit, String> {
    let mut emptyings = 0;
    let mut all = Vec::with_capacity(samples.len());
    for (end, pair) in samples.windows(2).enumerate() {
        let ((t0, v0), (t1, v1)) = (pair[0], pair[1]);
        let dv = v1 - v0;
        if dv < -rules.drop_threshold {
            emptyings += 1;
        } else {
            all.push(Increment {
                dt: t1 - t0,
                dv,
                from: v0,
                end: end + 1,
            });
        }
    }
    let (_, rough_sigma) = walk(&all, rules)?;
    let used: Vec<Increment> = all
        .iter()
        .copied()
        .filter(|i| i.from >= rules.floor_sds * rough_sigma * i.dt.sqrt())
        .collect();
    if used.len() < rules.min_increments {
        return Err(too_few(used.len(), rules));
    }
    let (mu, sigma) = walk(&used, rules)?;
    let n = used.len() as f64;
    let total_time: f64 = used.iter().map(|i| i.dt).sum();
    let jumps: Vec<Jump> = used
        .iter()
        .map(|i| Jump {
            end: i.end,
            dt: i.dt,
            dv: i.dv,
            z: (i.dv - mu * i.dt) / (sigma * i.dt.sqrt()),
        })
        .collect();
    let largest = *jumps
        .iter()
        .max_by(|a, b| a.z.abs().total_cmp(&b.z.abs()))
        .expect("at least min_increments >= 2 increments");
    Ok(FillFit {
        mu: Estimate {
            value: mu,
            se: sigma / total_time.sqrt(),
        },
        sigma: Estimate {
            value: sigma,
            se: sigma / (2.0 * (n - 1.0)).sqrt(),
        },
        increments: used.len(),
        emptyings,
        near_empty: all.len() - used.len(),
        standardized: jumps.iter().map(|j| j.z).collect(),
        largest,
    })
}

/// The drift and noise of a set of increments: too few of them, or no
/// noise at all, is an error saying which.
fn walk(increments: &[Increment], rules: &IncrementRules) -> Result<(f64, f64), String> {
    if increments.len() < 2 {
        return Err(too_few(increments.len(), rules));
    }
    let total_time: f64 = increments.iter().map(|i| i.dt).sum();
    let mu = increments.iter().map(|i| i.dv).sum::<f64>() / total_time;
    let squares: f64 = increments
        .iter()
        .map(|i| (i.dv - mu * i.dt).powi(2) / i.dt)
        .sum();
    let sigma = (squares / (increments.len() - 1) as f64).sqrt();
    if !sigma.is_finite() {
        Err(format!(
            "the spread of its {} increments is not finite: two of its readings are too close in time for their change",
            increments.len()
        ))
    } else if sigma > 0.0 {
        Ok((mu, sigma))
    } else {
        Err(format!(
            "its {} increments all rise at exactly one rate, so the fit finds no noise: real readings vary; the log is likely computed, not measured",
            increments.len()
        ))
    }
}

fn too_few(found: usize, rules: &IncrementRules) -> String {
    format!(
        "{found} usable increments (rises or falls by at most {} between two samples, not starting near empty), and the fit needs at least {}",
        rules.drop_threshold, rules.min_increments
    )
}

/// A container's press time `offset + slope × bales` fitted by least
/// squares.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PressFit {
    /// Press seconds per bale.
    pub slope: Estimate,
    /// Press seconds per emptying, whatever the volume.
    pub offset: Estimate,
    pub r_squared: f64,
    pub emptyings: usize,
    /// `(bales, seconds)` of each emptying (the fit report's points).
    #[serde(skip)]
    pub points: Vec<(f64, f64)>,
}

/// Ordinary least squares of `seconds` on `bales`, with the usual standard
/// errors from the residual variance on `n - 2` degrees of freedom.
pub fn fit_press(points: &[(f64, f64)]) -> Result<PressFit, String> {
    let n = points.len();
    if n < 3 {
        return Err(format!("{n} emptyings, and the press fit needs at least 3"));
    }
    let count = n as f64;
    let mean_x = points.iter().map(|p| p.0).sum::<f64>() / count;
    let mean_y = points.iter().map(|p| p.1).sum::<f64>() / count;
    let sxx: f64 = points.iter().map(|p| (p.0 - mean_x).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mean_x) * (p.1 - mean_y)).sum();
    let syy: f64 = points.iter().map(|p| (p.1 - mean_y).powi(2)).sum();
    if sxx <= 1e-12 * mean_x.abs().max(1.0).powi(2) * count {
        return Err(format!(
            "all {n} emptyings pressed the same amount, so slope and offset cannot be told apart"
        ));
    }
    let slope = sxy / sxx;
    let offset = mean_y - slope * mean_x;
    let rss: f64 = points
        .iter()
        .map(|p| (p.1 - offset - slope * p.0).powi(2))
        .sum();
    let s = (rss / (count - 2.0)).sqrt();
    Ok(PressFit {
        slope: Estimate {
            value: slope,
            se: s / sxx.sqrt(),
        },
        offset: Estimate {
            value: offset,
            se: s * (1.0 / count + mean_x * mean_x / sxx).sqrt(),
        },
        r_squared: if syy > 0.0 { 1.0 - rss / syy } else { 1.0 },
        emptyings: n,
        points: points.to_vec(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_distr::{Distribution, Normal};

    #[test]
    fn a_known_walk_sampled_irregularly_is_fitted_back() {
        let (mu, sigma) = (0.004, 0.03);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let mut samples = vec![(0.0, 20.0)];
        let (mut t, mut v) = (0.0, 20.0);
        for _ in 0..20_000 {
            let dt: f64 = rng.gen_range(30.0..300.0);
            let z: f64 = Normal::new(0.0, 1.0).unwrap().sample(&mut rng);
            t += dt;
            v += mu * dt + sigma * dt.sqrt() * z;
            if v > 35.0 {
                // An emptying, seen at the next sample.
                v = 0.0;
            }
            samples.push((t, v.max(0.0)));
        }
        let fit = fit_fill(&samples, &IncrementRules::default()).unwrap();
        assert!((fit.mu.value - mu).abs() < 3.0 * fit.mu.se, "{fit:?}");
        assert!(
            (fit.sigma.value - sigma).abs() < 3.0 * fit.sigma.se,
            "{fit:?}"
        );
        assert!(fit.emptyings > 50 && fit.near_empty > 0, "{fit:?}");
        let mean = fit.standardized.iter().sum::<f64>() / fit.standardized.len() as f64;
        assert!(mean.abs() < 0.05, "{mean}");
    }

    #[test]
    fn too_few_increments_or_no_spread_are_errors() {
        let flat: Vec<(f64, f64)> = (0..100).map(|i| (i as f64, 10.0)).collect();
        let error = fit_fill(&flat, &IncrementRules::default()).unwrap_err();
        assert!(
            error.contains("its 99 increments all rise at exactly one rate"),
            "{error}"
        );
        let short: Vec<(f64, f64)> = (0..10).map(|i| (i as f64, 10.0 + (i % 2) as f64)).collect();
        let error = fit_fill(&short, &IncrementRules::default()).unwrap_err();
        assert!(
            error.contains("9 usable increments") && error.contains("at least 30"),
            "{error}"
        );
    }

    #[test]
    fn a_press_line_is_fitted_with_its_errors() {
        let points: Vec<(f64, f64)> = (0..40)
            .map(|i| {
                let x = 1.0 + 0.1 * i as f64;
                let noise = if i % 2 == 0 { 5.0 } else { -5.0 };
                (x, 100.0 + 200.0 * x + noise)
            })
            .collect();
        let fit = fit_press(&points).unwrap();
        assert!((fit.slope.value - 200.0).abs() < 3.0 * fit.slope.se);
        assert!((fit.offset.value - 100.0).abs() < 3.0 * fit.offset.se);
        assert!(fit.r_squared > 0.99 && fit.slope.se > 0.0);
        let exact = fit_press(&[(1.0, 300.0), (2.0, 500.0), (3.0, 700.0)]).unwrap();
        assert_eq!(
            (exact.slope.value, exact.offset.value, exact.r_squared),
            (200.0, 100.0, 1.0)
        );
        assert!(fit_press(&points[..2]).unwrap_err().contains("at least 3"));
        let same = fit_press(&[(2.0, 1.0), (2.0, 2.0), (2.0, 3.0)]).unwrap_err();
        assert!(same.contains("same amount"), "{same}");
    }
}
