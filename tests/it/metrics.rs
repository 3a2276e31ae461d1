//! Every metric of docs/model.md ("Metrics") on a hand-built trace, answers worked by hand.

use crate::common::*;
use bunkerlab::facility::Layout;
use bunkerlab::limits::MAX_PRESSES;
use bunkerlab::metrics::{EpisodeMetrics, Metric};
use bunkerlab::sim::{Step, StepEvents};
use bunkerlab::stats::summarize;

/// The step's busy seconds of the first presses, in press order.
fn pressing(seconds: &[f64]) -> [f64; MAX_PRESSES] {
    let mut busy = [0.0; MAX_PRESSES];
    busy[..seconds.len()].copy_from_slice(seconds);
    busy
}

fn step(events: StepEvents, terminated: bool) -> Step {
    Step {
        reward: 0.0,
        terminated,
        truncated: false,
        events,
    }
}

#[test]
fn metrics_of_a_hand_built_episode() {
    // Two containers with hi = 20, lo = 10; safety limit 20 + 5 = 25.
    let layout = Layout::new(
        "hand".into(),
        vec![container("a", 0.0, 0.0), container("b", 0.0, 0.0)],
    );
    let config = paper_config();
    let idle = StepEvents {
        idle_presses: 1,
        ..Default::default()
    };
    // A busy step presses for its whole minute.
    let busy = StepEvents {
        press_busy_seconds: pressing(&[60.0]),
        ..Default::default()
    };
    let trace = [
        // 1: idle, wait.
        (0, step(idle, false)),
        // 2: idle, empty a at 20.5: higher hit, deviation 0.5.
        (
            1,
            step(
                StepEvents {
                    emptied: Some((0, 20.5)),
                    ..idle
                },
                false,
            ),
        ),
        // 3: busy with a collision; request for b is lost.
        (
            2,
            step(
                StepEvents {
                    collision: true,
                    invalid_request: true,
                    ..busy
                },
                false,
            ),
        ),
        // 4: busy, wait.
        (0, step(busy, false)),
        // 5: idle, empty b at 10.8: lower hit, deviation 0.8.
        (
            2,
            step(
                StepEvents {
                    emptied: Some((1, 10.8)),
                    ..idle
                },
                false,
            ),
        ),
        // 6: idle, empty a at 26: no hit, deviation 6, above the limit 25.
        (
            1,
            step(
                StepEvents {
                    emptied: Some((0, 26.0)),
                    ..idle
                },
                false,
            ),
        ),
        // 7: busy with a collision, b overflows.
        (
            0,
            step(
                StepEvents {
                    collision: true,
                    overflow: Some(1),
                    ..busy
                },
                true,
            ),
        ),
    ];
    // One minute per step.
    let mut m = EpisodeMetrics::new(2, 1, 60.0);
    for (action, s) in &trace {
        m.record(&layout, &config, 5.0, *action, s);
    }
    let expect = [
        (Metric::Steps, 7.0),
        (Metric::Idle, 4.0),
        // Three busy minutes of seven: busy and free add up to the shift.
        (Metric::BusyHours, 180.0 / 3600.0),
        (Metric::FreeHours, 240.0 / 3600.0),
        (Metric::Utilisation, 100.0 * 180.0 / 420.0),
        (Metric::Collisions, 2.0),
        (Metric::QueueHours, 2.0 / 60.0),
        (Metric::CollisionsPer100, 200.0 / 7.0),
        (Metric::Empties, 3.0),
        (Metric::Volume, 57.3),
        // Bales of 10: 5.73; the press runs 3 × 100 s + 100 s per bale.
        (Metric::Bales, 5.73),
        (Metric::PressHours, 873.0 / 3600.0),
        (Metric::Throughput, 57.3 / (873.0 / 3600.0)),
        (Metric::BaleThroughput, 5.73 / (873.0 / 3600.0)),
        // (0.5 + 0.8 + 6) / 57.3 · 100
        (Metric::DevPct, 7.3 / 57.3 * 100.0),
        (Metric::HitsHi, 1.0),
        (Metric::HitsLo, 1.0),
        // The higher hit's 20.5 and the lower hit's 10.8; 26 is neither.
        (Metric::VolumeHi, 20.5),
        (Metric::VolumeLo, 10.8),
        (Metric::SafetyPct, 100.0 / 3.0),
        (Metric::Overflow, 1.0),
        // Phase-3 rewards of the requests: 1 (hit) − 0.1 (lost) + 1 (hit) + 0, over 3 empties.
        (Metric::RewardPerEmpty, 1.9 / 3.0),
        (Metric::InvalidRequests, 1.0),
        (Metric::Overrides, 0.0),
    ];
    for (metric, want) in expect {
        let got = m.value(metric);
        assert!(
            (got - want).abs() < 1e-12,
            "{}: {got} vs {want}",
            metric.name()
        );
    }
    assert_eq!(m.overflow_step, Some(7));
    assert_eq!(m.valid_per_container, vec![2, 1]);
    assert_eq!(m.invalid_per_container, vec![0, 1]);
    assert_eq!(m.busy_seconds_per_press, vec![180.0]);
}

#[test]
fn each_press_keeps_its_own_busy_time_and_the_metrics_average_the_presses() {
    let layout = Layout::new("hand".into(), vec![container("a", 0.0, 0.0)]).with_presses(2);
    let config = paper_config();
    let mut m = EpisodeMetrics::new(1, 2, 60.0);
    // Press 1 busy for a minute and a half, press 2 for three minutes.
    for busy in [[60.0, 60.0], [30.0, 60.0], [0.0, 60.0], [0.0, 0.0]] {
        let events = StepEvents {
            press_busy_seconds: pressing(&busy),
            ..Default::default()
        };
        m.record(&layout, &config, 5.0, 0, &step(events, false));
    }
    assert_eq!(m.busy_seconds_per_press, vec![90.0, 180.0]);
    assert_eq!(m.busy_seconds, 270.0);
    // Hours per press: (90 + 180) / 2 s of a shift of 4 minutes.
    for (metric, want) in [
        (Metric::BusyHours, 135.0 / 3600.0),
        (Metric::FreeHours, 105.0 / 3600.0),
        (Metric::Utilisation, 100.0 * 270.0 / 480.0),
    ] {
        let got = m.value(metric);
        assert!((got - want).abs() < 1e-12, "{}: {got}", metric.name());
    }
}

#[test]
fn ratios_over_no_empties_are_undefined_not_zero() {
    let m = EpisodeMetrics::new(3, 1, 1.0);
    assert!(m.value(Metric::DevPct).is_nan());
    assert!(m.value(Metric::SafetyPct).is_nan());
    assert!(m.value(Metric::RewardPerEmpty).is_nan());
}

#[test]
fn summary_statistics_by_hand() {
    let s = summarize([1.0, 2.0, 3.0, 4.0, f64::NAN]);
    // NaN skipped; mean 2.5; sample variance (2.25+0.25+0.25+2.25)/3 = 5/3.
    assert_eq!(s.n, 4);
    assert!((s.mean - 2.5).abs() < 1e-12);
    assert!((s.std - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
    assert!((s.se - (5.0f64 / 3.0).sqrt() / 2.0).abs() < 1e-12);
    assert!((s.cv_pct - 100.0 * (5.0f64 / 3.0).sqrt() / 2.5).abs() < 1e-9);
    let single = summarize([7.0]);
    assert_eq!((single.mean, single.std, single.se), (7.0, 0.0, 0.0));
    assert!(summarize(Vec::<f64>::new()).mean.is_nan());
}
