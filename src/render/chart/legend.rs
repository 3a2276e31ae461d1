//! The legend strip above a chart's plot area.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::draw::{
    draw_marker, draw_series_path, estimated_width_px, series_color, series_marker, text_style,
    Marker,
};
use super::{CONTEXT_COLOR, LEGEND_PX, LEGEND_ROW_HEIGHT, TEXT_COLOR};

#[derive(Debug, Clone, Copy, PartialEq)]
enum Swatch {
    Bar,
    Line(Option<Marker>),
    /// The thin grey lines of background series.
    Context,
    /// The hollow marker of a point beyond the axis.
    OffScale,
}

pub(super) struct LegendEntry<'n> {
    name: &'n str,
    /// The series' index: its colour, marker and dash.
    index: usize,
    swatch: Swatch,
}

impl<'n> LegendEntry<'n> {
    pub(super) fn bar(name: &'n str, index: usize) -> Self {
        LegendEntry {
            name,
            index,
            swatch: Swatch::Bar,
        }
    }

    /// A line's entry, with its marker when its points are marked.
    pub(super) fn line(name: &'n str, index: usize, marked: bool) -> Self {
        let swatch = Swatch::Line(marked.then(|| series_marker(index)));
        LegendEntry {
            name,
            index,
            swatch,
        }
    }

    pub(super) fn context(name: &'n str) -> Self {
        LegendEntry {
            name,
            index: 0,
            swatch: Swatch::Context,
        }
    }

    pub(super) fn off_scale(name: &'n str) -> Self {
        LegendEntry {
            name,
            index: 0,
            swatch: Swatch::OffScale,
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

pub(super) fn legend_row_count(entries: &[LegendEntry], width: u32) -> u32 {
    if entries.len() < 2 {
        return 0;
    }
    legend_rows(entries, |e| e.name, width).len() as u32
}

/// Draws a centred legend strip when there are two or more entries and
/// returns the area below it; a single series needs no legend.
pub(super) fn draw_legend<'a>(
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
                        series_color(entry.index).filled(),
                    ))?;
                }
                Swatch::Line(marker) => {
                    draw_series_path(area, vec![(left, y), (left + 24, y)], entry.index)?;
                    if let Some(marker) = marker {
                        let color = series_color(entry.index);
                        draw_marker(area, (left + 12, y), marker, color, false)?;
                    }
                }
                Swatch::Context => {
                    area.draw(&PathElement::new(
                        vec![(left, y), (left + 24, y)],
                        CONTEXT_COLOR.stroke_width(1),
                    ))?;
                }
                Swatch::OffScale => {
                    draw_marker(area, (left + 12, y), Marker::Circle, TEXT_COLOR, true)?;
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
