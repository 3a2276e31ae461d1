//! Another study's sizing answers beside this one's (`--beside DIR`): how
//! many containers two presses serve next to how many one press serves, per
//! agent and answer, and the ratio of containers per press; and, for the
//! same containers studied with other presses there (12b2p here, 12b1p
//! there), each controller's verdict on both: what a second press buys the
//! same plant. Each answer is its own study's, by its own targets and
//! sequential evaluation; nothing is recomputed.

use serde::Serialize;

use crate::agent_kind::SweepAgent;
use crate::decision::{SizingVerdict, Verdict};
use crate::report::analysis::{Analysis, VariantAnalysis};
use crate::report::format;
use crate::report::wording::VerdictWording;
use crate::scenario::Scenario;
use crate::sweep::{Answer, SweepResults};

/// The study shown beside the report's own: its folder as given and what
/// its store holds.
pub struct BesideStudy {
    pub label: String,
    pub results: SweepResults,
}

/// The comparison the summary shows and `summary.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Beside {
    /// The other study's folder, as given.
    pub label: String,
    /// Its scenario's name.
    pub scenario: String,
    /// Both studies' main variants.
    pub variants: [String; 2],
    pub rows: Vec<BesideRow>,
    /// Layouts of the same containers with other presses in the two
    /// studies, per deployed agent both ran.
    pub same_containers: Vec<SameContainers>,
}

/// One deployed controller on the same containers here and there.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SameContainers {
    pub containers: usize,
    pub agent: SweepAgent,
    /// Layout and verdict here, then there.
    pub here: (String, Verdict),
    pub there: (String, Verdict),
}

/// One agent's answer in both studies.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BesideRow {
    pub agent: SweepAgent,
    pub answer: Answer,
    pub here: SizeAnswer,
    /// `None` when the other study did not run the agent.
    pub there: Option<SizeAnswer>,
    /// Containers per press here over there, when the answers bound it.
    pub per_press_ratio: Option<Ratio>,
}

/// A sizing answer as containers and containers per press.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SizeAnswer {
    /// As the study's own summary words it, e.g. `9 (9b1p)`.
    pub text: String,
    pub containers: Option<usize>,
    /// The presses of the answer's layouts (`None` without an answer, or
    /// when layouts sharing its N differ in presses).
    pub presses: Option<usize>,
    /// `true` when every studied layout passes: the answer is a lower bound.
    pub at_least: bool,
}

impl SizeAnswer {
    fn of(verdict: &SizingVerdict, scenario: &Scenario) -> anyhow::Result<Self> {
        let presses = scenario.shared_presses(verdict.layouts.iter().map(String::as_str))?;
        Ok(Self {
            text: verdict.largest_text(),
            containers: verdict.largest,
            presses,
            at_least: verdict.largest.is_some() && verdict.stop.is_none(),
        })
    }

    fn per_press(&self) -> Option<f64> {
        Some(self.containers? as f64 / self.presses? as f64)
    }
}

/// Containers per press here over there; a lower answer bound makes the
/// ratio a bound too.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ratio {
    pub value: f64,
    pub bound: RatioBound,
}

/// What a [`Ratio`]'s value is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RatioBound {
    Exact,
    /// Every layout studied here passes: the ratio is at least its value.
    AtLeast,
    /// Every layout studied there passes: the ratio is at most its value.
    AtMost,
}

impl Ratio {
    fn of(here: &SizeAnswer, there: &SizeAnswer) -> Option<Self> {
        let bound = match (here.at_least, there.at_least) {
            (false, false) => RatioBound::Exact,
            (true, false) => RatioBound::AtLeast,
            (false, true) => RatioBound::AtMost,
            (true, true) => return None,
        };
        Some(Self {
            value: here.per_press()? / there.per_press()?,
            bound,
        })
    }

    pub fn text(&self) -> String {
        let value = format!("×{}", format::number(self.value, 2));
        match self.bound {
            RatioBound::Exact => value,
            RatioBound::AtLeast => format!("{value} or more"),
            RatioBound::AtMost => format!("{value} or less"),
        }
    }
}

/// This study's main-variant answers beside `other`'s, per agent of this
/// study and answer. `other` must be complete: a partial store would answer
/// from part of its grid.
pub fn compare(
    scenario: &Scenario,
    analysis: &Analysis,
    other: &BesideStudy,
) -> anyhow::Result<Beside> {
    let other_analysis = Analysis::of(&other.results, None);
    anyhow::ensure!(
        other_analysis.completeness.is_complete(),
        "{}: the store holds part of its grid ({}); finish its sweep before showing it beside this one",
        other.label,
        other_analysis.completeness.text()
    );
    let (Some(here), Some(there)) = (analysis.variants.first(), other_analysis.variants.first())
    else {
        anyhow::bail!("{}: the store holds no results", other.label);
    };
    let mut rows = Vec::new();
    for sizing in &here.sizing {
        let mine = SizeAnswer::of(&sizing.verdict, scenario)?;
        let theirs = match there.sizing_of(sizing.agent, sizing.answer) {
            Some(s) => Some(SizeAnswer::of(&s.verdict, &other.results.scenario)?),
            None => None,
        };
        rows.push(BesideRow {
            agent: sizing.agent,
            answer: sizing.answer,
            per_press_ratio: theirs.as_ref().and_then(|t| Ratio::of(&mine, t)),
            here: mine,
            there: theirs,
        });
    }
    Ok(Beside {
        label: other.label.clone(),
        scenario: other.results.scenario.file.name.clone(),
        variants: [here.name.clone(), there.name.clone()],
        rows,
        same_containers: same_containers((scenario, here), (&other.results.scenario, there))?,
    })
}

/// Every deployed agent's verdicts on the layouts that hold the same
/// containers here and there with different presses.
fn same_containers(
    (scenario, here): (&Scenario, &VariantAnalysis),
    (other_scenario, there): (&Scenario, &VariantAnalysis),
) -> anyhow::Result<Vec<SameContainers>> {
    let mut pairs = Vec::new();
    for mine in &here.layouts {
        let a = scenario.layout(&mine.name)?;
        for theirs in &there.layouts {
            let b = other_scenario.layout(&theirs.name)?;
            if a.containers == b.containers && a.presses != b.presses {
                pairs.push((mine.name.as_str(), theirs.name.as_str(), mine.containers));
            }
        }
    }
    let verdict = |variant: &VariantAnalysis, agent, layout: &str| {
        let sizing = variant.sizing_of(agent, Answer::Deployed)?;
        let evaluation = sizing.evaluations.iter().find(|e| e.layout == layout)?;
        Some(evaluation.state.verdict())
    };
    let mut rows = Vec::new();
    for (mine, theirs, containers) in pairs {
        for sizing in here.sizing.iter().filter(|s| s.answer == Answer::Deployed) {
            let (Some(v_here), Some(v_there)) = (
                verdict(here, sizing.agent, mine),
                verdict(there, sizing.agent, theirs),
            ) else {
                continue;
            };
            rows.push(SameContainers {
                containers,
                agent: sizing.agent,
                here: (mine.to_string(), v_here),
                there: (theirs.to_string(), v_there),
            });
        }
    }
    Ok(rows)
}

/// `12 (24b2p), 12.0 per press`, or the answer alone when it has no
/// containers per press.
pub(crate) fn size_text(answer: &SizeAnswer) -> String {
    match answer.per_press() {
        Some(per_press) => format!(
            "{}; {} per press",
            answer.text,
            format::number(per_press, 1)
        ),
        None => answer.text.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn answer(containers: Option<usize>, presses: Option<usize>, at_least: bool) -> SizeAnswer {
        SizeAnswer {
            text: String::new(),
            containers,
            presses,
            at_least,
        }
    }

    #[test]
    fn a_ratio_is_exact_only_between_exact_answers_and_bounded_by_a_lower_bound() {
        let two = answer(Some(18), Some(2), false);
        let one = answer(Some(6), Some(1), false);
        let ratio = Ratio::of(&two, &one).unwrap();
        assert_eq!((ratio.value, ratio.text()), (1.5, "×1.50".to_string()));
        let every_two_press_layout_passes = answer(Some(24), Some(2), true);
        assert_eq!(
            Ratio::of(&every_two_press_layout_passes, &one)
                .unwrap()
                .text(),
            "×2.00 or more"
        );
        let every_one_press_layout_passes = answer(Some(12), Some(1), true);
        assert_eq!(
            Ratio::of(&two, &every_one_press_layout_passes)
                .unwrap()
                .text(),
            "×0.75 or less"
        );
        assert_eq!(
            Ratio::of(
                &every_two_press_layout_passes,
                &every_one_press_layout_passes
            ),
            None,
            "two lower bounds bound no ratio"
        );
        assert_eq!(Ratio::of(&answer(None, None, false), &one), None);
    }
}
