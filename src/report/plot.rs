//! Deterministic SVG charts for reports, drawn with plotters.
//!
//! Every chart has a title, axis descriptions, a legend when it shows two or
//! more series, and optional error bars. Output depends only on the input:
//! the same data always yields a byte-identical SVG string.
//!
//! Non-finite values (NaN, ±∞) are skipped rather than drawn; a line is broken
//! where a point is skipped so that no segment suggests data that is absent.

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// One bar per category, e.g. one agent's mean throughput for every layout.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    /// Legend entry.
    pub name: String,
    /// One value per category; missing or non-finite entries leave a gap.
    pub values: Vec<f64>,
    /// Absolute lower end of the error bar per category (e.g. CI low).
    pub err_lo: Option<Vec<f64>>,
    /// Absolute upper end of the error bar per category (e.g. CI high).
    pub err_hi: Option<Vec<f64>>,
}

/// A polyline with markers, e.g. CV% against θ for one agent.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LineSeries {
    /// Legend entry.
    pub name: String,
    /// `(x, y)` points in drawing order.
    pub points: Vec<(f64, f64)>,
    /// Absolute `(lo, hi)` error bounds per point.
    pub err: Option<Vec<(f64, f64)>>,
}

/// Font stack for all chart text: DejaVu Sans has θ, ±, ≤ and friends; the
/// generic fallback keeps the SVG legible in viewers that lack it.
const FONT: &str = "DejaVu Sans, sans-serif";
const CHART_SIZE: (u32, u32) = (800, 480);
/// plotters writes `font-size = size / 1.24` into SVG; sizes below are the
/// pixel sizes wanted in the SVG.
const PLOTTERS_FONT_SCALE: f64 = 1.24;
/// Conservative average advance of DejaVu Sans in em, used to keep legend
/// entries and titles from overlapping (plotters cannot measure SVG text).
const AVG_CHAR_EM: f64 = 0.62;
const TITLE_PX: f64 = 20.0;
const AXIS_DESC_PX: f64 = 15.0;
const TICK_PX: f64 = 13.0;
const LEGEND_PX: f64 = 13.0;
const LEGEND_ROW_HEIGHT: u32 = 22;
const MARKER_RADIUS: i32 = 4;
const LINE_WIDTH: u32 = 2;

const TEXT_COLOR: RGBColor = RGBColor(33, 33, 33);
const GRID_COLOR: RGBColor = RGBColor(225, 225, 225);
const AXIS_COLOR: RGBColor = RGBColor(90, 90, 90);
const ERROR_BAR_COLOR: RGBColor = RGBColor(40, 40, 40);
/// Tableau 10: distinguishable on screen and in print.
const PALETTE: [RGBColor; 10] = [
    RGBColor(78, 121, 167),
    RGBColor(242, 142, 43),
    RGBColor(225, 87, 89),
    RGBColor(118, 183, 178),
    RGBColor(89, 161, 79),
    RGBColor(237, 201, 72),
    RGBColor(176, 122, 161),
    RGBColor(255, 157, 167),
    RGBColor(156, 117, 95),
    RGBColor(186, 176, 172),
];
const REFERENCE_LINE_COLORS: [RGBColor; 3] = [
    RGBColor(90, 90, 90),
    RGBColor(170, 30, 30),
    RGBColor(30, 80, 150),
];

type PlotArea<'a> = DrawingArea<SVGBackend<'a>, Cartesian2d<Axis, Axis>>;

/// Grouped bar chart: one group per category, one bar per series, with
/// optional error bars from `err_lo`/`err_hi`.
pub fn grouped_bars(
    title: &str,
    x_label: &str,
    y_label: &str,
    categories: &[String],
    series: &[Series],
) -> anyhow::Result<String> {
    let extents = series.iter().flat_map(|s| s.extent(categories.len()));
    let y_axis = Axis::covering(extents, true, 6);
    let category_count = categories.len().max(1);
    let x_axis = Axis::categorical(categories.len());

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, CHART_SIZE).into_drawing_area();
        root.fill(&WHITE)?;
        let body = draw_title(&root, title)?;
        let legend: Vec<LegendEntry> = series
            .iter()
            .enumerate()
            .map(|(i, s)| LegendEntry::bar(&s.name, i))
            .collect();
        let body = draw_legend(&body, &legend)?;

        let mut chart = ChartBuilder::on(&body)
            .margin_top(8)
            .margin_right(24)
            .margin_left(8)
            .margin_bottom(8)
            .x_label_area_size(58)
            .y_label_area_size(78)
            .build_cartesian_2d(x_axis, y_axis.clone())?;

        let plot_width_px = chart.plotting_area().dim_in_pixel().0 as f64;
        let slot_px = plot_width_px / category_count as f64;
        let longest_category = categories
            .iter()
            .map(|c| c.chars().count())
            .max()
            .unwrap_or(0);
        let category_px = fit_font_px(longest_category, slot_px * 0.95, TICK_PX, 7.0);
        let category_label = |v: &f64| category_at(categories, *v);
        let value_label = |v: &f64| y_axis.format(*v);
        chart
            .configure_mesh()
            .disable_x_mesh()
            .bold_line_style(GRID_COLOR)
            .axis_style(AXIS_COLOR)
            .x_label_style(text_style(category_px))
            .y_label_style(text_style(TICK_PX))
            .axis_desc_style(text_style(AXIS_DESC_PX))
            .x_label_formatter(&category_label)
            .y_label_formatter(&value_label)
            .x_desc(x_label)
            .y_desc(y_label)
            .draw()?;

        let plot = chart.plotting_area();
        const GROUP_WIDTH: f64 = 0.8;
        let bar_width = GROUP_WIDTH / series.len().max(1) as f64;
        let bar_center = |series_index: usize, category: usize| {
            category as f64 - GROUP_WIDTH / 2.0 + (series_index as f64 + 0.5) * bar_width
        };
        // Bars first, error bars afterwards, so no bar hides a neighbour's whisker.
        for (series_index, s) in series.iter().enumerate() {
            let color = series_color(series_index);
            for category in 0..categories.len() {
                let Some(&value) = s.values.get(category).filter(|v| v.is_finite()) else {
                    continue;
                };
                let center = bar_center(series_index, category);
                let half = bar_width * 0.45;
                plot.draw(&Rectangle::new(
                    [(center - half, 0.0), (center + half, value)],
                    color.filled(),
                ))?;
            }
        }
        let cap_px = ((slot_px * bar_width * 0.25) as i32).clamp(2, 8);
        for (series_index, s) in series.iter().enumerate() {
            for category in 0..categories.len() {
                if let Some((lo, hi)) = s.error_bounds(category) {
                    let x = bar_center(series_index, category);
                    draw_error_bar(plot, x, lo, hi, cap_px, ERROR_BAR_COLOR)?;
                }
            }
        }
        if y_axis.is_empty {
            draw_no_data(plot)?;
        }
        root.present()?;
    }
    Ok(svg)
}

/// Line chart with markers, optional per-point error bars, and labelled
/// dashed horizontal reference lines such as `("critical limit", 0.9)`.
pub fn lines(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[LineSeries],
    hlines: &[(String, f64)],
) -> anyhow::Result<String> {
    let x_axis = Axis::covering(series.iter().flat_map(LineSeries::x_values), false, 8);
    let reference_values = hlines.iter().map(|(_, y)| *y);
    let y_axis = Axis::covering(
        series
            .iter()
            .flat_map(LineSeries::y_extent)
            .chain(reference_values),
        false,
        6,
    );
    let names: Vec<&str> = series.iter().map(|s| s.name.as_str()).collect();

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, CHART_SIZE).into_drawing_area();
        root.fill(&WHITE)?;
        let body = draw_title(&root, title)?;
        let legend: Vec<LegendEntry> = names
            .iter()
            .enumerate()
            .map(|(i, name)| LegendEntry::line(name, i))
            .collect();
        let body = draw_legend(&body, &legend)?;

        let mut chart = ChartBuilder::on(&body)
            .margin_top(8)
            .margin_right(24)
            .margin_left(8)
            .margin_bottom(8)
            .x_label_area_size(58)
            .y_label_area_size(78)
            .build_cartesian_2d(x_axis.clone(), y_axis.clone())?;
        draw_mesh(
            &mut chart,
            &x_axis,
            &y_axis,
            x_label,
            y_label,
            TICK_PX,
            AXIS_DESC_PX,
        )?;

        let plot = chart.plotting_area();
        for (index, (label, y)) in hlines.iter().enumerate() {
            draw_reference_line(plot, &x_axis, label, *y, index)?;
        }
        for (index, line) in series.iter().enumerate() {
            draw_line_series(plot, line, index, 6)?;
        }
        if x_axis.is_empty {
            draw_no_data(plot)?;
        }
        root.present()?;
    }
    Ok(svg)
}

/// A grid of line charts sharing both axes, e.g. one panel per layout, laid
/// out `columns` wide (at least 1) with one legend for all panels. A series
/// keeps its colour and marker in every panel because both are chosen by name.
pub fn small_multiples(
    title: &str,
    x_label: &str,
    y_label: &str,
    panels: &[(String, Vec<LineSeries>)],
    columns: usize,
) -> anyhow::Result<String> {
    let all_series = || panels.iter().flat_map(|(_, series)| series.iter());
    let x_axis = Axis::covering(all_series().flat_map(LineSeries::x_values), false, 5);
    let y_axis = Axis::covering(all_series().flat_map(LineSeries::y_extent), false, 4);
    let mut names: Vec<&str> = Vec::new();
    for s in all_series() {
        if !names.contains(&s.name.as_str()) {
            names.push(&s.name);
        }
    }

    let columns = columns.clamp(1, panels.len().max(1));
    let rows = panels.len().div_ceil(columns).max(1);
    const Y_DESC_STRIP: u32 = 30;
    const X_DESC_STRIP: u32 = 32;
    let width = CHART_SIZE.0;
    let panel_width = (width - Y_DESC_STRIP) as f64 / columns as f64;
    let panel_height = (panel_width * 0.62).clamp(190.0, 320.0) as u32;
    let legend_rows = legend_row_count(&names, width);
    let height = title_height()
        + legend_rows * LEGEND_ROW_HEIGHT
        + 8
        + rows as u32 * panel_height
        + X_DESC_STRIP;

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE)?;
        let body = draw_title(&root, title)?;
        let legend: Vec<LegendEntry> = names
            .iter()
            .enumerate()
            .map(|(i, name)| LegendEntry::line(name, i))
            .collect();
        let body = draw_legend(&body, &legend)?;

        let (y_desc_area, body) = body.split_horizontally(Y_DESC_STRIP);
        let (grid, x_desc_area) =
            body.split_vertically(body.dim_in_pixel().1.saturating_sub(X_DESC_STRIP));
        let (_, desc_height) = y_desc_area.dim_in_pixel();
        y_desc_area.draw(&Text::new(
            y_label.to_string(),
            (12, desc_height as i32 / 2),
            text_style(AXIS_DESC_PX)
                .transform(FontTransform::Rotate270)
                .pos(Pos::new(HPos::Center, VPos::Center)),
        ))?;
        let (desc_width, _) = x_desc_area.dim_in_pixel();
        x_desc_area.draw(&Text::new(
            x_label.to_string(),
            (desc_width as i32 / 2, X_DESC_STRIP as i32 / 2),
            text_style(AXIS_DESC_PX).pos(Pos::new(HPos::Center, VPos::Center)),
        ))?;

        if panels.is_empty() {
            grid.draw(&Text::new(
                "No data",
                (
                    grid.dim_in_pixel().0 as i32 / 2,
                    grid.dim_in_pixel().1 as i32 / 2,
                ),
                text_style(TICK_PX).pos(Pos::new(HPos::Center, VPos::Center)),
            ))?;
        }
        let cells = grid.split_evenly((rows, columns));
        for ((panel_title, series), cell) in panels.iter().zip(cells.iter()) {
            let caption_px =
                fit_font_px(panel_title.chars().count(), panel_width - 16.0, 14.0, 8.0);
            let mut chart = ChartBuilder::on(cell)
                .margin(6)
                .margin_right(16)
                .caption(panel_title, text_style(caption_px))
                .x_label_area_size(24)
                .y_label_area_size(50)
                .build_cartesian_2d(x_axis.clone(), y_axis.clone())?;
            draw_mesh(&mut chart, &x_axis, &y_axis, "", "", 11.0, 0.0)?;
            let plot = chart.plotting_area();
            for line in series {
                let style_index = names.iter().position(|n| *n == line.name).unwrap_or(0);
                draw_line_series(plot, line, style_index, 4)?;
            }
        }
        root.present()?;
    }
    Ok(svg)
}

impl Series {
    fn error_bounds(&self, category: usize) -> Option<(f64, f64)> {
        let value = self.values.get(category).copied();
        let bound = |bounds: &Option<Vec<f64>>| {
            bounds
                .as_ref()
                .and_then(|b| b.get(category).copied())
                .filter(|v| v.is_finite())
        };
        let (lo, hi) = (bound(&self.err_lo), bound(&self.err_hi));
        if lo.is_none() && hi.is_none() {
            return None;
        }
        // A one-sided interval is drawn from the bar top to the given bound.
        let anchor = value.filter(|v| v.is_finite());
        let lo = lo.or(anchor)?;
        let hi = hi.or(anchor)?;
        Some((lo.min(hi), lo.max(hi)))
    }

    /// Every value and error bound drawn for the first `categories` categories.
    fn extent(&self, categories: usize) -> impl Iterator<Item = f64> + '_ {
        let values = self.values.iter().take(categories).copied();
        let bounds = (0..categories)
            .flat_map(|c| self.error_bounds(c))
            .flat_map(|(lo, hi)| [lo, hi]);
        values.chain(bounds)
    }
}

impl LineSeries {
    /// Points with both coordinates finite, with their index.
    fn drawn_points(&self) -> impl Iterator<Item = (usize, (f64, f64))> + '_ {
        self.points
            .iter()
            .copied()
            .enumerate()
            .filter(|(_, (x, y))| x.is_finite() && y.is_finite())
    }

    fn x_values(&self) -> impl Iterator<Item = f64> + '_ {
        self.drawn_points().map(|(_, (x, _))| x)
    }

    fn y_extent(&self) -> impl Iterator<Item = f64> + '_ {
        self.drawn_points().flat_map(|(index, (_, y))| {
            let (lo, hi) = self.error_bounds(index).unwrap_or((y, y));
            [y, lo, hi]
        })
    }

    fn error_bounds(&self, index: usize) -> Option<(f64, f64)> {
        let (lo, hi) = *self.err.as_ref()?.get(index)?;
        (lo.is_finite() && hi.is_finite()).then(|| (lo.min(hi), lo.max(hi)))
    }
}

/// A linear axis with "nice" tick positions (1, 2, 2.5 or 5 × 10ⁿ).
#[derive(Debug, Clone, PartialEq)]
struct Axis {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
    decimals: usize,
    /// No finite value was given; the axis shows a placeholder range.
    is_empty: bool,
}

impl Axis {
    fn covering(
        values: impl Iterator<Item = f64>,
        include_zero: bool,
        target_ticks: usize,
    ) -> Axis {
        let (min, max) = values
            .filter(|v| v.is_finite())
            .fold(None, |acc: Option<(f64, f64)>, v| match acc {
                None => Some((v, v)),
                Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
            })
            .map_or((f64::NAN, f64::NAN), |extent| extent);
        let is_empty = !min.is_finite();
        let (mut lo, mut hi) = if is_empty { (0.0, 1.0) } else { (min, max) };
        if include_zero {
            lo = lo.min(0.0);
            hi = hi.max(0.0);
        }
        let span = hi - lo;
        if span <= f64::EPSILON * hi.abs().max(lo.abs()).max(1.0) {
            let pad = if hi == 0.0 { 1.0 } else { hi.abs() * 0.1 };
            lo -= pad;
            hi += pad;
        }
        let step = nice_step((hi - lo) / target_ticks.max(1) as f64);
        let (data_lo, data_hi) = (lo, hi);
        let mut lo = (data_lo / step).floor() * step;
        let mut hi = (data_hi / step).ceil() * step;
        // Data touching an end gets one more step of room so that extreme
        // markers and whiskers do not sit on the frame; a bar baseline at
        // zero stays flush with the axis.
        let touch = (hi - lo) * 0.01;
        if data_lo - lo < touch && !(include_zero && data_lo == 0.0) {
            lo -= step;
        }
        if hi - data_hi < touch && !(include_zero && data_hi == 0.0) {
            hi += step;
        }
        let first = (lo / step).round() as i64;
        let last = (hi / step).round() as i64;
        let ticks = (first..=last)
            .map(|k| k as f64 * step)
            .map(|t| if t == 0.0 { 0.0 } else { t })
            .collect();
        Axis {
            lo,
            hi,
            ticks,
            decimals: decimals_for_step(step),
            is_empty,
        }
    }

    /// Category `i` is centred on `x = i`, each in a slot one unit wide.
    fn categorical(count: usize) -> Axis {
        Axis {
            lo: -0.5,
            hi: count.max(1) as f64 - 0.5,
            ticks: (0..count).map(|i| i as f64).collect(),
            decimals: 0,
            is_empty: count == 0,
        }
    }

    fn format(&self, value: f64) -> String {
        let magnitude = self.lo.abs().max(self.hi.abs());
        if magnitude >= 1e6 || self.decimals > 5 {
            if value == 0.0 {
                return "0".to_string();
            }
            let text = format!("{value:.3e}");
            let (mantissa, exponent) = text.split_once('e').unwrap_or((&text, "0"));
            let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
            return format!("{mantissa}e{exponent}");
        }
        let text = format!("{value:.*}", self.decimals);
        // "-0.0" reads as a sign error; rounding can produce it near zero.
        if text
            .trim_start_matches('-')
            .chars()
            .all(|c| c == '0' || c == '.')
        {
            text.trim_start_matches('-').to_string()
        } else {
            text
        }
    }
}

/// plotters draws grid lines and tick labels exactly at `ticks`; its own
/// tick heuristic may miss category centres and ignores our number format.
impl Ranged for Axis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        RangedCoordf64::from(self.lo..self.hi).map(value, limit)
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

fn nice_step(raw: f64) -> f64 {
    if !raw.is_finite() || raw <= 0.0 {
        return 1.0;
    }
    let magnitude = 10f64.powf(raw.log10().floor());
    let fraction = raw / magnitude;
    let nice = [1.0, 2.0, 2.5, 5.0, 10.0]
        .into_iter()
        .find(|n| fraction <= *n + 1e-9)
        .unwrap_or(10.0);
    nice * magnitude
}

fn decimals_for_step(step: f64) -> usize {
    (0..=12)
        .find(|d| {
            let scaled = step * 10f64.powi(*d as i32);
            (scaled - scaled.round()).abs() < 1e-6 * scaled.abs().max(1.0)
        })
        .unwrap_or(12)
}

fn category_at(categories: &[String], position: f64) -> String {
    let index = position.round();
    if index < 0.0 {
        return String::new();
    }
    categories.get(index as usize).cloned().unwrap_or_default()
}

fn text_style(svg_px: f64) -> TextStyle<'static> {
    TextStyle::from((FONT, svg_px * PLOTTERS_FONT_SCALE).into_font()).color(&TEXT_COLOR)
}

fn estimated_width_px(chars: usize, svg_px: f64) -> f64 {
    chars as f64 * svg_px * AVG_CHAR_EM
}

/// Largest font size (down to `min_px`) at which `chars` characters fit `width_px`.
fn fit_font_px(chars: usize, width_px: f64, preferred_px: f64, min_px: f64) -> f64 {
    let needed = estimated_width_px(chars, preferred_px);
    if needed <= width_px || needed == 0.0 {
        preferred_px
    } else {
        (preferred_px * width_px / needed).max(min_px)
    }
}

fn series_color(index: usize) -> RGBColor {
    PALETTE[index % PALETTE.len()]
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Marker {
    Circle,
    Square,
    Triangle,
    Diamond,
}

/// Marker shapes cycle independently of colours so that series stay
/// distinguishable in greyscale print.
fn series_marker(index: usize) -> Marker {
    [
        Marker::Circle,
        Marker::Square,
        Marker::Triangle,
        Marker::Diamond,
    ][index % 4]
}

fn draw_marker<CT>(
    area: &DrawingArea<SVGBackend<'_>, CT>,
    at: CT::From,
    marker: Marker,
    color: RGBColor,
) -> anyhow::Result<()>
where
    CT: CoordTranslate,
{
    let r = MARKER_RADIUS;
    let style = color.filled();
    match marker {
        Marker::Circle => area.draw(&(EmptyElement::at(at) + Circle::new((0, 0), r, style)))?,
        Marker::Square => {
            area.draw(&(EmptyElement::at(at) + Rectangle::new([(-r, -r), (r, r)], style)))?
        }
        Marker::Triangle => {
            area.draw(&(EmptyElement::at(at) + TriangleMarker::new((0, 0), r + 1, style)))?
        }
        Marker::Diamond => area.draw(
            &(EmptyElement::at(at)
                + Polygon::new(
                    vec![(0, -r - 1), (r + 1, 0), (0, r + 1), (-r - 1, 0)],
                    style,
                )),
        )?,
    }
    Ok(())
}

/// Whisker from `lo` to `hi` at `x` with caps `cap_px` wide on each side.
fn draw_error_bar(
    plot: &PlotArea<'_>,
    x: f64,
    lo: f64,
    hi: f64,
    cap_px: i32,
    color: RGBColor,
) -> anyhow::Result<()> {
    let style = color.stroke_width(1);
    plot.draw(&PathElement::new(vec![(x, lo), (x, hi)], style))?;
    for end in [lo, hi] {
        plot.draw(
            &(EmptyElement::at((x, end))
                + PathElement::new(vec![(-cap_px, 0), (cap_px, 0)], style)),
        )?;
    }
    Ok(())
}

fn draw_line_series(
    plot: &PlotArea<'_>,
    line: &LineSeries,
    style_index: usize,
    cap_px: i32,
) -> anyhow::Result<()> {
    let color = series_color(style_index);
    let drawable = |(x, y): &(f64, f64)| x.is_finite() && y.is_finite();
    for run in line.points.split(|p| !drawable(p)).filter(|r| r.len() > 1) {
        plot.draw(&PathElement::new(
            run.to_vec(),
            color.stroke_width(LINE_WIDTH),
        ))?;
    }
    for (index, (x, _)) in line.drawn_points() {
        if let Some((lo, hi)) = line.error_bounds(index) {
            draw_error_bar(plot, x, lo, hi, cap_px, color)?;
        }
    }
    for (_, point) in line.drawn_points() {
        draw_marker(plot, point, series_marker(style_index), color)?;
    }
    Ok(())
}

fn draw_reference_line(
    plot: &PlotArea<'_>,
    x_axis: &Axis,
    label: &str,
    y: f64,
    index: usize,
) -> anyhow::Result<()> {
    if !y.is_finite() {
        return Ok(());
    }
    let color = REFERENCE_LINE_COLORS[index % REFERENCE_LINE_COLORS.len()];
    let dashes = DashedLineSeries::new(
        vec![(x_axis.lo, y), (x_axis.hi, y)],
        8,
        5,
        color.stroke_width(1),
    );
    for dash in dashes {
        plot.draw(&dash)?;
    }
    // Alternating ends keeps labels of nearby lines apart.
    let (x, h_pos, dx) = if index.is_multiple_of(2) {
        (x_axis.hi, HPos::Right, -6)
    } else {
        (x_axis.lo, HPos::Left, 6)
    };
    plot.draw(
        &(EmptyElement::at((x, y))
            + Text::new(
                label.to_string(),
                (dx, -4),
                text_style(12.0)
                    .color(&color)
                    .pos(Pos::new(h_pos, VPos::Bottom)),
            )),
    )?;
    Ok(())
}

fn draw_mesh(
    chart: &mut ChartContext<'_, SVGBackend<'_>, Cartesian2d<Axis, Axis>>,
    x_axis: &Axis,
    y_axis: &Axis,
    x_label: &str,
    y_label: &str,
    tick_px: f64,
    desc_px: f64,
) -> anyhow::Result<()> {
    let x_format = |v: &f64| x_axis.format(*v);
    let y_format = |v: &f64| y_axis.format(*v);
    let mut mesh = chart.configure_mesh();
    mesh.bold_line_style(GRID_COLOR)
        .axis_style(AXIS_COLOR)
        .label_style(text_style(tick_px))
        .x_label_formatter(&x_format)
        .y_label_formatter(&y_format);
    if !x_label.is_empty() || !y_label.is_empty() {
        mesh.axis_desc_style(text_style(desc_px))
            .x_desc(x_label)
            .y_desc(y_label);
    }
    mesh.draw()?;
    Ok(())
}

fn draw_no_data(plot: &PlotArea<'_>) -> anyhow::Result<()> {
    let (width, height) = plot.dim_in_pixel();
    let (x_range, y_range) = (plot.get_x_range(), plot.get_y_range());
    let center = (
        (x_range.start + x_range.end) / 2.0,
        (y_range.start + y_range.end) / 2.0,
    );
    if width > 0 && height > 0 {
        plot.draw(&Text::new(
            "No data",
            center,
            text_style(TICK_PX).pos(Pos::new(HPos::Center, VPos::Center)),
        ))?;
    }
    Ok(())
}

fn title_height() -> u32 {
    (TITLE_PX * 2.0) as u32
}

/// Draws the title centred at the top and returns the area below it.
fn draw_title<'a>(
    root: &DrawingArea<SVGBackend<'a>, Shift>,
    title: &str,
) -> anyhow::Result<DrawingArea<SVGBackend<'a>, Shift>> {
    let (width, _) = root.dim_in_pixel();
    let px = fit_font_px(title.chars().count(), width as f64 - 24.0, TITLE_PX, 9.0);
    root.draw(&Text::new(
        title.to_string(),
        (width as i32 / 2, (title_height() / 2) as i32),
        text_style(px).pos(Pos::new(HPos::Center, VPos::Center)),
    ))?;
    Ok(root.split_vertically(title_height()).1)
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Swatch {
    Bar,
    Line(Marker),
}

struct LegendEntry<'n> {
    name: &'n str,
    color: RGBColor,
    swatch: Swatch,
}

impl<'n> LegendEntry<'n> {
    fn bar(name: &'n str, index: usize) -> Self {
        let color = series_color(index);
        LegendEntry {
            name,
            color,
            swatch: Swatch::Bar,
        }
    }

    fn line(name: &'n str, index: usize) -> Self {
        let swatch = Swatch::Line(series_marker(index));
        LegendEntry {
            name,
            color: series_color(index),
            swatch,
        }
    }
}

const LEGEND_SWATCH_PX: f64 = 30.0;
const LEGEND_GAP_PX: f64 = 22.0;

fn legend_entry_width(name: &str) -> f64 {
    LEGEND_SWATCH_PX + estimated_width_px(name.chars().count(), LEGEND_PX) + LEGEND_GAP_PX
}

/// Splits entries greedily into rows that fit `width` pixels.
fn legend_rows<T>(entries: &[T], name: impl Fn(&T) -> &str, width: u32) -> Vec<&[T]> {
    let available = width as f64 - 40.0;
    let mut rows = Vec::new();
    let mut start = 0;
    let mut used = 0.0;
    for (index, entry) in entries.iter().enumerate() {
        let entry_width = legend_entry_width(name(entry));
        if index > start && used + entry_width > available {
            rows.push(&entries[start..index]);
            start = index;
            used = 0.0;
        }
        used += entry_width;
    }
    if start < entries.len() {
        rows.push(&entries[start..]);
    }
    rows
}

fn legend_row_count(names: &[&str], width: u32) -> u32 {
    if names.len() < 2 {
        return 0;
    }
    legend_rows(names, |n| n, width).len() as u32
}

/// Draws a centred legend strip when there are two or more entries and
/// returns the area below it; a single series needs no legend.
fn draw_legend<'a>(
    area: &DrawingArea<SVGBackend<'a>, Shift>,
    entries: &[LegendEntry],
) -> anyhow::Result<DrawingArea<SVGBackend<'a>, Shift>> {
    if entries.len() < 2 {
        return Ok(area.clone());
    }
    let (width, _) = area.dim_in_pixel();
    let rows = legend_rows(entries, |e| e.name, width);
    for (row_index, row) in rows.iter().enumerate() {
        let row_width: f64 = row.iter().map(|e| legend_entry_width(e.name)).sum();
        let mut x = (width as f64 - row_width + LEGEND_GAP_PX) / 2.0;
        let y = (row_index as u32 * LEGEND_ROW_HEIGHT + LEGEND_ROW_HEIGHT / 2) as i32;
        for entry in row.iter() {
            let left = x as i32;
            match entry.swatch {
                Swatch::Bar => {
                    area.draw(&Rectangle::new(
                        [(left + 6, y - 6), (left + 18, y + 6)],
                        entry.color.filled(),
                    ))?;
                }
                Swatch::Line(marker) => {
                    area.draw(&PathElement::new(
                        vec![(left, y), (left + 24, y)],
                        entry.color.stroke_width(LINE_WIDTH),
                    ))?;
                    draw_marker(area, (left + 12, y), marker, entry.color)?;
                }
            }
            area.draw(&Text::new(
                entry.name.to_string(),
                (left + LEGEND_SWATCH_PX as i32, y),
                text_style(LEGEND_PX).pos(Pos::new(HPos::Left, VPos::Center)),
            ))?;
            x += legend_entry_width(entry.name);
        }
    }
    let legend_height = rows.len() as u32 * LEGEND_ROW_HEIGHT + 8;
    Ok(area.split_vertically(legend_height).1)
}

#[cfg(test)]
mod tests {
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
        let svg =
            small_multiples("CV% against θ per layout", "θ [-]", "CV [%]", &panels, 3).unwrap();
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
        let flat = Axis::covering([3.0, 3.0].into_iter(), false, 6);
        assert!(flat.lo < 3.0 && flat.hi > 3.0);
        let unit = Axis::covering([0.0, 1.0].into_iter(), true, 5);
        assert_eq!(
            unit.ticks
                .iter()
                .map(|t| unit.format(*t))
                .collect::<Vec<_>>(),
            ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0", "1.2"]
        );
        let quarters = Axis::covering([0.0, 1.0].into_iter(), true, 4);
        assert_eq!(quarters.format(0.25), "0.25");
        let big = Axis::covering([0.0, 3.0e6].into_iter(), true, 6);
        assert_eq!(big.format(1.5e6), "1.5e6");
        assert_eq!(big.format(0.0), "0");
        let empty = Axis::covering(std::iter::empty(), false, 6);
        assert!(empty.is_empty && empty.lo < empty.hi);
    }
}
