//! Press outages (docs/model.md, "Outages"): a down press takes nothing,
//! maintenance windows are honoured, breakdowns come from their own stream,
//! and without outages nothing changes.

use std::sync::Arc;

use crate::common::*;
use bunkerlab::agent::{Baseline, Policy};
use bunkerlab::agent_kind::BaselineKind;
use bunkerlab::facility::Layout;
use bunkerlab::metrics::{EpisodeMetrics, Metric};
use bunkerlab::scenario::{Scenario, ScenarioError, EMBEDDED_ROSTER, EMBEDDED_SCENARIO};
use bunkerlab::sim::{
    Breakdowns, DurationLaw, Env, EnvConfig, MaintenanceWindow, Outages, Press, Step,
};

/// One window of press `press` (from 0) over seconds `start..end`.
fn window(press: usize, start: f64, end: f64) -> Outages {
    Outages {
        maintenance: vec![MaintenanceWindow { press, start, end }],
        breakdowns: Vec::new(),
    }
}

fn env_of(presses: usize, containers: usize, outages: Outages) -> Env {
    let config = EnvConfig {
        outages,
        ..paper_config()
    };
    let specs = (0..containers)
        .map(|i| container(&format!("c{i}"), 0.001, 0.0))
        .collect();
    let layout = Layout::new("test".into(), specs).with_presses(presses);
    Env::new(Arc::new(layout), Arc::new(config))
}

fn record(metrics: &mut EpisodeMetrics, env: &Env, action: usize, step: &Step) {
    metrics.record(env.layout(), env.config(), 5.0, action, step);
}

#[test]
fn a_down_press_takes_no_request_and_the_downtime_counts_its_steps() {
    // Steps of 60 s: the window 120 s to 300 s covers steps 2, 3 and 4.
    let mut env = env_of(1, 2, window(0, 120.0, 300.0));
    env.reset(3);
    env.set_state(&[15.0, 12.0], &[Press::default()]);
    let mut metrics = EpisodeMetrics::new(2, 1, 60.0);
    let mut down_steps = Vec::new();
    let mut obs = vec![0.0f32; 3 * 2 + 1];
    for t in 0..8 {
        let down = env.presses()[0].is_down();
        if down {
            env.observe(&mut obs);
            // Downtime left (and no job) over the longest press time, clipped.
            let expected = (env.presses()[0].free_in() / env.layout().max_press_time).min(1.0);
            assert_eq!(obs[2], expected as f32);
            assert!(!env.a_press_is_free());
            assert_eq!(env.first_press_free_in(), (5 - t) as f64 * 60.0);
        }
        let before = env.volumes()[0];
        let action = usize::from(down);
        let step = env.step(action);
        record(&mut metrics, &env, action, &step);
        assert_eq!(step.events.is_down(0), down, "step {t}");
        if down {
            down_steps.push(t);
            assert!(
                step.events.invalid_request,
                "step {t}: a request to a down press is lost"
            );
            assert_eq!(step.events.emptied, None);
            assert_eq!(step.events.idle_presses, 0);
            assert!(env.volumes()[0] > before, "the container keeps filling");
        }
    }
    assert_eq!(down_steps, [2, 3, 4]);
    assert_eq!(metrics.value(Metric::DownHours), 3.0 * 60.0 / 3600.0);
    assert_eq!(metrics.value(Metric::InvalidRequests), 3.0);
    assert_eq!(metrics.value(Metric::DownOverflow), 0.0);
    assert_eq!(env.outage_steps(0), [(2, 5)]);
}

#[test]
fn a_request_goes_to_the_press_that_is_free_and_up() {
    // Press 0 down in steps 0 to 9: the request goes to press 1.
    let mut env = env_of(2, 2, window(0, 0.0, 600.0));
    env.reset(1);
    assert!(env.presses()[0].is_down());
    env.set_state(&[15.0, 12.0], &[env.presses()[0], Press::default()]);
    let step = env.step(1);
    assert_eq!(step.events.emptied, Some((0, 15.0)));
    assert_eq!(env.presses()[1].pressing, Some(0));
    assert_eq!(env.presses()[0].pressing, None);
    // Both presses unavailable now: every press "busy" for the collision state.
    let step = env.step(2);
    assert!(step.events.invalid_request);
    assert_eq!(step.events.down_presses(), 1);
}

#[test]
fn a_maintenance_window_is_honoured_and_the_job_resumes_after_it() {
    // A 20-unit empty presses 100 + 100·20/10 = 300 s; the window takes
    // steps 2 to 4 (120 s to 300 s).
    let mut env = env_of(1, 1, window(0, 120.0, 300.0));
    env.reset(5);
    env.set_state(&[20.0], &[Press::default()]);
    let mut busy = Vec::new();
    let mut remaining = Vec::new();
    for _ in 0..9 {
        let step = env.step(usize::from(env.t() == 0));
        busy.push(step.events.press_busy_seconds[0]);
        remaining.push(env.presses()[0].remaining);
    }
    assert_eq!(busy, [60.0, 60.0, 0.0, 0.0, 0.0, 60.0, 60.0, 60.0, 0.0]);
    assert_eq!(
        remaining,
        [240.0, 180.0, 180.0, 180.0, 180.0, 120.0, 60.0, 0.0, 0.0]
    );
    assert!(env.presses()[0].is_free());
}

#[test]
fn agents_see_a_down_press_as_unavailable() {
    let mut env = env_of(1, 2, window(0, 0.0, 600.0));
    env.reset(2);
    let down = env.presses()[0];
    env.set_state(&[19.9, 12.0], &[down]);
    for kind in [BaselineKind::GreedyHigh, BaselineKind::GreedyDual] {
        let mut policy = Baseline::new(kind);
        assert_eq!(policy.act(&env), 0, "{kind:?} asks a down press");
    }
    env.set_state(&[19.9, 12.0], &[Press::default()]);
    assert_eq!(Baseline::new(BaselineKind::GreedyHigh).act(&env), 1);
}

fn breakdowns() -> Outages {
    Outages {
        maintenance: vec![MaintenanceWindow {
            press: 1,
            start: 7200.0,
            end: 9000.0,
        }],
        breakdowns: vec![Breakdowns {
            press: None,
            between_failures: DurationLaw::Exponential { mean: 3600.0 },
            repair: DurationLaw::Lognormal {
                mean: 1200.0,
                cv: 0.5,
            },
        }],
    }
}

#[test]
fn breakdowns_are_reproducible_and_leave_the_fill_noise_alone() {
    let noisy = |outages| {
        let config = EnvConfig {
            outages,
            ..paper_config()
        };
        let specs = (0..4)
            .map(|i| container(&format!("c{i}"), 0.0005, 0.05))
            .collect();
        let layout = Layout::new("test".into(), specs).with_presses(2);
        Env::new(Arc::new(layout), Arc::new(config))
    };
    let (mut plain, mut broken, mut again) = (
        noisy(Outages::default()),
        noisy(breakdowns()),
        noisy(breakdowns()),
    );
    for seed in [11, 12] {
        plain.reset(seed);
        broken.reset(seed);
        again.reset(seed);
        for j in 0..2 {
            assert_eq!(broken.outage_steps(j), again.outage_steps(j));
        }
        assert!(!broken.outage_steps(0).is_empty(), "mean 1 h in 10 h");
        let mut downs = 0;
        loop {
            // Waiting only: the presses change nothing of the fill.
            let (a, b) = (plain.step(0), broken.step(0));
            assert_eq!(plain.volumes(), broken.volumes(), "step {}", plain.t());
            assert_eq!(a.events.overflow, b.events.overflow);
            downs += b.events.down_presses();
            if a.done() {
                break;
            }
        }
        let scheduled: usize = (0..2)
            .flat_map(|j| broken.outage_steps(j).to_vec())
            .map(|(start, end)| end.min(broken.t()) - start.min(broken.t()))
            .sum();
        assert_eq!(downs, scheduled, "seed {seed}");
    }
    let mut other = noisy(breakdowns());
    other.reset(13);
    assert_ne!(other.outage_steps(0), broken.outage_steps(0));
}

#[test]
fn the_planning_twin_knows_the_maintenance_but_no_breakdown_to_come() {
    let mut env = env_of(2, 4, breakdowns());
    env.reset(21);
    let twin = env.planning_twin();
    assert!(twin.outage_steps(0).is_empty());
    assert_eq!(twin.outage_steps(1), [(120, 150)]);
    assert!(
        !env.outage_steps(0).is_empty(),
        "the real shift breaks down"
    );
    // A rollout from the real state at step 130 sees the window's rest.
    let mut real = env.clone();
    while real.t() < 131 {
        real.step(0);
    }
    let mut rollout = env.planning_twin();
    rollout.continue_from(&real, 4);
    assert!(rollout.presses()[1].is_down());
    let mut down = 0;
    while rollout.t() < 160 && !rollout.step(0).done() {
        down += usize::from(rollout.presses()[1].is_down());
    }
    // Down until its outage's end (the window, joined to a breakdown if
    // one overlaps it), and never again: no breakdown is foreseen.
    let end = real
        .outage_steps(1)
        .iter()
        .find(|&&(start, end)| start <= 131 && 131 < end)
        .expect("the window")
        .1;
    assert_eq!(down, end.min(160) - 132);
}

/// The paper scenario with one more variant of `lines`.
fn with_variant(lines: &str) -> String {
    format!("{EMBEDDED_SCENARIO}\n[[variant]]\nname = \"outages\"\n{lines}\n")
}

fn load(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::from_texts("bad.toml", text, "roster.toml", EMBEDDED_ROSTER)
}

fn refusal(text: &str) -> String {
    match load(text) {
        Ok(_) => panic!("a bad variant was accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn without_outages_every_step_is_as_before() {
    // Outages left out, and given as empty lists: the same steps.
    let explicit = load(&with_variant("maintenance = []\nbreakdown = []")).unwrap();
    let variant = explicit.variant(Some("outages")).unwrap();
    assert!(!variant.has_outages());
    let layout = Arc::new(explicit.layout("12b2p").unwrap());
    let mut absent = Env::new(layout.clone(), Arc::new(paper_config()));
    let mut empty = Env::new(layout, Arc::new(explicit.env_config(&variant)));
    let mut policy = Baseline::new(BaselineKind::GreedyDual);
    let mut trajectory = 0.0;
    for seed in 0..5 {
        absent.reset(seed);
        empty.reset(seed);
        loop {
            let action = policy.act(&absent);
            let (a, b) = (absent.step(action), empty.step(action));
            assert_eq!(a, b);
            assert_eq!(a.events.presses_down, 0);
            assert_eq!(absent.presses(), empty.presses());
            trajectory += a.reward + absent.volumes().iter().sum::<f64>();
            if a.done() {
                break;
            }
        }
    }
    assert!(trajectory.is_finite() && trajectory > 0.0);
}

#[test]
fn outage_settings_out_of_range_are_refused_naming_the_key() {
    let text = with_variant(
        r#"maintenance = [
  { press = 2, start_hour = 1.0, duration_hours = 1.0 },
  { press = 1, start_hour = 11.0, duration_hours = 1.0 },
  { press = 1, start_hour = 2.0, duration_hours = 0.0 },
  { press = 1, start_hour = 8.0, duration_hours = 3.0 },
  { press = 1, start_hour = 3.0, duration_hours = 2.0 },
  { press = 1, start_hour = 4.0, duration_hours = 2.0 },
]
breakdown = [
  { between_failures = { distribution = "exponential", mean_hours = 0.0 }, repair = { distribution = "lognormal", mean_hours = 0.5, cv = -1.0 } },
  { press = 1, between_failures = { distribution = "fixed", hours = 2.0 }, repair = { distribution = "exponential", mean_hours = -1.0 } },
]"#,
    );
    let message = refusal(&text);
    let needles = [
        "bad.toml: `variant[3].maintenance[0].press` = 2: must be a press of every layout of the scenario: from 1 to 1",
        "`variant[3].maintenance[1].start_hour` = 11: must be an hour of the shift",
        "`variant[3].maintenance[2].duration_hours` = 0: must be a finite number > 0",
        "`variant[3].maintenance[3].duration_hours` = 3: the window must end within the shift",
        "`variant[3].maintenance[5]` = press 1, hours 4 to 6: must not overlap another window of press 1 (hours 3 to 5)",
        "`variant[3].breakdown[0].between_failures.mean_hours` = 0",
        "`variant[3].breakdown[0].repair.cv` = -1",
        "`variant[3].breakdown[1].press` = 1: one [[variant.breakdown]] per press",
        "`variant[3].breakdown[1].repair.mean_hours` = -1",
    ];
    for needle in needles {
        assert!(message.contains(needle), "lacks `{needle}`:\n{message}");
    }

    let unknown = with_variant(
        "[[variant.breakdown]]\nbetween_failures = { distribution = \"weibull\", mean_hours = 8.0 }\nrepair = { distribution = \"fixed\", hours = 1.0 }",
    );
    let message = refusal(&unknown);
    assert!(message.contains("weibull"), "{message}");

    let shipped = Scenario::load(&repo("scenarios/two-presses.toml")).unwrap();
    let variant = shipped.variant(Some("press-2-maintenance")).unwrap();
    let outages = shipped.env_config(&variant).outages;
    assert_eq!(
        outages.maintenance,
        [MaintenanceWindow {
            press: 1,
            start: 4.0 * 3600.0,
            end: 6.0 * 3600.0
        }]
    );
}
