//! The optional `[sizing.headroom]` table (docs/sweep.md, "Growth
//! headroom"): the inflow multipliers k a study may try on each layout to
//! find the largest at which every sizing target still holds, and the
//! containers whose drift k scales (every container when none is named).

use serde::{Deserialize, Serialize};

use super::schema::VariantSettings;
use super::validate::{Checker, Violation};
use crate::facility::ContainerSpec;
use crate::limits;
use crate::sim::ContainerScale;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeadroomSettings {
    /// The smallest multiplier tried: 1 (today's inflow) by default. Below
    /// 1 the controllers that act on the roster's rates (the override's
    /// model, the planner) empty too early and can fail the bale targets
    /// with less material (docs/sweep.md, "Growth headroom").
    #[serde(default = "default_from")]
    pub from: f64,
    /// The largest multiplier tried.
    #[serde(default = "default_to")]
    pub to: f64,
    /// The spacing of the multipliers; 1 is one of them.
    #[serde(default = "default_step")]
    pub step: f64,
    /// Evaluation shifts after which a verdict at a multiplier is "too
    /// close to call"; absent = `sizing.max_episodes`, and never more. The
    /// looks are the sizing's up to it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_episodes: Option<usize>,
    /// The roster containers whose drift k scales; empty = every one.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub containers: Vec<String>,
}

fn default_from() -> f64 {
    1.0
}
fn default_to() -> f64 {
    2.0
}
fn default_step() -> f64 {
    0.05
}

impl HeadroomSettings {
    /// The multipliers, ascending: `from`, `from + step`, … up to `to`,
    /// each rounded to a millionth so that 1 is exactly 1.
    pub fn multipliers(&self) -> Vec<f64> {
        (0..self.count().unwrap_or(0))
            .map(|i| ((self.from + i as f64 * self.step) * 1e6).round() / 1e6)
            .collect()
    }

    /// How many multipliers the settings hold; `None` for settings the
    /// checker refuses without a count (a zero step, `to` below `from`,
    /// a value not finite).
    pub fn count(&self) -> Option<usize> {
        let spans = ((self.to - self.from) / self.step).round();
        (spans.is_finite() && spans >= 0.0).then(|| spans as usize + 1)
    }

    /// `base` with every named container's drift (every container's, when
    /// none is named) times `k`, named as [`headroom_variant_name`] says.
    pub fn variant_at(&self, base: &VariantSettings, k: f64) -> VariantSettings {
        variant_at_inflow(base, k, &self.containers)
    }
}

/// `base` with the drift of the `containers` named (of every container,
/// when none is) times `k`, named as [`headroom_variant_name`] says: a
/// headroom search's variant, and `simulate --inflow`'s.
pub fn variant_at_inflow(base: &VariantSettings, k: f64, containers: &[String]) -> VariantSettings {
    let mut variant = base.clone();
    variant.name = headroom_variant_name(&base.name, k);
    if containers.is_empty() {
        variant.mu_scale *= k;
    } else {
        variant.mu_scale_of = Some(ContainerScale {
            names: containers.to_vec(),
            scale: k,
        });
    }
    variant
}

/// What a variant at inflow multiplier `k` of `base` is called in a
/// store, e.g. `nominal@x1.15`: `@` is outside the name rule
/// ([`limits::NAME_RULE`]), so no scenario's own variant can be called so.
pub fn headroom_variant_name(base: &str, k: f64) -> String {
    format!("{base}{HEADROOM_SEPARATOR}{k}")
}

const HEADROOM_SEPARATOR: &str = "@x";

/// The base variant and multiplier of a name [`headroom_variant_name`]
/// made; `None` for a scenario's own variant.
pub fn parse_headroom_variant(name: &str) -> Option<(&str, f64)> {
    let (base, k) = name.split_once(HEADROOM_SEPARATOR)?;
    Some((base, k.parse().ok()?))
}

/// The variant whose shift stream a variant's shifts come from: the base
/// of a headroom variant (every k meets the same shifts), else itself.
pub fn shift_stream_variant(name: &str) -> &str {
    parse_headroom_variant(name).map_or(name, |(base, _)| base)
}

pub(super) fn check_headroom(c: &mut Checker, headroom: &HeadroomSettings, first_look: usize) {
    let key = |k: &str| format!("sizing.headroom.{k}");
    if let Some(cap) = headroom.max_episodes {
        c.within(
            key("max_episodes"),
            cap,
            first_look.max(10),
            limits::MAX_SIZING_EPISODES,
        );
    }
    c.positive(key("from"), headroom.from);
    c.positive(key("step"), headroom.step);
    if !(headroom.from.is_finite() && headroom.from <= 1.0) {
        c.fail(
            key("from"),
            headroom.from,
            "must be at most 1 (the nominal inflow is where the search starts)",
        );
    }
    if !(headroom.to.is_finite() && headroom.to >= 1.0 && headroom.to <= limits::MAX_HEADROOM) {
        c.fail(
            key("to"),
            headroom.to,
            &format!(
                "must lie in [1, {}] (the nominal inflow up to the largest multiplier tried)",
                limits::MAX_HEADROOM
            ),
        );
    }
    if !(headroom.from > 0.0 && headroom.step > 0.0 && headroom.to >= headroom.from) {
        return;
    }
    let on_grid = |x: f64| {
        let steps = (x - headroom.from) / headroom.step;
        (steps - steps.round()).abs() < 1e-6
    };
    if !on_grid(1.0) || !on_grid(headroom.to) {
        c.fail(
            key("step"),
            headroom.step,
            "must divide both 1 - from and to - from (1 and `to` are multipliers tried)",
        );
    }
    let count = headroom.count().unwrap_or(usize::MAX);
    if count > limits::MAX_HEADROOM_MULTIPLIERS {
        c.fail(
            key("step"),
            headroom.step,
            &format!(
                "gives {count} multipliers from `from` to `to`: at most {} (a larger step)",
                limits::MAX_HEADROOM_MULTIPLIERS
            ),
        );
    }
}

/// A violation for each `sizing.headroom.containers` entry the roster
/// does not name.
pub(super) fn unknown_containers(
    source: &str,
    headroom: &HeadroomSettings,
    roster: &[ContainerSpec],
) -> Vec<Violation> {
    let names: Vec<&str> = roster.iter().map(|k| k.name.as_str()).collect();
    headroom
        .containers
        .iter()
        .enumerate()
        .filter(|(_, name)| !names.contains(&name.as_str()))
        .map(|(i, name)| Violation {
            file: source.to_string(),
            key: format!("sizing.headroom.containers[{i}]"),
            value: format!("{name:?}"),
            allowed: format!("must name a container of the roster ({})", names.join(", ")),
        })
        .collect()
}
