//! What the override does to one policy (docs/sweep.md, "What the override
//! does"): an override agent's deployed policy with and without the
//! override on the same evaluation shifts, and every trained seed of
//! PPO-CL with and without it, each shift paired with itself. The report's
//! other tables set two chosen policies side by side; these differences
//! hold the policy fixed.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::agent_kind::SweepAgent;
use crate::decision::{difference, Figure, Pairing};
use crate::metrics::Metric;
use crate::rng::derive_seed;
use crate::scenario::Scenario;
use crate::stats::{ConfidenceInterval, CONFIDENCE_LEVEL};
use crate::sweep::{EpisodeRecord, Stage};

/// The figures the override is judged by, risk first.
pub const EFFECT_METRICS: [Metric; 5] = [
    Metric::Collisions,
    Metric::SafetyPct,
    Metric::Overflow,
    Metric::Volume,
    Metric::HigherPeakPct,
];

/// Which policies a comparison holds fixed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case", tag = "policies")]
pub enum Pairs {
    /// The deployed policy (its seed, for a learned one).
    Deployed { seed: Option<u64> },
    /// Every trained seed, each with and without the override.
    EverySeed { seeds: usize },
}

/// One figure with and without the override, and the paired difference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EffectFigure {
    pub metric: Metric,
    pub without: f64,
    pub with: f64,
    /// With minus without.
    pub difference: f64,
    pub ci: ConfidenceInterval,
}

/// The override's effect on one layout.
#[derive(Debug, Clone, PartialEq)]
pub struct OverrideEffect {
    pub layout: String,
    pub containers: usize,
    pub agent: SweepAgent,
    pub theta: Option<f64>,
    pub pairs: Pairs,
    /// Paired shifts.
    pub shifts: usize,
    /// In [`EFFECT_METRICS`] order.
    pub figures: Vec<EffectFigure>,
}

/// Every effect the records of one variant can show: per layout and
/// override agent, its deployed policy (from its runs without the
/// override), and for PPO-CL under the override every seed (from PPO-CL's
/// population on the same seeds and shifts, where both agents ran them).
pub fn override_effects(scenario: &Scenario, records: &[&EpisodeRecord]) -> Vec<OverrideEffect> {
    /// (layout, agent) → (seed, shift) → record.
    type Runs<'a> = BTreeMap<(usize, String, SweepAgent), BTreeMap<(u64, u64), &'a EpisodeRecord>>;
    let mut deployed: Runs = BTreeMap::new();
    let mut without: Runs = BTreeMap::new();
    let mut population: Runs = BTreeMap::new();
    for &record in records {
        let cell = &record.cell;
        let runs = match cell.stage {
            Stage::Deployed(_) if cell.agent.uses_override() => &mut deployed,
            Stage::WithoutOverride(_) => &mut without,
            Stage::Population(_) => &mut population,
            _ => continue,
        };
        runs.entry((cell.containers, cell.layout.clone(), cell.agent))
            .or_default()
            .insert((cell.seed, record.episode), record);
    }
    let mut effects = Vec::new();
    for (key, with) in &deployed {
        if let Some(base) = without.get(key) {
            let learned = key.2.learned().is_some();
            let seed = with.keys().next().map(|(seed, _)| *seed);
            let pairs = Pairs::Deployed {
                seed: seed.filter(|_| learned),
            };
            effects.extend(effect(scenario, key, pairs, with, base));
        }
    }
    for (key, with) in &population {
        let (containers, layout, agent) = key;
        if !agent.uses_override() {
            continue;
        }
        let base_key = (*containers, layout.clone(), agent.without_override());
        if let Some(base) = population.get(&base_key) {
            let seeds = with
                .keys()
                .map(|(seed, _)| *seed)
                .collect::<std::collections::BTreeSet<_>>();
            let pairs = Pairs::EverySeed { seeds: seeds.len() };
            effects.extend(effect(scenario, key, pairs, with, base));
        }
    }
    effects.sort_by(|a, b| {
        (
            a.containers,
            &a.layout,
            a.agent,
            matches!(a.pairs, Pairs::EverySeed { .. }),
        )
            .cmp(&(
                b.containers,
                &b.layout,
                b.agent,
                matches!(b.pairs, Pairs::EverySeed { .. }),
            ))
    });
    effects
}

/// The paired figures over the (seed, shift) keys both runs hold.
fn effect(
    scenario: &Scenario,
    (containers, layout, agent): &(usize, String, SweepAgent),
    pairs: Pairs,
    with: &BTreeMap<(u64, u64), &EpisodeRecord>,
    without: &BTreeMap<(u64, u64), &EpisodeRecord>,
) -> Option<OverrideEffect> {
    let (on, off): (Vec<&EpisodeRecord>, Vec<&EpisodeRecord>) = with
        .iter()
        .filter_map(|(key, record)| without.get(key).map(|base| (*record, *base)))
        .unzip();
    if on.is_empty() {
        return None;
    }
    let file = &scenario.file;
    let which = match pairs {
        Pairs::Deployed { .. } => "deployed",
        Pairs::EverySeed { .. } => "every-seed",
    };
    let figures = EFFECT_METRICS
        .iter()
        .map(|&metric| {
            let stream = format!("override/{layout}/{agent}/{which}/{}", metric.name());
            let (difference, ci) = difference(
                metric,
                &off,
                &on,
                Pairing::Paired,
                CONFIDENCE_LEVEL,
                file.sweep.bootstrap_resamples,
                derive_seed(file.seed, &stream, 0),
            );
            let figure = Figure::of(metric);
            EffectFigure {
                metric,
                without: figure.estimate(&off),
                with: figure.estimate(&on),
                difference,
                ci,
            }
        })
        .collect();
    Some(OverrideEffect {
        layout: layout.clone(),
        containers: *containers,
        agent: *agent,
        theta: on[0].cell.theta,
        pairs,
        shifts: on.len(),
        figures,
    })
}
