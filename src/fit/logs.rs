//! Reading a plant's logs (docs/fit.md): the fill-level log
//! (`timestamp,container,volume`) and the press log
//! (`timestamp,container,volume|bales,duration_s`). Every problem is
//! reported with the file, the line and what is wrong, and a log is read
//! whole or not at all.

use std::collections::HashMap;
use std::path::Path;

use time::format_description::well_known::Rfc3339;
use time::{OffsetDateTime, PrimitiveDateTime};

/// A problem in a log, at a line (1-based, the header is line 1) or in
/// the file as a whole.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}{}: {problem}", line.map_or(String::new(), |l| format!(":{l}")))]
pub struct LogError {
    pub file: String,
    pub line: Option<u64>,
    pub problem: String,
}

/// One row of a fill-level log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FillRow {
    pub line: u64,
    /// Seconds (since the epoch for dated timestamps).
    pub time_s: f64,
    /// Index of the container in the plant facts.
    pub container: usize,
    pub volume: f64,
}

/// One emptying in a press log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PressRow {
    pub line: u64,
    pub time_s: f64,
    pub container: usize,
    /// Bales pressed: the logged bales, or the logged volume over the
    /// container's bale size.
    pub bales: f64,
    /// The volume emptied, when the log gives volumes: the container's
    /// volume just before, a reading of its fill walk.
    pub volume: Option<f64>,
    pub duration_s: f64,
}

/// How a log writes its timestamps: every row one way, since a number of
/// seconds counts from the log's own origin and a date from 1970.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeForm {
    Seconds,
    Dated,
}

impl TimeForm {
    pub fn text(self) -> &'static str {
        match self {
            TimeForm::Seconds => "numbers of seconds",
            TimeForm::Dated => "dates",
        }
    }
}

/// A fill-level log as read: its rows in file order.
#[derive(Debug, Clone, PartialEq)]
pub struct FillLog {
    pub file: String,
    pub rows: Vec<FillRow>,
    pub form: TimeForm,
}

/// A press log as read: its emptyings in file order.
#[derive(Debug, Clone, PartialEq)]
pub struct PressLog {
    pub file: String,
    pub rows: Vec<PressRow>,
    pub form: TimeForm,
    /// Whether it gives bales (else volumes).
    pub in_bales: bool,
}

/// The column headers of a fill-level log, in any order.
pub const FILL_COLUMNS: [&str; 3] = ["timestamp", "container", "volume"];

/// Reads a fill-level log of the containers `names`.
pub fn read_fill_log(path: &Path, names: &[String]) -> Result<FillLog, LogError> {
    let table = Table::read(path, &[&FILL_COLUMNS])?;
    let mut rows = Vec::with_capacity(table.rows.len());
    let mut order = Order::default();
    for (line, cells) in &table.rows {
        let at = |problem: String| table.error(Some(*line), problem);
        let (time_s, container) = order.time_and_container(&table, *line, cells, names)?;
        let volume = table.number(*line, "volume", &cells[2])?;
        if volume < 0.0 {
            return Err(at(format!("volume {volume} is negative")));
        }
        rows.push(FillRow {
            line: *line,
            time_s,
            container,
            volume,
        });
    }
    Ok(FillLog {
        file: table.file,
        rows,
        form: order.form(),
    })
}

/// Reads a press log of the containers `names` with their `bale_sizes`.
pub fn read_press_log(
    path: &Path,
    names: &[String],
    bale_sizes: &[f64],
) -> Result<PressLog, LogError> {
    let table = Table::read(
        path,
        &[
            &["timestamp", "container", "volume", "duration_s"],
            &["timestamp", "container", "bales", "duration_s"],
        ],
    )?;
    let in_bales = table.columns[2] == "bales";
    let mut rows = Vec::with_capacity(table.rows.len());
    let mut order = Order::default();
    for (line, cells) in &table.rows {
        let at = |problem: String| table.error(Some(*line), problem);
        let (time_s, container) = order.time_and_container(&table, *line, cells, names)?;
        let amount = table.number(*line, &table.columns[2], &cells[2])?;
        if amount <= 0.0 {
            return Err(at(format!(
                "{} {amount} is not positive: an emptying presses something",
                table.columns[2]
            )));
        }
        let duration_s = table.number(*line, "duration_s", &cells[3])?;
        if duration_s <= 0.0 {
            return Err(at(format!("duration_s {duration_s} is not positive")));
        }
        let bales = if in_bales {
            amount
        } else {
            amount / bale_sizes[container]
        };
        rows.push(PressRow {
            line: *line,
            time_s,
            container,
            bales,
            volume: (!in_bales).then_some(amount),
            duration_s,
        });
    }
    Ok(PressLog {
        file: table.file,
        rows,
        form: order.form(),
        in_bales,
    })
}

/// A CSV file's rows with its cells in the order of the accepted header
/// it has.
struct Table {
    file: String,
    /// The accepted header found, in the order cells are given.
    columns: Vec<String>,
    rows: Vec<(u64, Vec<String>)>,
}

impl Table {
    /// Reads `path`, whose header must be one of `accepted` (any column
    /// order); the rows' cells come in the accepted header's order.
    fn read(path: &Path, accepted: &[&[&str]]) -> Result<Self, LogError> {
        let file = path.display().to_string();
        let fail = |line: Option<u64>, problem: String| LogError {
            file: file.clone(),
            line,
            problem,
        };
        let bytes = crate::io::read_bounded(path, crate::limits::MAX_LOG_BYTES)
            .map_err(|e| fail(None, format!("{e:#}")))?;
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(&bytes[..]);
        let header: Vec<String> = reader
            .headers()
            .map_err(|e| fail(Some(1), format!("{e}")))?
            .iter()
            .map(str::to_string)
            .collect();
        let wanted = || {
            accepted
                .iter()
                .map(|columns| format!("`{}`", columns.join(",")))
                .collect::<Vec<_>>()
                .join(" or ")
        };
        if header.iter().all(String::is_empty) {
            return Err(fail(
                None,
                format!(
                    "the file is empty: it needs the header {} and rows",
                    wanted()
                ),
            ));
        }
        let found = accepted.iter().find_map(|columns| {
            let mut header_sorted = header.clone();
            header_sorted.sort();
            let mut wanted_sorted: Vec<String> = columns.iter().map(|c| c.to_string()).collect();
            wanted_sorted.sort();
            (header_sorted == wanted_sorted).then_some(*columns)
        });
        let Some(columns) = found else {
            return Err(fail(
                Some(1),
                format!(
                    "the columns are `{}`; a log has the columns {} (in any order)",
                    header.join(","),
                    wanted()
                ),
            ));
        };
        let position: Vec<usize> = columns
            .iter()
            .map(|c| header.iter().position(|h| h == c).expect("matched above"))
            .collect();
        let mut rows = Vec::new();
        for record in reader.records() {
            let record = record.map_err(|e| {
                let line = e.position().map(|p| p.line());
                fail(line, csv_problem(&e))
            })?;
            let line = record.position().map_or(0, |p| p.line());
            rows.push((
                line,
                position.iter().map(|&i| record[i].to_string()).collect(),
            ));
        }
        if rows.is_empty() {
            return Err(fail(None, "the file has a header but no rows".to_string()));
        }
        Ok(Self {
            file,
            columns: columns.iter().map(|c| c.to_string()).collect(),
            rows,
        })
    }

    fn error(&self, line: Option<u64>, problem: String) -> LogError {
        LogError {
            file: self.file.clone(),
            line,
            problem,
        }
    }

    fn container(&self, line: u64, cell: &str, names: &[String]) -> Result<usize, LogError> {
        names.iter().position(|n| n == cell).ok_or_else(|| {
            self.error(
                Some(line),
                format!(
                    "unknown container `{cell}`: the plant facts name {}",
                    names.join(", ")
                ),
            )
        })
    }

    fn number(&self, line: u64, column: &str, cell: &str) -> Result<f64, LogError> {
        match cell.parse::<f64>() {
            Ok(value) if value.is_finite() => Ok(value),
            _ => Err(self.error(
                Some(line),
                format!("{column} `{cell}` is not a finite number"),
            )),
        }
    }
}

/// The csv crate's error in a log's terms (its line is reported apart).
fn csv_problem(error: &csv::Error) -> String {
    match error.kind() {
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => format!("{len} fields where the header has {expected_len}"),
        csv::ErrorKind::Utf8 { .. } => "not UTF-8 text".to_string(),
        _ => error.to_string(),
    }
}

/// The rules of a log's timestamps: one form for every row, sorted by
/// time, each container at most once per timestamp.
#[derive(Default)]
struct Order {
    /// The form of the first row, and its line.
    form: Option<(TimeForm, u64)>,
    previous: Option<(u64, f64)>,
    /// Per container, its last row's line and time.
    last: HashMap<usize, (u64, f64)>,
}

impl Order {
    /// The seconds and the container index of a row, from its first two
    /// cells (every log starts with `timestamp,container`), checked
    /// against the rows before it.
    fn time_and_container(
        &mut self,
        table: &Table,
        line: u64,
        cells: &[String],
        names: &[String],
    ) -> Result<(f64, usize), LogError> {
        let at = |problem: String| table.error(Some(line), problem);
        let (time_s, form) = parse_timestamp(&cells[0]).map_err(at)?;
        let container = table.container(line, &cells[1], names)?;
        match self.form {
            Some((first, first_line)) if first != form => {
                return Err(at(format!(
                    "timestamp `{}` is one of {} where line {first_line} gives {}: a log gives every timestamp one way (a number counts seconds from the log's own origin, a date from 1970)",
                    cells[0],
                    form.text(),
                    first.text()
                )))
            }
            Some(_) => {}
            None => self.form = Some((form, line)),
        }
        if let Some((previous_line, previous)) = self.previous {
            if time_s < previous {
                return Err(at(format!(
                    "its timestamp is earlier than line {previous_line}'s: a log must be sorted by time"
                )));
            }
        }
        if let Some(&(other, t)) = self.last.get(&container) {
            if t == time_s {
                return Err(at(format!(
                    "container {} has a second row at the timestamp of line {other}",
                    names[container]
                )));
            }
        }
        self.previous = Some((line, time_s));
        self.last.insert(container, (line, time_s));
        Ok((time_s, container))
    }

    /// The log's form (a log has at least one row).
    fn form(&self) -> TimeForm {
        self.form.map_or(TimeForm::Seconds, |(form, _)| form)
    }
}

/// Seconds and the form they were given in: a number of seconds within
/// [`crate::limits::MAX_TIMESTAMP_S`] of its origin, an RFC 3339 time
/// (`2026-03-02T06:00:00Z`, `…+01:00`) or `YYYY-MM-DD HH:MM:SS[.f]` read as
/// UTC.
pub fn parse_timestamp(text: &str) -> Result<(f64, TimeForm), String> {
    if let Ok(seconds) = text.parse::<f64>() {
        let bound = crate::limits::MAX_TIMESTAMP_S;
        if seconds.abs() <= bound {
            return Ok((seconds, TimeForm::Seconds));
        }
        if !seconds.is_finite() {
            return Err(format!(
                "timestamp `{text}` is not a finite number of seconds"
            ));
        }
        return Err(format!(
            "timestamp `{text}` is beyond ±{bound:e} seconds (about 3,000 years) from its origin: a log counts seconds (if it counts milliseconds, divide them by 1000)"
        ));
    }
    let dated = OffsetDateTime::parse(text, &Rfc3339).ok().or_else(|| {
        [
            "[year]-[month]-[day] [hour]:[minute]:[second]",
            "[year]-[month]-[day] [hour]:[minute]:[second].[subsecond]",
        ]
        .into_iter()
        .find_map(|description| {
            let format = time::format_description::parse_borrowed::<2>(description)
                .expect("a valid format description");
            PrimitiveDateTime::parse(text, &format).ok()
        })
        .map(PrimitiveDateTime::assume_utc)
    });
    dated
        .map(|t| {
            let seconds = t.unix_timestamp() as f64 + f64::from(t.nanosecond()) / 1e9;
            (seconds, TimeForm::Dated)
        })
        .ok_or_else(|| {
            format!("timestamp `{text}` is neither seconds, nor RFC 3339 (2026-03-02T06:00:00Z), nor YYYY-MM-DD HH:MM:SS")
        })
}

/// Seconds since 1970 as an RFC 3339 time in UTC, to the millisecond
/// when they have a fraction (`None` beyond the years 0 to 9999).
pub fn rfc3339(seconds: f64) -> Option<String> {
    let whole = seconds.floor();
    let t = OffsetDateTime::from_unix_timestamp(whole as i64).ok()?;
    let millis = ((seconds - whole) * 1000.0).round() as u32;
    let fraction = if millis == 0 {
        String::new()
    } else {
        format!(".{millis:03}")
    };
    Some(format!(
        "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}{fraction}Z",
        t.year(),
        t.month() as u8,
        t.day(),
        t.hour(),
        t.minute(),
        t.second()
    ))
}

#[cfg(test)]
mod tests {
    use super::{parse_timestamp, rfc3339, TimeForm};

    #[test]
    fn timestamps_are_seconds_or_dates() {
        let seconds = |t| Ok((t, TimeForm::Seconds));
        let dated = |t| Ok((t, TimeForm::Dated));
        assert_eq!(parse_timestamp("90.5"), seconds(90.5));
        assert_eq!(parse_timestamp("-1e11"), seconds(-1e11));
        assert_eq!(parse_timestamp("1970-01-01T00:01:00Z"), dated(60.0));
        assert_eq!(parse_timestamp("1970-01-01T01:01:00+01:00"), dated(60.0));
        assert_eq!(parse_timestamp("1970-01-01 00:02:00"), dated(120.0));
        assert_eq!(parse_timestamp("1970-01-01 00:02:00.25"), dated(120.25));
        assert!(parse_timestamp("yesterday")
            .unwrap_err()
            .contains("yesterday"));
        for seconds in [0.0, 1_772_431_200.0, 1_772_431_260.25, -86_400.5] {
            let text = rfc3339(seconds).unwrap();
            assert_eq!(parse_timestamp(&text), dated(seconds), "{text}");
        }
        assert_eq!(rfc3339(60.0).as_deref(), Some("1970-01-01T00:01:00Z"));
        for infinite in ["inf", "NaN"] {
            assert!(parse_timestamp(infinite)
                .unwrap_err()
                .contains("is not a finite number of seconds"));
        }
        for beyond in ["1e300", "-1e308", "1772431200000"] {
            let error = parse_timestamp(beyond).unwrap_err();
            assert!(
                error.contains(&format!("`{beyond}` is beyond ±1e11 seconds"))
                    && error.contains("divide them by 1000"),
                "{error}"
            );
        }
    }
}
