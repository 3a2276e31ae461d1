//! Deterministic SVG charts for reports, drawn with plotters.
//!
//! Every chart has a title, axis descriptions, a legend when it shows two or
//! more series, and optional error bars. Output depends only on the input:
//! the same data always yields a byte-identical SVG string.
//!
//! Non-finite values (NaN, ±∞) are skipped rather than drawn; a line is broken
//! where a point is skipped so that no segment suggests data that is absent.

mod axis;
mod draw;
mod grid;
mod legend;
mod margin;
#[cfg(test)]
mod tests;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use axis::{category_at, Axis, Zero};
use draw::{
    draw_context_line, draw_error_bar, draw_line_series, draw_mesh, draw_no_data,
    draw_reference_line, draw_title, fit_font_px, series_color, text_style, title_height, wrap,
};
use legend::{draw_legend, legend_row_count, LegendEntry};
use margin::MarginLabels;

pub use grid::{status_grid, GridCell, GridRow, Mark};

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

/// Series with more points than this are drawn as lines without markers:
/// markers that close together would merge into a band and hide the line.
const MARKED_POINTS_MAX: usize = 60;

/// A polyline with markers (up to [`MARKED_POINTS_MAX`] points), e.g. CV%
/// against θ for one agent.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LineSeries {
    /// Legend entry.
    pub name: String,
    /// `(x, y)` points in drawing order.
    pub points: Vec<(f64, f64)>,
    /// Absolute `(lo, hi)` error bounds per point.
    pub err: Option<Vec<(f64, f64)>>,
}

/// Thin grey lines drawn beneath a line chart's series and named once in
/// its legend, e.g. the containers a trace does not pick out.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Context {
    /// Legend entry of all the lines.
    pub name: String,
    /// `(x, y)` points of each line, in drawing order.
    pub lines: Vec<Vec<(f64, f64)>>,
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
/// Chart titles, one size in every chart: a long one takes two lines.
const TITLE_PX: f64 = 16.0;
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
/// Okabe and Ito's Color Universal Design palette: eight colours
/// told apart with protanopia and deuteranopia as well, enough for every
/// agent. Its yellow, faint on white, comes last, used only by an eighth
/// series. Series past the eighth repeat a colour with another dash
/// pattern ([`draw::series_dash`]), so 24 series stay distinct.
const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(230, 159, 0),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
];
/// Reference lines are grey and dashed, apart from every series' colour
/// (and a shade off the axes'); their labels beside them tell them apart.
const REFERENCE_COLOR: RGBColor = RGBColor(100, 100, 100);
const CONTEXT_COLOR: RGBColor = RGBColor(200, 200, 200);
/// Panel captions, one size in every panel: a long one takes two lines.
const PANEL_TITLE_PX: f64 = 13.0;
const PANEL_TICK_PX: f64 = 11.0;
/// Reference labels of a whole chart, and of a panel.
const CHART_MARGIN_LABELS: MarginLabels = MarginLabels {
    px: 12.0,
    max_width_px: 150.0,
};
const PANEL_MARGIN_LABELS: MarginLabels = MarginLabels {
    px: 11.0,
    max_width_px: 70.0,
};
/// A chart's right margin when it has no reference labels.
const PLAIN_RIGHT_MARGIN: u32 = 24;
const PANEL_RIGHT_MARGIN: u32 = 16;
/// A zoomed panel's y axis reaches this many times the value it is zoomed
/// to, as far as the values near that value need.
const ZOOM_FACTOR: f64 = 3.0;

type PlotArea<'a> = DrawingArea<SVGBackend<'a>, Cartesian2d<Axis, Axis>>;

/// Grouped bar chart: one group per category, one bar per series, with
/// optional error bars from `err_lo`/`err_hi` and labelled dashed
/// horizontal reference lines such as `("limit", 5.0)` over the bars.
pub fn grouped_bars(
    title: &str,
    x_label: &str,
    y_label: &str,
    categories: &[String],
    series: &[Series],
    hlines: &[(String, f64)],
) -> anyhow::Result<String> {
    let extents = series.iter().flat_map(|s| s.extent(categories.len()));
    let reference_values = hlines.iter().map(|(_, y)| *y);
    let y_axis = Axis::covering(extents.chain(reference_values), Zero::Always, 6);
    let right_margin =
        CHART_MARGIN_LABELS.strip_width(hlines.iter().map(|(l, _)| l.as_str()), PLAIN_RIGHT_MARGIN);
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
            .margin_right(right_margin)
            .margin_left(8)
            .margin_bottom(8)
            .x_label_area_size(58)
            .y_label_area_size(78)
            .build_cartesian_2d(x_axis.clone(), y_axis.clone())?;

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
                if let Some(bounds) = s.error_bounds(category) {
                    let x = bar_center(series_index, category);
                    draw_error_bar(plot, x, bounds, &y_axis, cap_px, ERROR_BAR_COLOR)?;
                }
            }
        }
        for (_, y) in hlines {
            draw_reference_line(plot, &x_axis, *y)?;
        }
        CHART_MARGIN_LABELS.draw(&root, plot, hlines)?;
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
    lines_with_context(title, x_label, y_label, series, &Context::default(), hlines)
}

/// [`lines`] over the thin grey lines of `context`, which its legend names
/// once: the series stand out, the context shows what they are among.
pub fn lines_with_context(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[LineSeries],
    context: &Context,
    hlines: &[(String, f64)],
) -> anyhow::Result<String> {
    let context_points = || {
        context
            .lines
            .iter()
            .flatten()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
    };
    let x_axis = Axis::covering(
        series
            .iter()
            .flat_map(LineSeries::x_values)
            .chain(context_points().map(|p| p.0)),
        Zero::Never,
        8,
    );
    let reference_values = hlines.iter().map(|(_, y)| *y);
    let y_axis = Axis::covering(
        series
            .iter()
            .flat_map(LineSeries::y_extent)
            .chain(context_points().map(|p| p.1))
            .chain(reference_values),
        Zero::IfNonNegative,
        6,
    );
    let marked = series.iter().all(LineSeries::is_marked);
    let mut legend: Vec<LegendEntry> = series
        .iter()
        .enumerate()
        .map(|(i, s)| LegendEntry::line(&s.name, i, marked))
        .collect();
    if !context.lines.is_empty() {
        legend.push(LegendEntry::context(&context.name));
    }
    let right_margin =
        CHART_MARGIN_LABELS.strip_width(hlines.iter().map(|(l, _)| l.as_str()), PLAIN_RIGHT_MARGIN);

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, CHART_SIZE).into_drawing_area();
        root.fill(&WHITE)?;
        let body = draw_title(&root, title)?;
        let body = draw_legend(&body, &legend)?;

        let mut chart = ChartBuilder::on(&body)
            .margin_top(8)
            .margin_right(right_margin)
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
        for points in &context.lines {
            draw_context_line(plot, points, &y_axis)?;
        }
        for (_, y) in hlines {
            draw_reference_line(plot, &x_axis, *y)?;
        }
        for (index, line) in series.iter().enumerate() {
            draw_line_series(plot, line, index, &y_axis, 6)?;
        }
        CHART_MARGIN_LABELS.draw(&root, plot, hlines)?;
        if x_axis.is_empty {
            draw_no_data(plot)?;
        }
        root.present()?;
    }
    Ok(svg)
}

/// One panel of a [`panel_grid`]: its caption, its lines and its dashed
/// reference lines (e.g. a target's limit).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Panel {
    pub title: String,
    pub series: Vec<LineSeries>,
    pub reference: Vec<(String, f64)>,
    /// Keeps the y axis near a small value that the lines are read against.
    pub zoom: Option<Zoom>,
}

/// A panel's y axis kept near `around`, e.g. a limit of 0.05 on a rate:
/// up to [`ZOOM_FACTOR`] times it, further only as far as the intervals of
/// the points within that reach, never past `ceiling` (what the quantity
/// cannot exceed, e.g. 1 for a rate). Points beyond are drawn hollow on
/// the axis' edge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Zoom {
    pub around: f64,
    pub ceiling: f64,
}

/// Small multiples on one shared x and y axis, e.g. CV% against θ per
/// layout: one panel per `(caption, series)`, `columns` per row, one legend.
pub fn small_multiples(
    title: &str,
    x_label: &str,
    y_label: &str,
    panels: &[(String, Vec<LineSeries>)],
    columns: usize,
) -> anyhow::Result<String> {
    let panels: Vec<Panel> = panels
        .iter()
        .map(|(title, series)| Panel {
            title: title.clone(),
            series: series.clone(),
            ..Panel::default()
        })
        .collect();
    let values = panels.iter().flat_map(Panel::y_values);
    let shared = Axis::covering(values, Zero::IfNonNegative, 4);
    let axes = vec![shared; panels.len()];
    draw_panels(title, x_label, Some(y_label), &panels, &axes, columns)
}

/// Panels on one shared x axis, each with its own y axis (its unit in its
/// caption, zoomed where the panel asks) and reference lines, `columns` per
/// row, one legend: e.g. one panel per sizing target against the layout size.
pub fn panel_grid(
    title: &str,
    x_label: &str,
    panels: &[Panel],
    columns: usize,
) -> anyhow::Result<String> {
    let axes: Vec<Axis> = panels.iter().map(Panel::y_axis).collect();
    draw_panels(title, x_label, None, panels, &axes, columns)
}

impl Panel {
    /// Every value and error bound of its series and its reference values.
    fn y_values(&self) -> impl Iterator<Item = f64> + '_ {
        let references = self.reference.iter().map(|(_, y)| *y);
        self.series
            .iter()
            .flat_map(LineSeries::y_extent)
            .chain(references)
    }

    /// Its own y axis: over every value, or zoomed ([`Zoom`]).
    fn y_axis(&self) -> Axis {
        let Some(zoom) = self
            .zoom
            .filter(|z| z.around.is_finite() && z.around > 0.0 && z.ceiling > z.around)
        else {
            return Axis::covering(self.y_values(), Zero::IfNonNegative, 4);
        };
        let window = (ZOOM_FACTOR * zoom.around).min(zoom.ceiling);
        let mut values: Vec<f64> = self.reference.iter().map(|(_, y)| *y).collect();
        let mut beyond = false;
        for line in &self.series {
            for (index, (_, y)) in line.drawn_points() {
                if y <= window {
                    let (lo, hi) = line.error_bounds(index).unwrap_or((y, y));
                    values.extend([y, lo, hi]);
                } else {
                    beyond = true;
                }
            }
        }
        if beyond {
            values.push(window);
        }
        Axis::covering(values.into_iter(), Zero::IfNonNegative, 4).capped(zoom.ceiling)
    }

    /// Whether a marked point of it lies beyond `y_axis`.
    fn has_points_beyond(&self, y_axis: &Axis) -> bool {
        self.series.iter().filter(|s| s.is_marked()).any(|s| {
            s.drawn_points()
                .any(|(_, (_, y))| y < y_axis.lo || y > y_axis.hi)
        })
    }
}

/// With `shared_y_label`, every panel's axis in `y_axes` is the same one,
/// described once by it; without, each panel has its own.
fn draw_panels(
    title: &str,
    x_label: &str,
    shared_y_label: Option<&str>,
    panels: &[Panel],
    y_axes: &[Axis],
    columns: usize,
) -> anyhow::Result<String> {
    let all_series = || panels.iter().flat_map(|p| p.series.iter());
    let x_axis = Axis::covering(all_series().flat_map(LineSeries::x_values), Zero::Never, 5);
    let mut names: Vec<&str> = Vec::new();
    for s in all_series() {
        if !names.contains(&s.name.as_str()) {
            names.push(&s.name);
        }
    }
    let marked = all_series().all(LineSeries::is_marked);
    let mut legend: Vec<LegendEntry> = names
        .iter()
        .enumerate()
        .map(|(i, name)| LegendEntry::line(name, i, marked))
        .collect();
    if panels
        .iter()
        .zip(y_axes)
        .any(|(panel, axis)| panel.has_points_beyond(axis))
    {
        legend.push(LegendEntry::off_scale(OFF_SCALE_WORDS));
    }

    let columns = columns.clamp(1, panels.len().max(1));
    let rows = panels.len().div_ceil(columns).max(1);
    let y_desc_strip: u32 = if shared_y_label.is_some() { 30 } else { 0 };
    const X_DESC_STRIP: u32 = 32;
    let width = CHART_SIZE.0;
    let panel_width = (width - y_desc_strip) as f64 / columns as f64;
    let caption_line = (PANEL_TITLE_PX * 1.25).round() as u32;
    let captions: Vec<Vec<String>> = panels
        .iter()
        .map(|p| wrap(&p.title, PANEL_TITLE_PX, panel_width - 16.0))
        .collect();
    let caption_lines = captions.iter().map(Vec::len).max().unwrap_or(0) as u32;
    let panel_height = (panel_width * 0.62).clamp(190.0, 320.0) as u32
        + caption_lines.saturating_sub(1) * caption_line;
    let legend_rows = legend_row_count(&legend, width);
    let height = title_height(title, width)
        + legend_rows * LEGEND_ROW_HEIGHT
        + 8
        + rows as u32 * panel_height
        + X_DESC_STRIP;
    let right_margin = PANEL_MARGIN_LABELS.strip_width(
        panels
            .iter()
            .flat_map(|p| p.reference.iter().map(|(l, _)| l.as_str())),
        PANEL_RIGHT_MARGIN,
    );

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE)?;
        let body = draw_title(&root, title)?;
        let body = draw_legend(&body, &legend)?;

        let (y_desc_area, body) = body.split_horizontally(y_desc_strip);
        let (grid, x_desc_area) =
            body.split_vertically(body.dim_in_pixel().1.saturating_sub(X_DESC_STRIP));
        if let Some(y_label) = shared_y_label {
            let (_, desc_height) = y_desc_area.dim_in_pixel();
            y_desc_area.draw(&Text::new(
                y_label.to_string(),
                (12, desc_height as i32 / 2),
                text_style(AXIS_DESC_PX)
                    .transform(FontTransform::Rotate270)
                    .pos(Pos::new(HPos::Center, VPos::Center)),
            ))?;
        }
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
        for (((panel, y_axis), caption), cell) in
            panels.iter().zip(y_axes).zip(&captions).zip(cells.iter())
        {
            let caption_style =
                text_style(PANEL_TITLE_PX).pos(Pos::new(HPos::Center, VPos::Center));
            let centre = cell.dim_in_pixel().0 as i32 / 2;
            for (k, line) in caption.iter().enumerate() {
                let y = 6 + (k as u32 * caption_line + caption_line / 2) as i32;
                cell.draw(&Text::new(line.clone(), (centre, y), caption_style.clone()))?;
            }
            let mut chart = ChartBuilder::on(cell)
                .margin(6)
                .margin_top(10 + caption_lines * caption_line)
                .margin_right(right_margin)
                .x_label_area_size(24)
                .y_label_area_size(50)
                .build_cartesian_2d(x_axis.clone(), y_axis.clone())?;
            draw_mesh(&mut chart, &x_axis, y_axis, "", "", PANEL_TICK_PX, 0.0)?;
            let plot = chart.plotting_area();
            for (_, y) in &panel.reference {
                draw_reference_line(plot, &x_axis, *y)?;
            }
            for line in &panel.series {
                let style_index = names.iter().position(|n| *n == line.name).unwrap_or(0);
                draw_line_series(plot, line, style_index, y_axis, 4)?;
            }
            PANEL_MARGIN_LABELS.draw(&root, plot, &panel.reference)?;
        }
        root.present()?;
    }
    Ok(svg)
}

/// The legend's words for the hollow markers of points beyond an axis.
const OFF_SCALE_WORDS: &str = "beyond the axis (drawn on its edge)";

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
    /// Whether its points get markers.
    fn is_marked(&self) -> bool {
        self.points.len() <= MARKED_POINTS_MAX
    }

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
