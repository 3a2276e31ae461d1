//! Making the inputs a sweep finds missing ([`missing_inputs`]): training
//! the seeds of its learned agents and fitting its collision models
//! (`sweep --train-missing`), and the commands that make each by hand.

use std::path::Path;

use super::grid::Grid;
use super::growth::MissingForGrowth;
use super::run::{missing_inputs, MissingInput, PolicySeeds};
use crate::agent::{Baseline, Policy};
use crate::agent_kind::SweepAgent;
use crate::collision::make::{make_model, ModelProgress, BACKGROUND_POLICY};
use crate::ppo::job::{train_seeds, TrainingProgress};
use crate::scenario::Scenario;

/// Trains missing seeds and fits missing collision models in `models`;
/// refused ones (damaged, or of another facility) only with `force`, and
/// otherwise refuses before training anything.
pub fn make_missing_inputs(
    scenario: &Scenario,
    grid: &Grid,
    models: &Path,
    force: bool,
    training: &dyn TrainingProgress,
    fitting: &dyn ModelProgress,
) -> anyhow::Result<()> {
    let missing = missing_inputs(scenario, grid, models)?;
    let refused: Vec<String> = missing
        .iter()
        .flat_map(|input| match input {
            MissingInput::Policies(seeds) => seeds
                .refused
                .iter()
                .map(|(seed, why)| format!("  {} seed {seed}: {why}", seeds.dir.display()))
                .collect(),
            MissingInput::CollisionModel {
                refused: Some(why), ..
            } => vec![format!("  {why}")],
            MissingInput::CollisionModel { .. } => Vec::new(),
        })
        .collect();
    anyhow::ensure!(
        force || refused.is_empty(),
        "--train-missing would replace models that exist but are refused; add --force to replace them, or point --models at another folder:\n{}",
        refused.join("\n")
    );
    for input in &missing {
        make(input, scenario, grid, training, fitting)?;
    }
    Ok(())
}

/// Trains the seeds of `input`, or fits its collision model.
fn make(
    input: &MissingInput,
    scenario: &Scenario,
    grid: &Grid,
    training: &dyn TrainingProgress,
    fitting: &dyn ModelProgress,
) -> anyhow::Result<()> {
    match input {
        MissingInput::Policies(absent) => train_seeds(
            scenario,
            &scenario.layout(&absent.layout)?,
            absent.agent,
            &grid.schedule(absent.agent, scenario),
            &absent.seeds,
            &absent.dir,
            training,
        ),
        MissingInput::CollisionModel { layout, path, .. } => {
            let mut rule = Baseline::new(BACKGROUND_POLICY);
            make_model(
                scenario,
                &scenario.layout(layout)?,
                path,
                |env| rule.act(env),
                fitting,
            )
            .map(|_| ())
        }
    }
}

/// How a sweep makes the inputs of a layout its range grows into.
pub struct GrowthInputs<'a> {
    /// Train missing policies too (`sweep --train-missing`); missing
    /// collision models are always fitted (a minute at most).
    pub train_missing: bool,
    /// Replace refused models.
    pub force: bool,
    pub training: &'a dyn TrainingProgress,
    pub fitting: &'a dyn ModelProgress,
}

/// Makes what the groups of `grid` (one grown layout) lack, as `how`
/// allows: policies first, then the collision model if an override agent
/// has its policies; what is still missing, per agent, with the command
/// that makes it.
pub fn make_growth_inputs(
    scenario: &Scenario,
    grid: &Grid,
    models: &Path,
    how: &GrowthInputs,
) -> anyhow::Result<Vec<MissingForGrowth>> {
    let mut missing = missing_inputs(scenario, grid, models)?;
    let trainable = |input: &MissingInput| match input {
        MissingInput::Policies(absent) => {
            how.train_missing && (how.force || absent.refused.is_empty())
        }
        MissingInput::CollisionModel { .. } => false,
    };
    if missing.iter().any(trainable) {
        for input in missing.iter().filter(|i| trainable(i)) {
            make(input, scenario, grid, how.training, how.fitting)?;
        }
        missing = missing_inputs(scenario, grid, models)?;
    }
    let lacks_policies = |missing: &[MissingInput], agent: SweepAgent| {
        missing
            .iter()
            .any(|i| matches!(i, MissingInput::Policies(_)) && needs(agent, i))
    };
    let model_needed = grid
        .agents
        .iter()
        .any(|&a| a.uses_override() && !lacks_policies(&missing, a));
    let fittable = |input: &MissingInput| match input {
        MissingInput::CollisionModel { refused, .. } => {
            model_needed && (how.force || refused.is_none())
        }
        MissingInput::Policies(_) => false,
    };
    if missing.iter().any(fittable) {
        for input in missing.iter().filter(|i| fittable(i)) {
            make(input, scenario, grid, how.training, how.fitting)?;
        }
        missing = missing_inputs(scenario, grid, models)?;
    }
    let layout = grid.layouts.first().map_or(String::new(), |l| l.0.clone());
    Ok(grid
        .agents
        .iter()
        .filter_map(|&agent| {
            // Growth fits an absent collision model once the policies exist.
            let waits_for_policies = lacks_policies(&missing, agent);
            let needed: Vec<&MissingInput> = missing
                .iter()
                .filter(|i| needs(agent, i))
                .filter(|i| {
                    !(waits_for_policies
                        && matches!(i, MissingInput::CollisionModel { refused: None, .. }))
                })
                .collect();
            (!needed.is_empty()).then(|| MissingForGrowth {
                layout: layout.clone(),
                agent,
                inputs: needed
                    .iter()
                    .map(|i| match i {
                        MissingInput::Policies(_) => "trained policies",
                        MissingInput::CollisionModel { .. } => "collision model",
                    })
                    .collect::<Vec<_>>()
                    .join(" or "),
                command: needed
                    .iter()
                    .map(|i| make_command(i, scenario, grid))
                    .collect::<Vec<_>>()
                    .join(" && "),
            })
        })
        .collect())
}

/// Whether `agent` runs on `input`: its own policies, or any collision
/// model when it uses the override.
fn needs(agent: SweepAgent, input: &MissingInput) -> bool {
    match input {
        MissingInput::Policies(absent) => agent.learned() == Some(absent.agent),
        MissingInput::CollisionModel { .. } => agent.uses_override(),
    }
}

/// What is missing or refused and the commands that make it, on indented
/// lines.
pub fn how_to_make(input: &MissingInput, scenario: &Scenario, grid: &Grid) -> String {
    let (what, why) = match input {
        MissingInput::Policies(absent) => (
            format!("{} seeds {:?}", absent.dir.display(), absent.seeds),
            absent
                .refused
                .iter()
                .map(|(seed, why)| format!("seed {seed} is refused: {why}"))
                .collect(),
        ),
        MissingInput::CollisionModel { path, refused, .. } => (
            path.display().to_string(),
            refused.iter().cloned().collect::<Vec<_>>(),
        ),
    };
    let why: String = why.iter().map(|line| format!("\n    {line}")).collect();
    format!(
        "  {what}{why}\n    make it with: {}",
        make_command(input, scenario, grid)
    )
}

/// The command that makes `input` (replacing refused models).
fn make_command(input: &MissingInput, scenario: &Scenario, grid: &Grid) -> String {
    match input {
        MissingInput::Policies(absent) => {
            let force = if absent.refused.is_empty() {
                ""
            } else {
                " --force"
            };
            format!("{}{force}", train_command(absent, scenario, grid))
        }
        MissingInput::CollisionModel {
            layout,
            path,
            refused,
        } => {
            let flag = scenario.scenario_flag();
            format!(
                "bunkerlab collision generate{flag} --layout {layout} --out data/cm-{layout}.bin && bunkerlab collision fit{flag} --data data/cm-{layout}.bin --out {}{}",
                path.display(),
                if refused.is_some() { " --force" } else { "" }
            )
        }
    }
}

/// The command that trains all the grid's seeds of the agent of
/// `policies` (a sweep uses seeds `0..grid.seeds`) into their folder.
pub fn train_command(policies: &PolicySeeds, scenario: &Scenario, grid: &Grid) -> String {
    format!(
        "bunkerlab train{} --layout {} --agent {} --seeds 0..{}{} --out {}",
        scenario.scenario_flag(),
        policies.layout,
        policies.agent.name(),
        grid.seeds,
        grid.training_budget
            .map_or(String::new(), |budget| format!(" --budget {budget}")),
        policies.dir.display()
    )
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use super::*;
    use crate::agent_kind::LearnedAgent;

    fn study() -> (Scenario, Grid) {
        let scenario = Scenario::embedded();
        let mut grid = Grid::from_scenario(&scenario, Some("4b1p"), None, None).unwrap();
        grid.seeds = 3;
        (scenario, grid)
    }

    fn seeds(refused: Vec<(u64, String)>) -> PolicySeeds {
        PolicySeeds {
            layout: "4b1p".into(),
            agent: LearnedAgent::PpoCl,
            dir: PathBuf::from("models/4b1p/ppo-cl"),
            seeds: vec![1, 2],
            refused,
        }
    }

    #[test]
    fn missing_seeds_are_made_by_training_all_of_the_grids() {
        let (scenario, grid) = study();
        assert_eq!(
            how_to_make(&MissingInput::Policies(seeds(Vec::new())), &scenario, &grid),
            "  models/4b1p/ppo-cl seeds [1, 2]\n    make it with: bunkerlab train --layout 4b1p --agent ppo-cl --seeds 0..3 --out models/4b1p/ppo-cl"
        );
        let mut quick = grid.clone();
        quick.set_training_budget(6144, &scenario).unwrap();
        assert_eq!(
            how_to_make(&MissingInput::Policies(seeds(Vec::new())), &scenario, &quick),
            "  models/4b1p/ppo-cl seeds [1, 2]\n    make it with: bunkerlab train --layout 4b1p --agent ppo-cl --seeds 0..3 --budget 6144 --out models/4b1p/ppo-cl"
        );
        let refused = seeds(vec![(2, "damaged".into())]);
        assert_eq!(
            how_to_make(&MissingInput::Policies(refused), &scenario, &grid),
            "  models/4b1p/ppo-cl seeds [1, 2]\n    seed 2 is refused: damaged\n    make it with: bunkerlab train --layout 4b1p --agent ppo-cl --seeds 0..3 --out models/4b1p/ppo-cl --force"
        );
    }

    #[test]
    fn a_missing_collision_model_is_generated_then_fitted() {
        let (scenario, grid) = study();
        let model = |refused: Option<&str>| MissingInput::CollisionModel {
            layout: "4b1p".into(),
            path: PathBuf::from("models/cm-4b1p.json"),
            refused: refused.map(String::from),
        };
        assert_eq!(
            how_to_make(&model(None), &scenario, &grid),
            "  models/cm-4b1p.json\n    make it with: bunkerlab collision generate --layout 4b1p --out data/cm-4b1p.bin && bunkerlab collision fit --data data/cm-4b1p.bin --out models/cm-4b1p.json"
        );
        assert!(how_to_make(&model(Some("of another facility")), &scenario, &grid).ends_with(
            "\n    of another facility\n    make it with: bunkerlab collision generate --layout 4b1p --out data/cm-4b1p.bin && bunkerlab collision fit --data data/cm-4b1p.bin --out models/cm-4b1p.json --force"
        ));
    }

    #[test]
    fn refused_models_are_replaced_only_when_forced() {
        let (scenario, grid) = study();
        let models = tempfile::tempdir().unwrap();
        let dir = crate::ppo::artifacts::policy_dir(models.path(), "4b1p", LearnedAgent::PpoCl);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("seed0.json"), "not a record").unwrap();
        let error = make_missing_inputs(&scenario, &grid, models.path(), false, &Silent, &Silent)
            .unwrap_err()
            .to_string();
        assert!(
            error.starts_with(
                "--train-missing would replace models that exist but are refused; add --force"
            ) && error.contains(&format!("  {} seed 0: ", dir.display())),
            "{error}"
        );
    }

    /// Shows nothing; a refused run reports nothing either.
    struct Silent;

    impl TrainingProgress for Silent {
        fn planned(&self, _: &crate::ppo::job::TrainingPlan) {
            panic!("nothing is trained");
        }
        fn seed_started(&self, _: u64) {}
        fn seed_advanced(&self, _: u64, _: u64, _: u64) {}
        fn seed_finished(&self, _: u64, _: &crate::ppo::artifacts::PolicyMeta) {}
        fn finished(&self, _: &crate::ppo::job::TrainingPlan) {}
    }

    impl ModelProgress for Silent {
        fn making(&self, _: &str) {
            panic!("nothing is fitted");
        }
        fn background_measured(
            &self,
            _: &crate::facility::Layout,
            _: &crate::collision::data::BackgroundLoad,
        ) {
        }
        fn generating(&self, _: u64) {}
        fn simulated(&self, _: u64) {}
        fn generated(&self) {}
    }
}
