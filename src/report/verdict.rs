//! The study's answer in one paragraph, for the first page, `summary.json`
//! and what `report` prints: the controller to install and how many
//! containers it serves, then the best answer of each kind of controller,
//! then what happens past the recommended size. Deployed answers only (what
//! a plant installs); the summary table beside it has the rest.

use serde::Serialize;

use crate::agent_kind::{Composition, LearnedAgent, OverrideBase, SweepAgent};
use crate::decision::Verdict;
use crate::report::analysis::VariantAnalysis;
use crate::report::sizing::AgentSizing;
use crate::report::wording::{self, VerdictWording};
use crate::scenario::Scenario;
use crate::sweep::Answer;

/// The kinds of controller a plant chooses between, simplest first: on
/// equal sizes the verdict recommends the simpler.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Family {
    Rule,
    Planner,
    TrainedPpoCl,
    NaivePpo,
}

impl Family {
    fn of(agent: SweepAgent) -> Family {
        match agent.composition() {
            Composition::Rule(_) | Composition::Overridden(OverrideBase::Baseline(_)) => {
                Family::Rule
            }
            Composition::Planner | Composition::Overridden(OverrideBase::Planner) => {
                Family::Planner
            }
            Composition::Overridden(OverrideBase::PpoCl) => Family::TrainedPpoCl,
            Composition::Learned(learned) => match learned {
                LearnedAgent::PpoCl => Family::TrainedPpoCl,
                LearnedAgent::NaivePpo => Family::NaivePpo,
            },
        }
    }

    fn words(self) -> &'static str {
        match self {
            Family::Rule => "the rule-based controller",
            Family::Planner => "the Monte Carlo planner",
            Family::TrainedPpoCl => "the trained PPO-CL controller",
            Family::NaivePpo => "naive PPO",
        }
    }
}

/// The verdict of one variant's deployed answers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyVerdict {
    /// The recommended controller: the most containers, a lower bound
    /// before an exact answer of the same size, then the simpler kind.
    pub agent: Option<&'static str>,
    pub containers: Option<usize>,
    /// Exact, or a lower bound and why.
    pub kind: Option<String>,
    /// The paragraph.
    pub text: String,
}

/// The sort key of a deployed answer: more containers first, then a lower
/// bound (it may serve more), then the simpler kind of controller.
fn rank(sizing: &AgentSizing) -> (std::cmp::Reverse<usize>, bool, Family) {
    let verdict = &sizing.verdict;
    (
        std::cmp::Reverse(verdict.largest.unwrap_or(0)),
        verdict.stop.is_some(),
        Family::of(sizing.agent),
    )
}

/// "serves 12 containers (exact: 13 is too close to call)" or the like.
fn serves(sizing: &AgentSizing) -> String {
    let verdict = &sizing.verdict;
    let agent = sizing.agent.name();
    match verdict.largest {
        Some(n) if verdict.stop.is_none() => {
            format!("at least {n} ({agent}; {})", verdict.kind_text())
        }
        Some(n) => format!("{n} ({agent})"),
        None => match &verdict.stop {
            Some(stop) if stop.verdict == Verdict::Fail => {
                format!("no studied size ({agent} fails at {})", stop.containers)
            }
            Some(stop) => format!(
                "no studied size ({agent} is too close to call at {})",
                stop.containers
            ),
            None => format!("no studied size ({agent})"),
        },
    }
}

/// "one press" or "two presses" when every layout of `variant` has that
/// many, else "the layouts' presses".
pub(crate) fn presses_phrase(scenario: &Scenario, variant: &VariantAnalysis) -> String {
    let names = variant.layouts.iter().map(|l| l.name.as_str());
    match scenario.shared_presses(names).ok().flatten() {
        Some(1) => "one press".into(),
        Some(2) => "two presses".into(),
        Some(m) => format!("{m} presses"),
        None => "the layouts' presses".into(),
    }
}

/// The verdict of `variant`.
pub fn study_verdict(scenario: &Scenario, variant: &VariantAnalysis) -> StudyVerdict {
    let presses = presses_phrase(scenario, variant);
    let mut deployed: Vec<&AgentSizing> = variant
        .sizing
        .iter()
        .filter(|s| s.answer == Answer::Deployed)
        .collect();
    deployed.sort_by_key(|s| rank(s));
    let Some(best) = deployed.first().filter(|s| s.verdict.largest.is_some()) else {
        return StudyVerdict {
            agent: None,
            containers: None,
            kind: None,
            text: format!(
                "No controller meets every target on the smallest studied layout with {presses}."
            ),
        };
    };
    let n = best.verdict.largest.expect("filtered above");
    let family = Family::of(best.agent);
    let mut text = format!(
        "Recommended: {} ({}) with {presses} serves {}{n} containers of this plant's mix within every target.",
        family.words(),
        best.agent.name(),
        if best.verdict.stop.is_none() { "at least " } else { "" },
    );
    // The best answer of each other kind of controller, in the kinds' order.
    let mut others: Vec<&AgentSizing> = Vec::new();
    for sizing in &deployed {
        let kind = Family::of(sizing.agent);
        if kind != family && !others.iter().any(|o| Family::of(o.agent) == kind) {
            others.push(sizing);
        }
    }
    others.sort_by_key(|s| Family::of(s.agent));
    if !others.is_empty() {
        let parts: Vec<String> = others
            .iter()
            .map(|s| format!("{} serves {}", Family::of(s.agent).words(), serves(s)))
            .collect();
        text.push_str(&format!(" {}.", wording::capitalised(&parts.join("; "))));
    }
    text.push_str(&format!(
        " Beyond {n} with {}: {}.",
        best.agent.name(),
        best.verdict.stop_text()
    ));
    if let Some(sentence) = variant
        .headroom
        .iter()
        .find(|h| h.agent == best.agent && best.verdict.layouts.contains(&h.layout))
        .and_then(|h| h.sentence())
    {
        text.push(' ');
        text.push_str(&sentence);
    }
    StudyVerdict {
        agent: Some(best.agent.name()),
        containers: Some(n),
        kind: Some(best.verdict.kind_text()),
        text,
    }
}
