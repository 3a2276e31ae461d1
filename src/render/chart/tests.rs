use super::*;

fn texts(svg: &str) -> Vec<String> {
    let doc = roxmltree::Document::parse(svg).expect("chart is well-formed XML");
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap_or("").trim().to_string())
        .collect()
}

fn count_elements(svg: &str, tag: &str) -> usize {
    let doc = roxmltree::Document::parse(svg).expect("chart is well-formed XML");
    doc.descendants().filter(|n| n.has_tag_name(tag)).count()
}

fn layouts() -> Vec<String> {
    ["7b1p", "8b1p", "9b1p", "10b1p", "11b1p", "12b1p"]
        .iter()
        .map(|s| s.to_string())
        .collect()
}

fn agent_bars(with_errors: bool) -> Vec<Series> {
    let values_a = vec![10.0, 12.5, 13.0, 15.2, 14.8, 16.0];
    let values_b = vec![9.0, 11.0, 12.0, 12.5, 13.5, 14.0];
    let bounds = |v: &[f64], d: f64| v.iter().map(|x| x + d).collect::<Vec<_>>();
    vec![
        Series {
            name: "greedy".into(),
            err_lo: with_errors.then(|| bounds(&values_a, -0.8)),
            err_hi: with_errors.then(|| bounds(&values_a, 0.8)),
            values: values_a,
        },
        Series {
            name: "θ-threshold ≤ 0.5".into(),
            values: values_b,
            ..Series::default()
        },
    ]
}

fn theta_lines() -> Vec<LineSeries> {
    let thetas = [0.1, 0.3, 0.5, 0.7, 0.9];
    let line = |name: &str, scale: f64| LineSeries {
        name: name.into(),
        points: thetas.iter().map(|t| (*t, scale * (1.0 + t))).collect(),
        err: Some(
            thetas
                .iter()
                .map(|t| (scale * (0.9 + t), scale * (1.1 + t)))
                .collect(),
        ),
    };
    vec![line("agent A", 10.0), line("agent B", 12.0)]
}

#[test]
fn grouped_bars_contains_title_labels_and_series_names() {
    let svg = grouped_bars(
        "Throughput",
        "layout",
        "throughput [t/h]",
        &layouts(),
        &agent_bars(true),
    )
    .unwrap();
    let texts = texts(&svg);
    for expected in [
        "Throughput",
        "layout",
        "throughput [t/h]",
        "greedy",
        "θ-threshold ≤ 0.5",
        "7b1p",
        "12b1p",
    ] {
        assert!(
            texts.iter().any(|t| t == expected),
            "missing text {expected:?} in {texts:?}"
        );
    }
}

#[test]
fn grouped_bars_draws_three_strokes_per_error_bar() {
    let with = grouped_bars("t", "x", "y", &layouts(), &agent_bars(true)).unwrap();
    let without = grouped_bars("t", "x", "y", &layouts(), &agent_bars(false)).unwrap();
    let whiskers = 6; // only the first series has bounds, one per layout
    assert_eq!(
        count_elements(&with, "polyline") - count_elements(&without, "polyline"),
        3 * whiskers
    );
}

#[test]
fn lines_contains_title_labels_names_and_reference_labels() {
    let hlines = vec![
        ("critical limit".to_string(), 25.0),
        ("higher peak".to_string(), 21.0),
    ];
    let svg = lines("CV% against θ", "θ [-]", "CV [%]", &theta_lines(), &hlines).unwrap();
    let texts = texts(&svg);
    for expected in [
        "CV% against θ",
        "θ [-]",
        "CV [%]",
        "agent A",
        "agent B",
        "critical limit",
        "higher peak",
    ] {
        assert!(
            texts.iter().any(|t| t == expected),
            "missing text {expected:?} in {texts:?}"
        );
    }
}

#[test]
fn single_series_has_no_legend() {
    let one = &theta_lines()[..1];
    let svg = lines("t", "x", "y", one, &[]).unwrap();
    assert!(!texts(&svg).iter().any(|t| t == "agent A"));
}

#[test]
fn nan_points_are_skipped() {
    let series = vec![LineSeries {
        name: "gappy".into(),
        points: vec![
            (0.0, 1.0),
            (1.0, f64::NAN),
            (2.0, 3.0),
            (f64::NAN, 1000.0),
            (4.0, 2.0),
        ],
        err: None,
    }];
    let connected = vec![LineSeries {
        name: "connected".into(),
        points: vec![(0.0, 1.0), (2.0, 3.0), (4.0, 2.0)],
        err: None,
    }];
    let gappy_svg = lines("t", "x", "y", &series, &[]).unwrap();
    let connected_svg = lines("t", "x", "y", &connected, &[]).unwrap();
    // Three finite points, each a circle marker (first series); no line
    // joins across a gap, so the gappy chart lacks the one data polyline.
    assert_eq!(count_elements(&gappy_svg, "circle"), 3);
    // The skipped point's y must not stretch the axis: same tick labels.
    assert_eq!(texts(&gappy_svg), texts(&connected_svg));
    assert_eq!(
        count_elements(&gappy_svg, "polyline") + 1,
        count_elements(&connected_svg, "polyline")
    );
}

#[test]
fn small_multiples_contains_panel_titles_and_one_legend() {
    let panels: Vec<(String, Vec<LineSeries>)> =
        layouts().into_iter().map(|l| (l, theta_lines())).collect();
    let svg = small_multiples("CV% against θ per layout", "θ [-]", "CV [%]", &panels, 3).unwrap();
    let texts = texts(&svg);
    for expected in [
        "CV% against θ per layout",
        "θ [-]",
        "CV [%]",
        "7b1p",
        "12b1p",
    ] {
        assert!(
            texts.iter().any(|t| t == expected),
            "missing text {expected:?}"
        );
    }
    assert_eq!(texts.iter().filter(|t| *t == "agent A").count(), 1);
    assert_eq!(texts.iter().filter(|t| *t == "agent B").count(), 1);
}

#[test]
fn panel_grids_give_each_panel_its_own_axis_and_reference_lines() {
    let scaled = |factor: f64| -> Vec<LineSeries> {
        theta_lines()
            .into_iter()
            .map(|mut s| {
                s.points.iter_mut().for_each(|p| p.1 *= factor);
                s.err = None;
                s
            })
            .collect()
    };
    let panels = [
        Panel {
            title: "rate (upper bound)".into(),
            series: scaled(0.001),
            reference: vec![("rate ≤ 0.05".into(), 0.05)],
        },
        Panel {
            title: "volume (lower bound)".into(),
            series: scaled(100.0),
            reference: vec![("volume ≥ 150".into(), 150.0)],
        },
    ];
    let svg = panel_grid("Targets", "N", &panels, 3).unwrap();
    let texts = texts(&svg);
    for expected in [
        "Targets",
        "N",
        "rate (upper bound)",
        "volume (lower bound)",
        "rate ≤ 0.05",
        "volume ≥ 150",
    ] {
        assert!(
            texts.iter().any(|t| t == expected),
            "missing text {expected:?} in {texts:?}"
        );
    }
    // Own y axes: the small rate panel has ticks below 0.1, the volume one above 100.
    let ticks: Vec<f64> = texts.iter().filter_map(|t| t.parse().ok()).collect();
    assert!(ticks.iter().any(|&t| t > 0.0 && t < 0.1), "{ticks:?}");
    assert!(ticks.iter().any(|&t| t > 100.0), "{ticks:?}");
    assert_eq!(texts.iter().filter(|t| *t == "agent A").count(), 1);
}

#[test]
fn charts_are_deterministic() {
    let render_all = || {
        let panels = vec![
            ("a".to_string(), theta_lines()),
            ("b".to_string(), theta_lines()),
        ];
        [
            grouped_bars("t", "x", "y", &layouts(), &agent_bars(true)).unwrap(),
            lines("t", "x", "y", &theta_lines(), &[("limit".into(), 20.0)]).unwrap(),
            small_multiples("t", "x", "y", &panels, 2).unwrap(),
        ]
    };
    assert_eq!(render_all(), render_all());
}

#[test]
fn degenerate_inputs_render_valid_svg() {
    let flat = vec![LineSeries {
        name: "flat".into(),
        points: vec![(1.0, 5.0), (1.0, 5.0)],
        err: None,
    }];
    let all_nan = vec![Series {
        name: "nan".into(),
        values: vec![f64::NAN; 3],
        err_lo: Some(vec![]),
        err_hi: None,
    }];
    let short = vec![Series {
        name: "short".into(),
        values: vec![1.0],
        err_lo: Some(vec![0.5, 0.5, 0.5]),
        err_hi: Some(vec![f64::INFINITY]),
    }];
    let outputs = [
        grouped_bars("", "", "", &[], &[]).unwrap(),
        grouped_bars("t", "x", "y", &layouts(), &all_nan).unwrap(),
        grouped_bars("t", "x", "y", &layouts(), &short).unwrap(),
        grouped_bars(
            "t",
            "x",
            "y",
            &layouts(),
            &[Series {
                name: "zeros".into(),
                values: vec![0.0; 6],
                ..Series::default()
            }],
        )
        .unwrap(),
        lines("t", "x", "y", &[], &[]).unwrap(),
        lines("t", "x", "y", &flat, &[("nan line".into(), f64::NAN)]).unwrap(),
        lines(
            "t",
            "x",
            "y",
            &[LineSeries::default()],
            &[("only".into(), 3.0)],
        )
        .unwrap(),
        small_multiples("t", "x", "y", &[], 0).unwrap(),
        small_multiples("t", "x", "y", &[("empty".into(), vec![])], 5).unwrap(),
    ];
    for svg in &outputs {
        assert!(count_elements(svg, "svg") >= 1);
    }
    assert!(texts(&outputs[4]).iter().any(|t| t == "No data"));
}

#[test]
fn axis_pads_equal_values_and_picks_nice_ticks() {
    let flat = Axis::covering([3.0, 3.0].into_iter(), Zero::Never, 6);
    assert!(flat.lo < 3.0 && flat.hi > 3.0);
    let unit = Axis::covering([0.0, 1.0].into_iter(), Zero::Always, 5);
    assert_eq!(
        unit.ticks
            .iter()
            .map(|t| unit.format(*t))
            .collect::<Vec<_>>(),
        ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0", "1.2"]
    );
    let quarters = Axis::covering([0.0, 1.0].into_iter(), Zero::Always, 4);
    assert_eq!(quarters.format(0.25), "0.25");
    let big = Axis::covering([0.0, 3.0e6].into_iter(), Zero::Always, 6);
    assert_eq!(big.format(1.5e6), "1.5e6");
    assert_eq!(big.format(0.0), "0");
    let empty = Axis::covering(std::iter::empty(), Zero::Never, 6);
    assert!(empty.is_empty && empty.lo < empty.hi);
}

/// The chart's text elements that are numbers: its tick labels.
fn numeric_labels(svg: &str) -> Vec<f64> {
    texts(svg).iter().filter_map(|t| t.parse().ok()).collect()
}

#[test]
fn container_counts_get_whole_number_ticks() {
    let counts = |scale: f64| LineSeries {
        name: format!("agent {scale}"),
        points: (7..=12)
            .map(|n| (n as f64, (n * 10) as f64 * scale))
            .collect(),
        err: None,
    };
    let panel = Panel {
        title: "collision steps".into(),
        series: vec![counts(1.0), counts(2.0)],
        reference: vec![("limit".into(), 120.0)],
    };
    for svg in [
        lines(
            "Sizing",
            "containers",
            "collision steps per shift",
            &[counts(1.0)],
            &[],
        )
        .unwrap(),
        panel_grid("Sizing", "containers", &[panel], 1).unwrap(),
    ] {
        let ticks = numeric_labels(&svg);
        assert!(ticks.len() >= 6, "{ticks:?}");
        assert!(ticks.iter().all(|t| t.fract() == 0.0), "{ticks:?}");
    }
    // Two presses: 12 to 24 containers, where the nice step would be 2.5.
    let two_presses = Axis::covering((12..=24).step_by(2).map(f64::from), Zero::Never, 5);
    assert_eq!(
        two_presses.ticks,
        [10.0, 12.0, 14.0, 16.0, 18.0, 20.0, 22.0, 24.0, 26.0]
    );
    // Whole numbers that are not counts keep fractional ticks.
    let unit = Axis::covering([0.0, 1.0].into_iter(), Zero::Never, 5);
    assert!(unit.ticks.iter().any(|t| t.fract() != 0.0));
}

#[test]
fn rates_and_positions_that_cannot_be_negative_get_no_negative_tick() {
    let rate = LineSeries {
        name: "overflow rate".into(),
        points: vec![(0.05, 0.02), (0.1, 0.0), (0.5, 0.31), (0.9, 0.4)],
        err: Some(vec![(0.0, 0.05), (0.0, 0.02), (0.2, 0.45), (0.3, 0.5)]),
    };
    let svg = lines("Overflow", "θ", "overflow rate", &[rate], &[]).unwrap();
    let ticks = numeric_labels(&svg);
    assert!(ticks.iter().all(|t| *t >= 0.0), "{ticks:?}");
    assert!(ticks.contains(&0.0), "the rate axis starts at 0: {ticks:?}");
    // A non-negative quantity far from zero is still drawn from zero.
    let volume = Axis::covering([1400.0, 1550.0].into_iter(), Zero::IfNonNegative, 6);
    assert_eq!(volume.lo, 0.0);
    // A quantity with negative values keeps its own range.
    let reward = Axis::covering([-3.0, -1.5].into_iter(), Zero::IfNonNegative, 6);
    assert!(reward.hi < 0.0 && reward.lo < -3.0);
}

/// A colour as plotters writes it into SVG attributes.
fn hex(c: RGBColor) -> String {
    format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
}

/// The stroke colours of the SVG's polylines, in drawing order, once each.
fn stroke_colours(svg: &str) -> Vec<String> {
    let doc = roxmltree::Document::parse(svg).expect("chart is well-formed XML");
    let mut colours: Vec<String> = Vec::new();
    for node in doc.descendants().filter(|n| n.has_tag_name("polyline")) {
        if let Some(stroke) = node.attribute("stroke") {
            if !colours.iter().any(|c| c == stroke) {
                colours.push(stroke.to_string());
            }
        }
    }
    colours
}

fn many_series(count: usize, points: usize) -> Vec<LineSeries> {
    (0..count)
        .map(|i| LineSeries {
            name: format!("C{i}"),
            points: (0..points)
                .map(|t| (t as f64, (i * 3 + t % 7) as f64))
                .collect(),
            err: None,
        })
        .collect()
}

#[test]
fn series_get_distinct_colours_and_then_distinct_dashes_up_to_24() {
    let styles: Vec<(RGBColor, draw::Dash)> = (0..24)
        .map(|i| (draw::series_color(i), draw::series_dash(i)))
        .collect();
    for (i, style) in styles.iter().enumerate() {
        assert!(
            !styles[..i].contains(style),
            "series {i} repeats the colour and dash of an earlier one"
        );
    }
    // The first nine series are told apart by colour alone, in the SVG.
    let svg = lines("Nine", "step", "volume", &many_series(9, 5), &[]).unwrap();
    let colours = stroke_colours(&svg);
    let series_colours: Vec<&String> = colours
        .iter()
        .filter(|c| PALETTE.iter().any(|p| **c == hex(*p)))
        .collect();
    assert_eq!(series_colours.len(), 9, "{colours:?}");
    // The tenth series repeats the first colour, dashed: many short pieces.
    let svg = lines("Ten", "step", "volume", &many_series(10, 5), &[]).unwrap();
    let first = hex(PALETTE[0]);
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let pieces = doc
        .descendants()
        .filter(|n| n.has_tag_name("polyline") && n.attribute("stroke") == Some(first.as_str()))
        .count();
    assert!(
        pieces > 3,
        "the tenth series is not dashed: {pieces} pieces"
    );
}

#[test]
fn long_series_are_drawn_without_markers() {
    let short = lines("Short", "step", "volume", &many_series(2, 40), &[]).unwrap();
    let long = lines("Long", "step", "volume", &many_series(2, 600), &[]).unwrap();
    // Two series of 40 points: 80 markers (circles and squares) plus two
    // in the legend; of 600 points, none at all.
    let markers = |svg: &str| count_elements(svg, "circle") + count_elements(svg, "rect");
    assert!(markers(&short) >= 82, "{}", markers(&short));
    // Series 0 is marked by circles and series 1 by squares; what rects
    // remain are the backgrounds.
    assert_eq!(
        count_elements(&long, "circle"),
        0,
        "markers on a 600-point series"
    );
    let rects = count_elements(&long, "rect");
    assert!(rects < 10, "{rects} rects: squares on a 600-point series");
    assert!(
        texts(&long).iter().any(|t| t == "C1"),
        "the legend still names the series"
    );
}

#[test]
fn reference_labels_sit_on_a_white_ground_over_the_series() {
    let svg = lines(
        "Trace",
        "step",
        "volume",
        &many_series(3, 30),
        &[("critical limit".into(), 5.0)],
    )
    .unwrap();
    let label_at = svg.find("critical limit").expect("the label is drawn");
    let last_series_stroke = svg
        .rfind(&format!("stroke=\"{}\"", hex(PALETTE[2])))
        .unwrap();
    assert!(
        label_at > last_series_stroke,
        "the label is drawn before a series"
    );
    let before = &svg[..label_at];
    let ground = &before[before.rfind("<rect").unwrap()..];
    assert!(ground.contains("fill=\"#FFFFFF\""), "{ground}");
}
