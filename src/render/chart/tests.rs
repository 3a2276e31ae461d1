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
        &[],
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
    let with = grouped_bars("t", "x", "y", &layouts(), &agent_bars(true), &[]).unwrap();
    let without = grouped_bars("t", "x", "y", &layouts(), &agent_bars(false), &[]).unwrap();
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
    let labels = reference_labels(&svg);
    assert!(
        labels.contains("critical limit") && labels.contains("higher peak"),
        "{labels:?}"
    );
    let texts = texts(&svg);
    for expected in ["CV% against θ", "θ [-]", "CV [%]", "agent A", "agent B"] {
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
            ..Panel::default()
        },
        Panel {
            title: "volume (lower bound)".into(),
            series: scaled(100.0),
            reference: vec![("volume ≥ 150".into(), 150.0)],
            ..Panel::default()
        },
    ];
    let svg = panel_grid("Targets", "N", &panels, 3).unwrap();
    let labels = reference_labels(&svg);
    for expected in ["rate ≤ 0.05", "volume ≥ 150"] {
        assert!(labels.contains(expected), "{expected:?} in {labels:?}");
    }
    let texts = texts(&svg);
    for expected in ["Targets", "N", "rate (upper bound)", "volume (lower bound)"] {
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
            grouped_bars("t", "x", "y", &layouts(), &agent_bars(true), &[]).unwrap(),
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
        grouped_bars("", "", "", &[], &[], &[]).unwrap(),
        grouped_bars("t", "x", "y", &layouts(), &all_nan, &[]).unwrap(),
        grouped_bars("t", "x", "y", &layouts(), &short, &[]).unwrap(),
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
            &[],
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
        ..Panel::default()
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
    // The first eight series are told apart by colour alone, in the SVG.
    let svg = lines("Eight", "step", "volume", &many_series(8, 5), &[]).unwrap();
    let colours = stroke_colours(&svg);
    let series_colours: Vec<&String> = colours
        .iter()
        .filter(|c| PALETTE.iter().any(|p| **c == hex(*p)))
        .collect();
    assert_eq!(series_colours.len(), 8, "{colours:?}");
    // The ninth series repeats the first colour, dashed: many short pieces.
    let svg = lines("Nine", "step", "volume", &many_series(9, 5), &[]).unwrap();
    let first = hex(PALETTE[0]);
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let pieces = doc
        .descendants()
        .filter(|n| n.has_tag_name("polyline") && n.attribute("stroke") == Some(first.as_str()))
        .count();
    assert!(
        pieces > 3,
        "the ninth series is not dashed: {pieces} pieces"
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

/// A text element as drawn: where, how large, what.
#[derive(Debug)]
struct Drawn {
    x: f64,
    y: f64,
    px: f64,
    anchor: String,
    fill: String,
    text: String,
}

fn drawn_texts(svg: &str) -> Vec<Drawn> {
    let doc = roxmltree::Document::parse(svg).expect("chart is well-formed XML");
    let number = |n: &roxmltree::Node, name: &str| n.attribute(name).unwrap().parse().unwrap();
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| Drawn {
            x: number(&n, "x"),
            y: number(&n, "y"),
            px: number(&n, "font-size"),
            anchor: n.attribute("text-anchor").unwrap_or("start").to_string(),
            fill: n.attribute("fill").unwrap_or("").to_string(),
            text: n.text().unwrap_or("").trim().to_string(),
        })
        .collect()
}

/// The reference labels' lines, in drawing order.
fn reference_lines(svg: &str) -> Vec<Drawn> {
    drawn_texts(svg)
        .into_iter()
        .filter(|t| t.fill == hex(REFERENCE_COLOR))
        .collect()
}

/// Every reference label's lines joined by spaces, in drawing order.
fn reference_labels(svg: &str) -> String {
    let lines: Vec<String> = reference_lines(svg).into_iter().map(|t| t.text).collect();
    lines.join(" ")
}

fn svg_width(svg: &str) -> f64 {
    let doc = roxmltree::Document::parse(svg).unwrap();
    doc.root_element()
        .attribute("width")
        .unwrap()
        .parse()
        .unwrap()
}

/// The points of every polyline stroked in `colour`.
fn polylines_in(svg: &str, colour: RGBColor) -> Vec<Vec<(f64, f64)>> {
    let doc = roxmltree::Document::parse(svg).unwrap();
    doc.descendants()
        .filter(|n| n.has_tag_name("polyline") && n.attribute("stroke") == Some(&hex(colour)))
        .map(|n| {
            n.attribute("points")
                .unwrap()
                .split_whitespace()
                .map(|p| {
                    let (x, y) = p.split_once(',').unwrap();
                    (x.parse().unwrap(), y.parse().unwrap())
                })
                .collect()
        })
        .collect()
}

#[test]
fn reference_labels_sit_in_the_right_margin_as_plain_text_never_cut() {
    let long = "collision steps ≤ 120.0 (2.000 h of queueing)".to_string();
    let panel = |title: &str| Panel {
        title: title.into(),
        series: theta_lines(),
        reference: vec![(long.clone(), 14.0), ("≤ 5.00".into(), 12.0)],
        ..Panel::default()
    };
    let bars_limit = [(long.clone(), 14.0)];
    let charts = [
        lines("t", "x", "y", &theta_lines(), &[(long.clone(), 14.0)]).unwrap(),
        grouped_bars("t", "x", "y", &layouts(), &agent_bars(true), &bars_limit).unwrap(),
        panel_grid("t", "x", &[panel("a"), panel("b"), panel("c")], 3).unwrap(),
    ];
    for (chart, svg) in charts.iter().enumerate() {
        let width = svg_width(svg);
        let columns = if chart == 2 { 3.0 } else { 1.0 };
        let cell = width / columns;
        let dashes = polylines_in(svg, REFERENCE_COLOR);
        assert!(!dashes.is_empty(), "chart {chart} has no reference line");
        let plot_right = |x: f64| {
            dashes
                .iter()
                .flatten()
                .map(|p| p.0)
                .filter(|&right| right < x)
                .fold(f64::MIN, f64::max)
        };
        let label_lines = reference_lines(svg);
        assert!(!label_lines.is_empty(), "chart {chart} has no label");
        for line in &label_lines {
            assert_eq!(line.anchor, "start", "{line:?}");
            let right_end = line.x + draw::estimated_width_px(line.text.chars().count(), line.px);
            let column_end = ((line.x / cell).floor() + 1.0) * cell;
            assert!(
                right_end <= column_end && right_end <= width,
                "chart {chart}: {line:?} ends at {right_end}, past {column_end}"
            );
            let gap = line.x - plot_right(line.x);
            assert!(
                (0.0..=12.0).contains(&gap),
                "chart {chart}: {line:?}, gap {gap}"
            );
        }
        assert!(reference_labels(svg).contains(&long), "chart {chart}");
        // No white box over the plot: the background is the only white rect.
        let doc = roxmltree::Document::parse(svg).unwrap();
        let white_rects = doc
            .descendants()
            .filter(|n| n.has_tag_name("rect") && n.attribute("fill") == Some("#FFFFFF"))
            .count();
        assert_eq!(white_rects, 1, "chart {chart}");
    }
}

#[test]
fn labels_of_nearby_reference_lines_do_not_overlap() {
    let hlines = [
        ("critical limit".to_string(), 20.0),
        ("higher peak".to_string(), 20.2),
        (
            "a label long enough to take three lines in the margin".to_string(),
            19.9,
        ),
    ];
    let svg = lines("t", "x", "y", &theta_lines(), &hlines).unwrap();
    let mut ys: Vec<f64> = reference_lines(&svg).iter().map(|t| t.y).collect();
    ys.sort_by(f64::total_cmp);
    assert!(ys.len() >= 4, "{ys:?}");
    assert!(ys.windows(2).all(|w| w[1] - w[0] >= 12.0), "{ys:?}");
    // Blocks keep their order and stay apart, each as high as its lines.
    assert_eq!(
        margin::spread(&[100, 101, 300], &[30, 10, 10], (0, 400)),
        [85, 117, 295]
    );
    assert_eq!(margin::spread(&[395], &[30], (0, 400)), [370]);
}

#[test]
fn wrapped_text_fits_and_keeps_signs_with_their_values() {
    let width = 100.0;
    let lines = draw::wrap("safety-limit violations (%) ≤ 5.00", 12.0, width);
    assert!(lines.len() > 1, "{lines:?}");
    for line in &lines {
        assert!(
            draw::estimated_width_px(line.chars().count(), 12.0) <= width,
            "{line:?}"
        );
        assert!(!line.ends_with('≤'), "{lines:?}");
    }
    assert!(lines.last().unwrap().ends_with(" ≤ 5.00"), "{lines:?}");
    assert_eq!(
        draw::wrap("rate (upper\u{a0}bound)", 12.0, 100.0),
        ["rate", "(upper\u{a0}bound)"]
    );
    let cut = draw::wrap("incomprehensibilities", 12.0, 60.0);
    assert_eq!(cut.len(), 1);
    assert!(cut[0].ends_with('…'));
    assert!(draw::estimated_width_px(cut[0].chars().count(), 12.0) <= 60.0);
}

#[test]
fn every_panel_caption_has_one_size() {
    let captions = [
        "rate",
        "throughput (volume units per press-hour) (lower bound)",
        "safety-limit violations (%) (upper bound)",
    ];
    let panels: Vec<Panel> = captions
        .iter()
        .map(|c| Panel {
            title: c.to_string(),
            series: theta_lines(),
            ..Panel::default()
        })
        .collect();
    let svg = panel_grid("Captions", "x", &panels, 3).unwrap();
    let caption_lines: Vec<Drawn> = drawn_texts(&svg)
        .into_iter()
        .filter(|t| t.text.parse::<f64>().is_err() && captions.iter().any(|c| c.contains(&t.text)))
        .collect();
    let sizes: Vec<f64> = caption_lines.iter().map(|t| t.px).collect();
    assert!(
        sizes.len() >= 5,
        "the long captions take two lines: {sizes:?}"
    );
    assert!(
        sizes.iter().all(|&px| (px - PANEL_TITLE_PX).abs() < 1e-9),
        "{sizes:?}"
    );
    let cell = svg_width(&svg) / 3.0;
    for line in &caption_lines {
        let half = draw::estimated_width_px(line.text.chars().count(), line.px) / 2.0;
        let column = (line.x / cell).floor();
        assert!(line.x - half >= column * cell && line.x + half <= (column + 1.0) * cell);
    }
}

#[test]
fn every_chart_title_has_one_size_and_a_long_one_wraps() {
    let long = "What the override does: collision steps with minus without it, same policy and shifts, 95% interval (variant nominal)";
    let panels = [Panel {
        title: "a".into(),
        series: theta_lines(),
        ..Panel::default()
    }];
    for title in ["Short", long] {
        for svg in [
            lines(title, "x", "y", &theta_lines(), &[]).unwrap(),
            grouped_bars(title, "x", "y", &layouts(), &agent_bars(true), &[]).unwrap(),
            panel_grid(title, "x", &panels, 1).unwrap(),
        ] {
            let width = svg_width(&svg);
            let title_lines: Vec<Drawn> = drawn_texts(&svg)
                .into_iter()
                .filter(|t| title.contains(&t.text) && t.text.len() > 1)
                .collect();
            let joined: Vec<&str> = title_lines.iter().map(|t| t.text.as_str()).collect();
            assert_eq!(joined.join(" "), title);
            for line in &title_lines {
                assert!((line.px - TITLE_PX).abs() < 1e-9, "{line:?}");
                let half = draw::estimated_width_px(line.text.chars().count(), line.px) / 2.0;
                assert!(line.x - half >= 0.0 && line.x + half <= width, "{line:?}");
            }
        }
    }
}

/// An overflow rate's panel as in the sizing figure: two agents far above
/// a limit of 0.05, two near it.
fn rate_panel(zoom: Option<Zoom>) -> Panel {
    let line = |name: &str, ys: [f64; 4]| LineSeries {
        name: name.into(),
        points: (7..=10).map(f64::from).zip(ys).collect(),
        err: None,
    };
    Panel {
        title: "overflow rate (upper bound)".into(),
        series: vec![
            line("far", [0.5, 0.7, 0.9, 0.97]),
            line("above", [0.27, 0.48, 0.53, 0.7]),
            line("near", [0.03, 0.045, 0.05, 0.04]),
            line("under", [0.0, 0.01, 0.02, 0.03]),
        ],
        reference: vec![("≤ 0.050".into(), 0.05)],
        zoom,
    }
}

const RATE_ZOOM: Zoom = Zoom {
    around: 0.05,
    ceiling: 1.0,
};

#[test]
fn a_panel_zooms_to_its_small_limit_as_far_as_the_intervals_near_it_reach() {
    let plain = rate_panel(None).y_axis();
    assert!(plain.hi >= 0.97, "{plain:?}");
    let zoomed = rate_panel(Some(RATE_ZOOM)).y_axis();
    assert_eq!(zoomed.lo, 0.0);
    assert!((0.15..=0.25).contains(&zoomed.hi), "{zoomed:?}");
    // A point within the zoom whose interval reaches 0.4 widens it to show that.
    let mut wide = rate_panel(Some(RATE_ZOOM));
    wide.series[2].err = Some(vec![(0.0, 0.1), (0.0, 0.4), (0.01, 0.1), (0.0, 0.1)]);
    let wide = wide.y_axis();
    assert!((0.4..0.97).contains(&wide.hi), "{wide:?}");
    // Values all within three times the limit: the plain axis.
    let mut near = rate_panel(Some(RATE_ZOOM));
    near.series.drain(..2);
    assert_eq!(
        near.y_axis(),
        Axis::covering(near.y_values(), Zero::IfNonNegative, 4)
    );
    // A rate never gets room past 1, even for a large limit.
    let mut large = rate_panel(Some(Zoom {
        around: 0.5,
        ceiling: 1.0,
    }));
    large.series[0].points[3].1 = 1.0;
    let large = large.y_axis();
    assert_eq!(large.hi, 1.0);
    assert!(large.ticks.iter().all(|&t| t <= 1.0), "{large:?}");
}

#[test]
fn points_beyond_a_zoomed_axis_are_hollow_on_its_edge_and_said_so() {
    let svg = panel_grid("t", "N", &[rate_panel(Some(RATE_ZOOM))], 1).unwrap();
    let ticks = numeric_labels(&svg)
        .into_iter()
        .filter(|t| *t < 5.0)
        .fold(f64::MIN, f64::max);
    assert!(ticks <= 0.25, "the highest y tick is {ticks}");
    assert!(texts(&svg).iter().any(|t| t == OFF_SCALE_WORDS));
    // "far" and "above" lie beyond the axis at every point: eight white
    // insides of markers, besides the background and the legend's marker.
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let white_insides = doc
        .descendants()
        .filter(|n| {
            ["circle", "rect"].contains(&n.tag_name().name())
                && n.attribute("fill") == Some("#FFFFFF")
        })
        .count();
    assert_eq!(white_insides, 1 + 8 + 1);
    let plain = panel_grid("t", "N", &[rate_panel(None)], 1).unwrap();
    assert!(!texts(&plain).iter().any(|t| t == OFF_SCALE_WORDS));
}

#[test]
fn lines_cut_at_the_axis_keep_their_slope() {
    let pieces = draw::clip_to_band(&[(0.0, 0.0), (1.0, 1.0), (2.0, 0.0), (3.0, 0.2)], 0.0, 0.5);
    assert_eq!(
        pieces,
        [
            vec![(0.0, 0.0), (0.5, 0.5)],
            vec![(1.5, 0.5), (2.0, 0.0), (3.0, 0.2)]
        ]
    );
    assert!(draw::clip_to_band(&[(0.0, 2.0), (1.0, 3.0)], 0.0, 1.0).is_empty());
    let inside = [(0.0, 0.1), (1.0, 0.2), (2.0, 0.3)];
    assert_eq!(draw::clip_to_band(&inside, 0.0, 1.0), [inside.to_vec()]);
}

#[test]
fn bar_charts_draw_their_reference_lines_over_the_bars() {
    let limit = [("limit 20".to_string(), 20.0)];
    let svg = grouped_bars("t", "x", "y", &layouts(), &agent_bars(true), &limit).unwrap();
    // The bars reach 16.8; the axis still shows the limit.
    assert!(numeric_labels(&svg).iter().any(|&t| t >= 20.0));
    let dashes = polylines_in(&svg, REFERENCE_COLOR);
    assert!(dashes.len() > 10, "{dashes:?}");
    let y = dashes[0][0].1;
    assert!(
        dashes.iter().flatten().all(|p| p.1 == y),
        "one horizontal line"
    );
    assert_eq!(reference_labels(&svg), "limit 20");
    let label_y = reference_lines(&svg)[0].y;
    assert!(
        (label_y - y).abs() <= 2.0,
        "label at {label_y}, line at {y}"
    );
    let without = grouped_bars("t", "x", "y", &layouts(), &agent_bars(true), &[]).unwrap();
    assert!(polylines_in(&without, REFERENCE_COLOR).is_empty());
}

#[test]
fn context_lines_are_thin_grey_and_named_once() {
    let context = Context {
        name: "other containers".into(),
        lines: many_series(5, 30).into_iter().map(|s| s.points).collect(),
    };
    let picked = many_series(2, 30);
    let svg = lines_with_context("t", "x", "y", &picked, &context, &[]).unwrap();
    let grey = polylines_in(&svg, CONTEXT_COLOR);
    assert_eq!(grey.len(), 5 + 1, "five lines and the legend's swatch");
    let doc = roxmltree::Document::parse(&svg).unwrap();
    assert!(doc
        .descendants()
        .filter(|n| n.attribute("stroke") == Some(&hex(CONTEXT_COLOR)))
        .all(|n| n.attribute("stroke-width") == Some("1")));
    assert_eq!(
        texts(&svg)
            .iter()
            .filter(|t| *t == "other containers")
            .count(),
        1
    );
    assert_eq!(
        stroke_colours(&svg)
            .iter()
            .filter(|c| **c == hex(PALETTE[0]))
            .count(),
        1
    );
}

/// sRGB to CIE L*a*b* (D65), through linear RGB and XYZ.
fn lab([r, g, b]: [f64; 3]) -> [f64; 3] {
    let xyz = [
        0.4124564 * r + 0.3575761 * g + 0.1804375 * b,
        0.2126729 * r + 0.7151522 * g + 0.0721750 * b,
        0.0193339 * r + 0.1191920 * g + 0.9503041 * b,
    ];
    let white = [0.95047, 1.0, 1.08883];
    let f = |t: f64| {
        let d: f64 = 6.0 / 29.0;
        if t > d.powi(3) {
            t.cbrt()
        } else {
            t / (3.0 * d * d) + 4.0 / 29.0
        }
    };
    let [fx, fy, fz] = [0, 1, 2].map(|i| f(xyz[i] / white[i]));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

fn linear(c: RGBColor) -> [f64; 3] {
    [c.0, c.1, c.2].map(|v| {
        let v = v as f64 / 255.0;
        if v <= 0.04045 {
            v / 12.92
        } else {
            ((v + 0.055) / 1.055).powf(2.4)
        }
    })
}

/// Machado, Oliveira and Fernandes (2009), severity 1, on linear RGB.
const PROTANOPIA: [[f64; 3]; 3] = [
    [0.152286, 1.052583, -0.204868],
    [0.114503, 0.786281, 0.099216],
    [-0.003882, -0.048116, 1.051998],
];
const DEUTERANOPIA: [[f64; 3]; 3] = [
    [0.367322, 0.860646, -0.227968],
    [0.280085, 0.672501, 0.047413],
    [-0.011820, 0.042940, 0.968881],
];

fn simulated(m: &[[f64; 3]; 3], c: [f64; 3]) -> [f64; 3] {
    m.map(|row| (row[0] * c[0] + row[1] * c[1] + row[2] * c[2]).clamp(0.0, 1.0))
}

/// CIE76 ΔE: the distance in L*a*b*; about 2 is just noticeable, and
/// thin lines and small markers need far more to be told apart.
fn delta_e(a: [f64; 3], b: [f64; 3]) -> f64 {
    let (a, b) = (lab(a), lab(b));
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The smallest ΔE between any two of `colours`, as seen with normal
/// vision and with each simulated deficiency, and the pair.
fn closest_pairs(colours: &[RGBColor]) -> Vec<(&'static str, f64, usize, usize)> {
    let identity = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    [
        ("normal vision", identity),
        ("protanopia", PROTANOPIA),
        ("deuteranopia", DEUTERANOPIA),
    ]
    .into_iter()
    .map(|(vision, m)| {
        let seen: Vec<[f64; 3]> = colours.iter().map(|&c| simulated(&m, linear(c))).collect();
        let mut closest = (vision, f64::INFINITY, 0, 0);
        for i in 0..seen.len() {
            for j in i + 1..seen.len() {
                let d = delta_e(seen[i], seen[j]);
                if d < closest.1 {
                    closest = (vision, d, i, j);
                }
            }
        }
        closest
    })
    .collect()
}

#[test]
fn palette_colours_differ_clearly_also_with_protanopia_and_deuteranopia() {
    const CLEARLY_APART: f64 = 15.0;
    assert!(PALETTE.len() >= 8, "one colour per agent");
    let mut colours = PALETTE.to_vec();
    colours.push(CONTEXT_COLOR);
    for (vision, distance, i, j) in closest_pairs(&colours) {
        assert!(
            distance >= CLEARLY_APART,
            "with {vision}, colours {i} and {j} are only ΔE {distance:.1} apart"
        );
    }
    // The check can fail: Matplotlib's default colours have red and green
    // that protanopes and deuteranopes cannot tell apart.
    let tab10 = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
    ];
    let worst = closest_pairs(&tab10);
    assert!(worst[0].1 >= CLEARLY_APART, "{worst:?}");
    assert!(
        worst[1].1 < CLEARLY_APART && worst[2].1 < CLEARLY_APART,
        "{worst:?}"
    );
}
