//! A variant's sizing answers (docs/sweep.md, "Enough shifts to decide"):
//! where each agent's evaluation of each answer stands on each layout, by
//! the sweep plan's group statuses, and the sizing walk over them
//! ([`recommend_size`]).

use std::collections::BTreeMap;

use crate::agent_kind::SweepAgent;
use crate::decision::{
    recommend_size, EvaluationState, LayoutEvaluation, Sequential, SizingVerdict,
};
use crate::sweep::plan::Choice;
use crate::sweep::{Answer, GroupKey, GroupStatus};

/// An agent's sizing for one answer in one variant.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentSizing {
    pub agent: SweepAgent,
    pub answer: Answer,
    /// By layout size.
    pub evaluations: Vec<LayoutEvaluation>,
    pub verdict: SizingVerdict,
}

/// Every agent's sizing in variant `variant`, per agent its answers in the
/// plan's order; `shifts` counts the evaluation shifts stored for a group
/// and answer.
pub(crate) fn variant_sizing(
    statuses: &BTreeMap<GroupKey, GroupStatus>,
    variant: &str,
    agents: &[SweepAgent],
    shifts: impl Fn(&GroupKey, Answer) -> usize,
) -> Vec<AgentSizing> {
    let mut sizing = Vec::new();
    for &agent in agents {
        let groups: Vec<(&GroupKey, &GroupStatus)> = statuses
            .iter()
            .filter(|(g, _)| g.variant == variant && g.agent == agent)
            .collect();
        let answers = groups
            .first()
            .map_or(&[][..], |(g, _)| crate::sweep::plan::answers(g));
        for &answer in answers {
            let mut evaluations: Vec<LayoutEvaluation> = groups
                .iter()
                .map(|(group, status)| {
                    layout_evaluation(group, status, answer, shifts(group, answer))
                })
                .collect();
            evaluations.sort_by(|a, b| {
                a.containers
                    .cmp(&b.containers)
                    .then_with(|| a.layout.cmp(&b.layout))
            });
            let verdict = recommend_size(&evaluations.iter().collect::<Vec<_>>());
            sizing.push(AgentSizing {
                agent,
                answer,
                evaluations,
                verdict,
            });
        }
    }
    sizing
}

/// Where `answer` stands on `group`'s layout, with `shifts` of its
/// evaluation stored.
fn layout_evaluation(
    group: &GroupKey,
    status: &GroupStatus,
    answer: Answer,
    shifts: usize,
) -> LayoutEvaluation {
    let (seed, theta, race, state) = match status {
        GroupStatus::Tuning { missing } | GroupStatus::Racing { missing } => (
            None,
            None,
            None,
            EvaluationState::Untuned {
                missing_cells: missing.len(),
            },
        ),
        GroupStatus::Evaluating {
            choice, answers, ..
        } => {
            let Choice {
                theta,
                deployed,
                race,
            } = choice;
            let (seed, theta, race) = match answer {
                Answer::Deployed => (
                    group.agent.learned().map(|_| deployed.seed),
                    deployed.theta,
                    race.as_ref().map(|r| r.outcome.summary(r.entrants.len())),
                ),
                Answer::Population => (None, *theta, None),
            };
            let state = match answers.iter().find(|(a, _)| *a == answer) {
                Some((_, Sequential::Done(assessment))) => EvaluationState::Finished {
                    assessment: assessment.clone(),
                },
                _ => EvaluationState::Unfinished { shifts },
            };
            (seed, theta, race, state)
        }
    };
    LayoutEvaluation {
        layout: group.layout.clone(),
        containers: group.containers,
        seed,
        theta,
        race,
        shifts,
        state,
    }
}
