//! What the report says, in order, independent of the output format: the
//! Markdown, HTML and PDF exporters render the same elements.

use std::collections::BTreeMap;

use crate::agent_kind::{LearnedAgent, SweepAgent};
use crate::decision::{Looks, Target, Verdict};
use crate::metrics::Metric;
use crate::ppo::convergence::LEVELLED_OFF_SHARE;
use crate::report::analysis::{Analysis, VariantAnalysis};
use crate::report::beside::{self, Beside};
use crate::report::charts::{Chart, VariantCharts, TRACE_PICKED};
use crate::report::costs;
use crate::report::format;
use crate::report::headroom;
use crate::report::press_time;
use crate::report::tables::{self, Table, BASELINE_AGENTS, MAIN_AGENTS, PEAK_AGENTS};
use crate::report::theta_by_hour;
use crate::report::verdict::{presses_phrase, study_verdict};
use crate::report::wording::{self, describe_target};
use crate::scenario::{RateInterval, Scenario, ScenarioFile, ThetaCriterion};
use crate::sim::hours;
use crate::stats::CONFIDENCE_LEVEL;
use crate::sweep::Answer;

/// One piece of report content.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Element<'a> {
    /// Level 1 is the document title, level 2 a part (the sizing answer or a
    /// variant), level 3 a section within it.
    Heading(u8, String),
    Paragraph(String),
    /// How to read a section: after its heading in Markdown, after its
    /// tables and charts in the PDF, where a note between a heading and a
    /// table could strand both at the foot of a page.
    Note(String),
    Bullets(Vec<String>),
    Table(Table),
    Chart(&'a Chart),
}

/// Headings of the report's parts and sections, also checked by tests.
pub(crate) mod headings {
    pub const SUMMARY: &str = "Summary: how many containers the presses serve";
    pub const WORDS: &str = "The words this report uses";
    pub const SIZING: &str = "Sizing recommendation";
    pub const EVALUATIONS: &str = "Sizing evaluations per layout";
    pub const DEPLOYED: &str = "Controllers to install on evaluation shifts";
    pub const POPULATION: &str = "Typical trained controller on evaluation shifts";
    pub const PEAKS: &str = "Peak hits and actions per container";
    pub const THROUGHPUT: &str = "Throughput and press time";
    pub const OVERRIDE: &str = "What the override does";
    pub const THETA: &str = "Threshold study on tuning shifts";
    pub const THETA_TABLE: &str = "Threshold study: every θ";
    pub const THROUGHPUT_TABLE: &str = "Throughput and press time: every layout";
    pub const PRESS_TIME: &str = "Press time per press";
    pub const COSTS: &str = "Costs";
    pub const HEADROOM: &str = "Growth headroom: how much more material each layout holds";
    pub const THETA_BY_HOUR: &str = "θ by hour: a threshold that follows the day";
    pub const THETA_BY_HOUR_FIGURES: &str = "θ by hour: every paired figure";
    pub const TRACES: &str = "Sample volume traces";
    pub const TRAINING: &str = "Training of the policies";
    pub const BESIDE: &str = "Sizing answers";
    pub const PROTOCOL: &str = "Published protocol: best and median seed";
    /// Before each variant's tables in full, after every variant's body.
    pub const APPENDIX: &str = "Appendix";
}

/// The whole report; `charts` holds each variant's charts in analysis order.
pub(crate) fn document<'a>(
    scenario: &Scenario,
    analysis: &Analysis,
    charts: &'a [VariantCharts],
    beside: Option<&Beside>,
) -> Vec<Element<'a>> {
    let mut elements = vec![Element::Heading(
        1,
        format!("Sweep report: {}", scenario.file.name),
    )];
    if !analysis.completeness.is_complete() {
        elements.push(Element::Heading(
            2,
            format!("Warning: {}", analysis.completeness.text()),
        ));
        elements.push(Element::Paragraph(
            "This store does not hold the whole sweep (a killed run or a single shard): every \
             layout whose evaluation is missing or unfinished counts as too close to call. Resume the \
             sweep (rerunning it resumes), or merge the shards, to finish it."
                .into(),
        ));
    }
    if analysis.episodes == 0 {
        elements.push(Element::Bullets(overview(scenario, analysis)));
        elements.push(Element::Paragraph(
            "The sweep has no episodes yet: there is nothing to report.".into(),
        ));
        return elements;
    }
    summary_part(&mut elements, scenario, analysis, charts);
    // The overview describes this study's summary; the other study's
    // answers follow it as their own section.
    elements.push(Element::Bullets(overview(scenario, analysis)));
    if let Some(beside) = beside {
        beside_part(&mut elements, scenario, beside);
    }
    training_part(&mut elements, analysis);
    sizing_part(&mut elements, scenario, analysis);
    for (index, (variant, charts)) in analysis.variants.iter().zip(charts).enumerate() {
        variant_part(&mut elements, scenario, variant, index == 0, charts);
    }
    for (variant, charts) in analysis.variants.iter().zip(charts) {
        appendix_part(
            &mut elements,
            scenario,
            analysis.policy_seeds,
            variant,
            charts,
        );
    }
    elements
}

fn overview(scenario: &Scenario, analysis: &Analysis) -> Vec<String> {
    let file = &scenario.file;
    let mut layouts: Vec<String> = Vec::new();
    let mut agents: Vec<SweepAgent> = Vec::new();
    for variant in &analysis.variants {
        for layout in &variant.layouts {
            if !layouts.contains(&layout.name) {
                layouts.push(layout.name.clone());
            }
        }
        for agent in &variant.agents {
            if !agents.contains(agent) {
                agents.push(*agent);
            }
        }
    }
    let hash: String = scenario.hash.chars().take(16).collect();
    let looks = Looks::new(&file.sizing);
    let planner = &file.planner;
    let planned = agents.iter().any(|a| a.plans());
    let mut lines = vec![
        format!("Scenario: {} ({}), hash {hash}", file.name, scenario.source),
        format!(
            "Results: {} cells, {} episodes ({})",
            analysis.cells,
            analysis.episodes,
            analysis.completeness.text()
        ),
        format!(
            "Variants: {} (the first is the main one)",
            join(analysis.variants.iter().map(|v| v.name.clone()))
        ),
        format!("Layouts: {}", join(layouts)),
        format!("Agents: {}", join(agents.iter().map(SweepAgent::to_string))),
        tuning_line(file, analysis.policy_seeds),
        format!(
            "Evaluation: fresh shifts of {} h ({} steps of {} s), looks after {} shifts, {:.2}% intervals at each look; volumes in {}",
            format::number(hours(file.episode.steps as f64, file.episode.dt), 2),
            file.episode.steps,
            file.episode.dt,
            join(looks.sizes.iter().map(|n| n.to_string())),
            100.0 * looks.level(),
            scenario.volume_unit,
        ),
        format!(
            "Statistics: {:.0}% intervals in the tables ({} for the overflow rate, a bootstrap over shifts from {} resamples for pooled ratios, Student's t for means); critical limit = higher peak + {}",
            100.0 * CONFIDENCE_LEVEL,
            rate_text(file.sizing.rate_interval),
            file.sweep.bootstrap_resamples,
            file.evaluation.safety_margin,
        ),
    ];
    let learned: Vec<LearnedAgent> = LearnedAgent::ALL
        .into_iter()
        .filter(|&l| agents.iter().any(|a| a.learned() == Some(l)))
        .collect();
    // What the seeds themselves record, not the flags of the sweep: a
    // budget asked for without --train-missing trains nothing.
    let shorter: Vec<String> = learned
        .iter()
        .flat_map(|&agent| {
            let total = agent.schedule(scenario).total_budget();
            let mut layouts: BTreeMap<String, Vec<&str>> = BTreeMap::new();
            for t in analysis
                .training
                .iter()
                .filter(|t| t.agent == agent && t.fewest() < total)
            {
                layouts.entry(t.steps_text()).or_default().push(&t.layout);
            }
            layouts.into_iter().map(move |(steps, layouts)| {
                format!("{} {steps} on {}", agent.name(), layouts.join(", "))
            })
        })
        .collect();
    if !shorter.is_empty() {
        let scheduled: Vec<String> = learned
            .iter()
            .map(|agent| {
                format!(
                    "{} {}",
                    agent.name(),
                    agent.schedule(scenario).total_budget()
                )
            })
            .collect();
        lines.push(format!(
            "Policies: trained for fewer env steps per seed than the scenario's schedule ({}), as the seeds record: {}; whether their returns had converged is under \"{}\"",
            join(scheduled),
            shorter.join("; "),
            headings::TRAINING
        ));
    }
    if planned {
        lines.push(format!(
            "Planner: {} rollouts × {} steps per candidate, then {}; candidates from {} × the lower peak; score = phase-{} reward per empty − {} per overflow − {} per safety-limit violation − {} per collision step",
            planner.rollouts,
            planner.horizon,
            planner.base,
            planner.min_fill,
            planner.reward_phase,
            planner.overflow_penalty,
            planner.safety_penalty,
            planner.collision_penalty,
        ));
    }
    lines
}

/// How θ\* and the deployed seed were chosen on the common tuning shifts.
fn tuning_line(file: &ScenarioFile, policy_seeds: u64) -> String {
    format!(
        "Tuning: every θ and policy seed ({policy_seeds} seeds) on the same {} shifts; θ grid {}; {}",
        file.evaluation.rollouts,
        join(file.collision.theta_grid.iter().map(|t| format::theta(*t))),
        match file.sweep.theta_star {
            ThetaCriterion::Targets => format!(
                "θ* chosen to {}; the seed to install (a rule's θ under the override) by a race on up to {} common tuning shifts, risk before volume",
                criterion_text(ThetaCriterion::Targets),
                file.sweep.race_budget
            ),
            other => format!("θ* and the seed to install chosen to {}", criterion_text(other)),
        }
    )
}

fn rate_text(rate: RateInterval) -> &'static str {
    match rate {
        RateInterval::Wilson => "Wilson",
        RateInterval::ClopperPearson => "Clopper–Pearson",
    }
}

fn criterion_text(criterion: ThetaCriterion) -> &'static str {
    match criterion {
        ThetaCriterion::Targets => {
            "meet every sizing target with the most volume (`sweep.theta_star = \"targets\"`)"
        }
        ThetaCriterion::MinCv => {
            "have the lowest CV of collision steps (the published rule, `sweep.theta_star = \"min_cv\"`)"
        }
        ThetaCriterion::MinCollisions => {
            "have the fewest mean collision steps (`sweep.theta_star = \"min_collisions\"`)"
        }
    }
}

fn join(items: impl IntoIterator<Item = String>) -> String {
    items.into_iter().collect::<Vec<_>>().join(", ")
}

fn summary_part<'a>(
    elements: &mut Vec<Element<'a>>,
    scenario: &Scenario,
    analysis: &Analysis,
    charts: &'a [VariantCharts],
) {
    let Some(main) = analysis.variants.first() else {
        return;
    };
    elements.push(Element::Heading(2, headings::SUMMARY.into()));
    elements.push(Element::Paragraph(study_verdict(scenario, main).text));
    elements.push(Element::Paragraph(format!(
        "How many containers can {} serve (variant {})? Per agent: the largest N \
         whose fresh evaluation shifts show, at every N up to it, every target met with the \
         whole interval; \"{}\" asks the same of the trained seeds taken in \
         turn. The binding target is the one closest to its limit at that N. Targets: {}.",
        presses_phrase(scenario, main),
        main.name,
        Answer::Population.label(),
        join(
            Target::ALL
                .iter()
                .map(|&t| wording::target_in_plant_terms(t, scenario))
        )
    )));
    push_table(elements, tables::summary(analysis), "No agent has results.");
    if let Some(costs) = &scenario.file.costs {
        elements.push(Element::Paragraph(costs::summary_line(main, costs)));
    }
    let main_charts = charts.first();
    elements.extend(
        main_charts
            .into_iter()
            .flat_map(|c| &c.decision)
            .map(Element::Chart),
    );
    elements.push(Element::Heading(3, headings::WORDS.into()));
    elements.push(Element::Bullets(glossary(scenario)));
    elements.extend(
        main_charts
            .and_then(|c| c.sizing.as_ref())
            .map(Element::Chart),
    );
}

/// The report's terms in plant words, defined once.
fn glossary(scenario: &Scenario) -> Vec<String> {
    let sizing = &scenario.file.sizing;
    let one_in = |rate: f64| {
        if rate > 0.0 {
            format!(", one stopped shift in {:.0}", 1.0 / rate)
        } else {
            String::new()
        }
    };
    vec![
        format!(
            "{}: the rule, or the trained seed, with its override threshold, chosen on tuning shifts and judged on fresh ones: what the plant installs; {}: every trained seed in turn, what training gives on average.",
            wording::capitalised(Answer::Deployed.label()),
            wording::capitalised(Answer::Population.label())
        ),
        format!(
            "Overflow rate: the share of shifts stopped by a container running over (limit {}{}).",
            format::number(sizing.max_overflow_rate, 3),
            one_in(sizing.max_overflow_rate)
        ),
        "Collision step: a minute in which every press is busy while a container waits at its higher peak; in hours, the queueing time.".into(),
        "Higher-peak bale: an empty within tolerance of the container's higher ideal volume, the best bale.".into(),
        format!(
            "{}: the shifts run up to the cap cannot tell pass from fail (the statistics' \"undecided\"); it never counts as a pass.",
            wording::capitalised(wording::verdict_word(Verdict::Undecided))
        ),
        "Override threshold θ: the collision probability above which the collision model overrides \"wait\" with an empty.".into(),
        format!(
            "NbMp (e.g. 12b2p): a layout of N containers sharing M presses ({}); volumes are in {}.",
            wording::layout_words("12b2p"),
            scenario.volume_unit
        ),
        "Press busy and free: hours per press within the shift, adding up to it; utilisation is the busy share.".into(),
    ]
}

/// Another study's sizing answers beside this one's (`--beside`).
fn beside_part(elements: &mut Vec<Element>, scenario: &Scenario, beside: &Beside) {
    elements.push(Element::Heading(
        3,
        format!("{}: beside {}", headings::BESIDE, beside.label),
    ));
    let here = format!(
        "{} (this study, variant {})",
        scenario.file.name, beside.variants[0]
    );
    let there = format!("{} (variant {})", beside.label, beside.variants[1]);
    let not_run = format!("not run in {}", beside.label);
    let rows = beside
        .rows
        .iter()
        .map(|row| {
            vec![
                row.agent.to_string(),
                row.answer.label().to_string(),
                beside::size_text(&row.here),
                row.there
                    .as_ref()
                    .map_or(not_run.clone(), beside::size_text),
                row.per_press_ratio.map_or("—".into(), |r| r.text()),
            ]
        })
        .collect();
    elements.push(Element::Table(Table {
        header: vec![
            "agent".into(),
            "answer".into(),
            here,
            there,
            "containers per press\n(ratio)".into(),
        ],
        rows,
    }));
    elements.push(Element::Note(format!(
        "Each study's own sizing answer, by its own targets and sequential evaluation \
         ({} is scenario `{}`). The ratio is containers per press here over there; \
         \"or more\" where every layout studied here passes (this study's answer is a lower \
         bound), \"or less\" where every layout studied there passes, — where an answer is \
         none, too close to call, or both are lower bounds.",
        beside.label, beside.scenario
    )));
    same_containers_part(elements, beside);
}

/// The same containers with the presses of each study: what a second
/// press buys the same plant, controller by controller.
fn same_containers_part(elements: &mut Vec<Element>, beside: &Beside) {
    if beside.same_containers.is_empty() {
        return;
    }
    elements.push(Element::Heading(
        4,
        format!("The same containers here and in {}", beside.label),
    ));
    let verdict = |(layout, verdict): &(String, Verdict)| {
        format!(
            "{} ({})",
            wording::verdict_word(*verdict),
            wording::layout_words(layout)
        )
    };
    let rows = beside
        .same_containers
        .iter()
        .map(|row| {
            vec![
                row.containers.to_string(),
                row.agent.to_string(),
                verdict(&row.here),
                verdict(&row.there),
            ]
        })
        .collect();
    elements.push(Element::Table(Table {
        header: vec![
            "containers".into(),
            "controller to install".into(),
            "this study".into(),
            beside.label.clone(),
        ],
        rows,
    }));
    elements.push(Element::Note(
        "Each study's verdict on its own evaluation shifts for the controller it would \
         install on that layout: the same containers with each study's presses."
            .into(),
    ));
}

/// Whether the learned agents' returns had stopped changing when their
/// training ended: a policy still rising was judged before its best.
fn training_part(elements: &mut Vec<Element>, analysis: &Analysis) {
    let Some(table) = tables::training(&analysis.training) else {
        return;
    };
    elements.push(Element::Heading(3, headings::TRAINING.into()));
    elements.push(Element::Table(table));
    elements.push(Element::Note(format!(
        "Task (phase-3) return per shift of each seed's argmax policy on its checkpoint \
         episodes during training: the last checkpoint's (mean ± SE over seeds) and each \
         seed's own gain over the last quarter of its budget, mean and 95% interval over \
         seeds. Levelled off: the whole interval within ±{:.0}% of the final return; still \
         rising or falling: the whole interval above or below 0; otherwise undecided. A \
         policy still rising would likely do better with a longer schedule.",
        100.0 * LEVELLED_OFF_SHARE
    )));
}

fn sizing_part(elements: &mut Vec<Element>, scenario: &Scenario, analysis: &Analysis) {
    let looks = Looks::new(&scenario.file.sizing);
    elements.push(Element::Heading(2, headings::SIZING.into()));
    elements.push(Element::Paragraph(format!(
        "θ* and the seed to install are chosen on tuning shifts; every figure below comes from \
         evaluation shifts drawn from a separate random stream. Each layout is evaluated in \
         batches: after {} shifts, and after twice as many each time up to {}, every target \
         is judged by its interval; a target passes when the whole interval is on the good \
         side of its limit and fails when it is wholly on the other side. The layout passes \
         when every target passes and fails as soon as one fails; when the cap is reached \
         first it is too close to call, which never counts as a pass. Each look uses a {:.2}% \
         interval so that over all {} looks a wrong verdict stays below {:.0}%. The \
         recommended N is the largest N such that it and every smaller studied N pass; the \
         next N says why it stops.",
        looks.sizes[0],
        looks.cap(),
        100.0 * looks.level(),
        looks.sizes.len(),
        100.0 * (1.0 - CONFIDENCE_LEVEL),
    )));
    elements.push(Element::Bullets(
        Target::ALL
            .iter()
            .map(|&t| format!("target: {}", describe_target(t, scenario)))
            .collect(),
    ));
    push_table(elements, tables::sizing(analysis), "No agent has results.");
    elements.push(Element::Note(format!(
        "Each layout's evaluation, target by target, is in the appendix ({}).",
        headings::EVALUATIONS
    )));
}

/// The interval note of the tables of evaluation shifts.
fn interval_note(scenario: &Scenario) -> String {
    format!(
        "Estimate [95% interval] over the evaluation shifts: the overflow rate with a {} \
         interval; safety %, deviation %, throughput (in volume and in bales per press-hour) \
         and higher-peak share pooled over shifts with a bootstrap over shifts (widened to \
         the Wilson interval of the pooled counts for safety and higher-peak share); other \
         figures as means per shift with a Student-t interval.",
        rate_text(scenario.file.sizing.rate_interval)
    )
}

/// How the headroom table reads, and which of its agents are judged on
/// inflow their training did not see.
fn headroom_note(scenario: &Scenario, variant: &VariantAnalysis) -> String {
    let which = match scenario.file.sizing.headroom.as_ref() {
        Some(h) if !h.containers.is_empty() => format!("the drift of {}", h.containers.join(", ")),
        _ => "every container's fill drift".to_string(),
    };
    format!(
        "Each controller to install, as chosen at today's inflow, on the same evaluation shifts \
         with {which} times k. \"holds – fails\" brackets the limit: the largest k shown to \
         meet every sizing target, and the smallest above it shown to fail one (\"what \
         fails\"); each k is judged like a layout, with the same looks and cap, and k between \
         them that the cap could not decide are too close to call. The search bisects the \
         multipliers, assuming more material never helps. {}",
        headroom::training_note(&variant.headroom)
    )
    .trim_end()
    .to_string()
}

/// What a variant's press outages are and what each kind of agent knows
/// of them, from the variant's settings; `None` without outages.
fn outages_note(scenario: &Scenario, variant: &str) -> Option<String> {
    let settings = scenario.variant(Some(variant)).ok()?;
    let outages = settings.outages_text()?;
    Some(format!(
        "Press outages in this variant: {outages}. A press that is down takes no request, and \
         a job it was pressing resumes after the outage (docs/model.md, \"Outages\"). The rule \
         agents and the override see which presses are down; the planner also knows the \
         maintenance schedule but not the breakdowns to come; the learned policies were trained \
         without outages and are evaluated as they are (they see a down press's timer only)."
    ))
}

/// A variant's press outages and what they cost, when it has any.
fn outages_part(elements: &mut Vec<Element>, scenario: &Scenario, variant: &VariantAnalysis) {
    let Some(note) = outages_note(scenario, &variant.name) else {
        return;
    };
    elements.push(Element::Paragraph(note));
    if let Some(table) = tables::evaluated(
        variant,
        Answer::Deployed,
        &[
            Metric::DownHours,
            Metric::DownOverflow,
            Metric::DownCollisions,
        ],
    ) {
        elements.push(Element::Table(table));
    }
}

/// The growth headroom's table and capacity chart, when it was searched.
fn headroom_part<'a>(
    elements: &mut Vec<Element<'a>>,
    scenario: &Scenario,
    variant: &VariantAnalysis,
    charts: &'a VariantCharts,
) {
    if let Some(table) = headroom::table(&variant.headroom) {
        section(
            elements,
            headings::HEADROOM,
            &headroom_note(scenario, variant),
        );
        elements.push(Element::Table(table));
        elements.extend(charts.headroom.iter().map(Element::Chart));
    }
}

/// The θ-by-hour studies' verdicts and schedule chart, when they ran.
fn theta_by_hour_part<'a>(
    elements: &mut Vec<Element<'a>>,
    scenario: &Scenario,
    variant: &VariantAnalysis,
    charts: &'a VariantCharts,
) {
    if variant.theta_by_hour.is_empty() {
        return;
    }
    section(
        elements,
        headings::THETA_BY_HOUR,
        &theta_by_hour::sweep_note(&variant.theta_by_hour, scenario),
    );
    elements.push(Element::Table(theta_by_hour::verdict_table(
        &variant.theta_by_hour,
    )));
    elements.extend(charts.theta_by_hour.iter().map(Element::Chart));
}

/// What a reader needs of a variant: the deployed policies' table and
/// every chart; the other tables are in its appendix.
fn variant_part<'a>(
    elements: &mut Vec<Element<'a>>,
    scenario: &Scenario,
    variant: &VariantAnalysis,
    is_main: bool,
    charts: &'a VariantCharts,
) {
    let main_note = if is_main { " (main)" } else { "" };
    elements.push(Element::Heading(
        2,
        format!("Variant {}{main_note}", variant.name),
    ));
    outages_part(elements, scenario, variant);
    let interval_note = interval_note(scenario);

    section(elements, headings::DEPLOYED, &interval_note);
    push_tables(
        elements,
        tables::deployed_targets(variant),
        "No evaluation results.",
    );

    if let Some(settings) = &scenario.file.costs {
        section(elements, headings::COSTS, &costs::note(settings));
        push_tables(
            elements,
            costs::tables(variant, settings),
            "No controller to install was evaluated in this variant.",
        );
    }

    headroom_part(elements, scenario, variant, charts);

    section(
        elements,
        headings::THROUGHPUT,
        &format!(
            "The controllers to install on evaluation shifts, with 95% intervals; the table is in the \
             appendix ({}).",
            headings::THROUGHPUT_TABLE
        ),
    );
    if charts.throughput.is_empty() {
        elements.push(Element::Paragraph("No results.".into()));
    }
    elements.extend(charts.throughput.iter().map(Element::Chart));

    section(
        elements,
        headings::OVERRIDE,
        "One policy with and without the collision override, on the same evaluation shifts: \
         the controller to install of each override agent at its θ*, and every trained PPO-CL seed \
         (where PPO-CL's population ran the same seeds and shifts). Each cell is the figure \
         without → with the override, then the paired difference (with minus without) and its \
         95% interval: an interval below 0 means the override lowers the figure on that policy.",
    );
    push_tables(
        elements,
        tables::override_effects(variant),
        "No override agent was evaluated with and without its override in this variant.",
    );
    elements.extend(charts.override_effect.iter().map(Element::Chart));

    section(
        elements,
        headings::THETA,
        &format!(
            "Per layout, every θ over every seed's tuning shifts with its 95% interval, each \
             override agent's θ* marked (the θ that {}) and the targets drawn; every figure is \
             in the appendix ({}).",
            criterion_text(scenario.file.sweep.theta_star),
            headings::THETA_TABLE
        ),
    );
    if charts.threshold.is_empty() {
        elements.push(Element::Paragraph(
            "No override agent in this variant.".into(),
        ));
    }
    if let Some(table) = tables::theta_ranges(variant) {
        elements.push(Element::Paragraph(format!(
            "θ* is one point of a choice that is often flat. The thresholds alike θ* are the \
             unbroken run of θ around it whose paired difference from θ* on the binding target \
             of the layout's evaluation (the same seeds on the same tuning and race shifts) has \
             a {:.0}% interval containing 0: the tuning shifts cannot tell them apart.",
            CONFIDENCE_LEVEL * 100.0
        )));
        elements.push(Element::Table(table));
    }
    elements.extend(charts.threshold.iter().map(Element::Chart));

    theta_by_hour_part(elements, scenario, variant, charts);

    section(
        elements,
        headings::TRACES,
        &format!(
            "One evaluation shift per agent's controller to install on the largest layout. Each line \
             is a container's volume minus its higher peak: 0 is the higher peak, +{} the \
             critical limit. In colour the {TRACE_PICKED} containers that came closest to their \
             capacity, the legend says how close; the others in grey.",
            scenario.file.evaluation.safety_margin
        ),
    );
    if charts.traces.is_empty() {
        elements.push(Element::Paragraph(
            "No trace was stored for this variant.".into(),
        ));
    }
    elements.extend(charts.traces.iter().map(Element::Chart));
}

/// A variant's tables in full: the sizing evaluations, the trained seeds
/// as a population, peaks, throughput, every θ, and the published
/// protocol's best and median seeds.
fn appendix_part<'a>(
    elements: &mut Vec<Element<'a>>,
    scenario: &Scenario,
    policy_seeds: u64,
    variant: &VariantAnalysis,
    charts: &'a VariantCharts,
) {
    elements.push(Element::Heading(
        2,
        format!("{}: variant {} in full", headings::APPENDIX, variant.name),
    ));
    let interval_note = interval_note(scenario);
    section(
        elements,
        headings::EVALUATIONS,
        "The deciding target is the failing or too-close-to-call one, or for a pass the one closest \
         to its limit; its interval is at the looks' level.",
    );
    push_table(elements, tables::evaluations(variant), "No results.");

    section(
        elements,
        headings::POPULATION,
        &format!(
            "The trained seeds in turn (shift j runs seed j mod {}), at the θ* chosen over \
             every seed's tuning shifts. {}",
            policy_seeds, interval_note
        ),
    );
    push_tables(
        elements,
        tables::population_targets(variant),
        "No learned agent in this variant.",
    );

    section(
        elements,
        headings::PEAKS,
        "The controllers to install on evaluation shifts. Higher/lower peak hits is Σ higher-peak hits \
         / Σ lower-peak hits (n/a without a lower-peak hit). Empties and lost requests are per \
         container per shift.",
    );
    push_table(elements, tables::peaks(variant), &no_data(&PEAK_AGENTS));

    section(elements, headings::THROUGHPUT_TABLE, &interval_note);
    push_tables(elements, tables::throughput(variant), "No results.");
    if let Some(table) = press_time::table(variant) {
        section(
            elements,
            headings::PRESS_TIME,
            "Layouts of several presses: each press's hours within the shift under the \
             controller to install (a request goes to the free press of lowest number), busy and free \
             adding up to the shift, as means per shift with a Student-t interval. The tables \
             above give the mean press.",
        );
        elements.push(Element::Table(table));
    }

    section(
        elements,
        headings::THETA_TABLE,
        &format!(
            "Every θ over every seed's tuning shifts, estimate [95% interval]. ✓ marks the \
             sweep's θ*, the θ that {}; \"cv\" marks the published rule's θ* (lowest CV of \
             collision steps).",
            criterion_text(scenario.file.sweep.theta_star)
        ),
    );
    push_table(
        elements,
        tables::theta_curve(variant),
        "No override agent in this variant.",
    );
    if let Some(first) = variant.theta_by_hour.first() {
        section(
            elements,
            headings::THETA_BY_HOUR_FIGURES,
            &format!(
                "Per layout and override agent, on {} evaluation shifts that the constant θ and \
                 the schedule share: schedule − constant, paired shift by shift, with {:.2}% \
                 intervals (95% over the six figures together).",
                first.settings.evaluation_shifts,
                100.0 * first.level
            ),
        );
        for study in &variant.theta_by_hour {
            elements.push(Element::Paragraph(format!(
                "{} ({}):",
                study.layout, study.agent
            )));
            elements.push(Element::Table(theta_by_hour::figure_table(
                study,
                &scenario.volume_unit,
            )));
        }
    }

    let seed_note = format!(
        "The published method's protocol, kept for comparison with the paper: {} seeds × {} \
         tuning shifts, θ* by the lowest CV of collision steps, each seed scored by its mean \
         collision steps; the best seed has the fewest, the median seed is the median of the \
         others. Seeds and θ* are chosen on the very shifts shown, so these figures are biased \
         in the agents' favour. Cells are mean ± std over that seed's shifts.",
        policy_seeds, scenario.file.evaluation.rollouts
    );
    section(elements, headings::PROTOCOL, &seed_note);
    push_table(elements, tables::main(variant), &no_data(&MAIN_AGENTS));
    push_tables(
        elements,
        tables::baselines(variant),
        &no_data(&BASELINE_AGENTS),
    );
    elements.extend(charts.cv_theta.iter().map(Element::Chart));
}

fn section(elements: &mut Vec<Element>, heading: &str, note: &str) {
    elements.push(Element::Heading(3, heading.into()));
    elements.push(Element::Note(note.into()));
}

fn push_table(elements: &mut Vec<Element>, table: Option<Table>, missing: &str) {
    elements.push(match table {
        Some(table) => Element::Table(table),
        None => Element::Paragraph(missing.into()),
    });
}

fn push_tables(elements: &mut Vec<Element>, tables: Vec<Table>, missing: &str) {
    if tables.is_empty() {
        elements.push(Element::Paragraph(missing.into()));
    }
    elements.extend(tables.into_iter().map(Element::Table));
}

fn no_data(agents: &[SweepAgent]) -> String {
    format!(
        "No results for {} in this variant.",
        join(agents.iter().map(SweepAgent::to_string))
    )
}
