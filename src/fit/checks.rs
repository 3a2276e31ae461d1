//! What a plant engineer checks by eye before trusting two logs
//! (docs/fit.md, "What is checked"): volumes within the containers'
//! capacities and reaching their peaks, a press busy a plausible share of
//! the time, sensors whose readings change, the press log's emptyings at
//! the fill log's falls (one clock, one period), and the volumes it gives
//! agreeing with those falls. A refusal names the file, the line where one
//! line shows it, and the likely cause; what the fit can live with is a
//! warning.

use super::estimate::{IncrementRules, Jump};
use super::logs::{rfc3339, FillLog, LogError, PressLog, PressRow, TimeForm};
use super::PlantFacts;

/// A volume may exceed its container's capacity by this share (a sensor's
/// error, a heap above the rim) before it is read as another unit.
pub const CAPACITY_TOLERANCE: f64 = 0.1;
/// A container whose readings all stay below this share of its lower peak
/// is logged in a smaller unit than the facts give.
pub const MIN_PEAK_SHARE: f64 = 0.1;
/// The least share of the press log's period the press runs fill: a press
/// that serves containers is busy far more (the example plant's, a third
/// of the time), so less means timestamps counting milliseconds.
pub const MIN_PRESS_SHARE: f64 = 0.001;
/// One reading above empty, unchanged over this many seconds and
/// [`STUCK_READINGS`] readings, is a stuck sensor: a walk with noise never
/// repeats a reading for an hour.
pub const STUCK_SECONDS: f64 = 3600.0;
pub const STUCK_READINGS: usize = 3;
/// Below this share of the press log's emptyings at a fall of the fill
/// log, the two logs are not on one clock or not of one period.
pub const MIN_LINED_UP: f64 = 0.9;
/// A container's emptyings at no fall, one after another, that show the
/// logs parting ways: a glitch misses one, not three.
pub const APART_IN_A_ROW: usize = 3;
/// A shift of the press log that lines up this share of its emptyings is
/// named as the likely cause.
const SHIFT_LINES_UP: f64 = 0.9;
/// The volume the press log gives for a fall of the fill log over that
/// fall: any one below the first bound, or a median above the second,
/// means one log is in another unit. A fall is at most the volume emptied
/// plus noise, but readings far apart make it smaller.
pub const AMOUNT_RATIO: [f64; 2] = [0.5, 2.0];
/// An increment farther from the fit than this many noise standard
/// deviations is no noise (the normal model gives one in 10¹⁵).
pub const MAX_JUMP_SDS: f64 = 8.0;
/// Lines a warning lists before it says how many more there are.
const LISTED: usize = 5;

/// The logs and facts being checked, with the names their messages use.
pub struct Logs<'a> {
    pub fill: &'a FillLog,
    pub press: &'a PressLog,
    pub facts: &'a PlantFacts,
    pub facts_file: &'a str,
    pub rules: &'a IncrementRules,
}

/// What the checks let through.
#[derive(Debug, Clone, PartialEq)]
pub struct Checked {
    /// Per press row, whether it lies at a fall of its container's fill
    /// log: only those give the fill walk a reading.
    pub lined_up: Vec<bool>,
    pub warnings: Vec<String>,
}

/// A fall of a container's readings by more than the drop threshold,
/// between the readings at `t0` and `t1`.
#[derive(Debug, Clone, Copy)]
struct Fall {
    t0: f64,
    t1: f64,
    v0: f64,
    v1: f64,
    line0: u64,
    line1: u64,
}

/// The index of the fall of `falls` (sorted, disjoint) whose interval
/// `[t0, t1)` holds `t`.
fn fall_at(falls: &[Fall], t: f64) -> Option<usize> {
    let after = falls.partition_point(|f| f.t0 <= t);
    (after > 0 && t < falls[after - 1].t1).then(|| after - 1)
}

impl Logs<'_> {
    /// Every check, in the order that names the likeliest cause first.
    pub fn check(&self) -> Result<Checked, LogError> {
        let covered = self.covered();
        self.volumes_within_capacity()?;
        self.volumes_reach_peaks(&covered)?;
        self.press_share()?;
        self.press_runs_fit_presses()?;
        self.sensors_change()?;
        let falls = self.falls();
        let lined_up = self.line_up(&falls, &covered)?;
        self.amounts_agree(&falls, &lined_up)?;
        let warnings = self.unmatched(&falls, &lined_up, &covered);
        Ok(Checked { lined_up, warnings })
    }

    /// Per container, whether the fill log has more readings of it than
    /// the fit needs increments: the checks that compare a container's
    /// readings leave the others to the fit's error, which names them.
    fn covered(&self) -> Vec<bool> {
        let mut readings = vec![0usize; self.facts.containers.len()];
        for row in &self.fill.rows {
            readings[row.container] += 1;
        }
        readings
            .into_iter()
            .map(|n| n > self.rules.min_increments)
            .collect()
    }

    fn unit(&self) -> &str {
        &self.facts.volume_unit
    }

    fn fill_error(&self, line: Option<u64>, problem: String) -> LogError {
        LogError {
            file: self.fill.file.clone(),
            line,
            problem,
        }
    }

    fn press_error(&self, line: Option<u64>, problem: String) -> LogError {
        LogError {
            file: self.press.file.clone(),
            line,
            problem,
        }
    }

    /// The volume an emptying gives: logged, or its bales' volume.
    fn emptied(&self, row: &PressRow) -> f64 {
        row.volume
            .unwrap_or(row.bales * self.facts.containers[row.container].bale_size)
    }

    fn volumes_within_capacity(&self) -> Result<(), LogError> {
        let unit = self.unit();
        let above = |container: usize, volume: f64| {
            let capacity = self.facts.capacity_of(container);
            (volume > capacity * (1.0 + CAPACITY_TOLERANCE)).then(|| {
                format!(
                    "{}'s capacity of {capacity} {unit} ({}) by more than {:.0}%",
                    self.facts.containers[container].name,
                    self.facts_file,
                    100.0 * CAPACITY_TOLERANCE
                )
            })
        };
        for row in &self.fill.rows {
            if let Some(capacity) = above(row.container, row.volume) {
                return Err(self.fill_error(Some(row.line), format!(
                    "volume {} is above {capacity}: the row is likely in another unit (×1000: litres where the facts give m³?); every volume of a log is in the facts' volume_unit ({unit})",
                    row.volume
                )));
            }
        }
        for row in &self.press.rows {
            let Some(capacity) = above(row.container, self.emptied(row)) else {
                continue;
            };
            let problem = match row.volume {
                Some(volume) => format!(
                    "volume {volume} emptied is above {capacity}: the row is likely in another unit (×1000: litres where the facts give m³?); every volume of a log is in the facts' volume_unit ({unit})"
                ),
                None => format!(
                    "{} bales of {} {unit} are {} {unit}, above {capacity}: the column likely holds volumes (then name it `volume`), or the facts' bale_size is not one bale's volume",
                    row.bales,
                    self.facts.containers[row.container].bale_size,
                    self.emptied(row)
                ),
            };
            return Err(self.press_error(Some(row.line), problem));
        }
        Ok(())
    }

    fn volumes_reach_peaks(&self, covered: &[bool]) -> Result<(), LogError> {
        for (i, container) in self.facts.containers.iter().enumerate() {
            let highest = self
                .fill
                .rows
                .iter()
                .filter(|r| r.container == i)
                .max_by(|a, b| a.volume.total_cmp(&b.volume));
            let Some(highest) = highest.filter(|_| covered[i]) else {
                continue;
            };
            let lower_peak = container.peaks[1];
            if highest.volume < MIN_PEAK_SHARE * lower_peak {
                return Err(self.fill_error(None, format!(
                    "{} never reads more than {} (line {}), under {:.0}% of its lower peak of {lower_peak} {} ({}): the log is likely in a smaller unit than the facts' volume_unit (m³ where the facts give litres?)",
                    container.name,
                    highest.volume,
                    highest.line,
                    100.0 * MIN_PEAK_SHARE,
                    self.unit(),
                    self.facts_file
                )));
            }
        }
        Ok(())
    }

    /// The press runs against the period the press log's timestamps span:
    /// timestamps in milliseconds while `duration_s` counts seconds show
    /// here even when both logs share them.
    fn press_share(&self) -> Result<(), LogError> {
        let rows = &self.press.rows;
        let (Some(first), Some(last)) = (rows.first(), rows.last()) else {
            return Ok(());
        };
        let span = last.time_s + last.duration_s - first.time_s;
        let busy: f64 = rows.iter().map(|r| r.duration_s).sum();
        let share = busy / span;
        if share >= MIN_PRESS_SHARE {
            return Ok(());
        }
        Err(self.press_error(
            None,
            format!(
                "its {} press runs add up to {busy:.0} s, {:.3}% of the {span:.0} s its timestamps span (lines {} to {}): a press serving containers is busy far more than {}% of the time, so the timestamps likely count milliseconds (divide them by 1000) while duration_s counts seconds",
                rows.len(),
                100.0 * share,
                first.line,
                last.line,
                100.0 * MIN_PRESS_SHARE
            ),
        ))
    }

    /// No more press runs at once than the plant can have presses: one per
    /// container at most (docs/model.md, "Several presses"). Timestamps in
    /// minutes or hours while `duration_s` counts seconds show here.
    fn press_runs_fit_presses(&self) -> Result<(), LogError> {
        let presses = self.facts.containers.len().min(crate::limits::MAX_PRESSES);
        // A run ends before one that starts at the same moment.
        let mut events: Vec<(f64, i32, u64)> = self
            .press
            .rows
            .iter()
            .flat_map(|r| [(r.time_s, 1, r.line), (r.time_s + r.duration_s, -1, r.line)])
            .collect();
        events.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut under_way = 0usize;
        for (_, change, line) in events {
            if change < 0 {
                under_way -= 1;
                continue;
            }
            under_way += 1;
            if under_way > presses {
                return Err(self.press_error(Some(line), format!(
                    "{under_way} press runs are under way at this emptying (each lasts its duration_s from its timestamp), more than the {presses} presses a plant of {} containers can have (at most one per container): the timestamps likely count minutes or hours, or duration_s milliseconds",
                    self.facts.containers.len()
                )));
            }
        }
        Ok(())
    }

    /// No container repeats one reading above empty for
    /// [`STUCK_SECONDS`]; a repeated empty is the walk clipped at zero.
    fn sensors_change(&self) -> Result<(), LogError> {
        for (i, container) in self.facts.containers.iter().enumerate() {
            let readings: Vec<_> = self.fill.rows.iter().filter(|r| r.container == i).collect();
            for run in readings.chunk_by(|a, b| a.volume == b.volume) {
                let (first, last) = (run[0], run[run.len() - 1]);
                let span = last.time_s - first.time_s;
                if first.volume > 0.0 && run.len() >= STUCK_READINGS && span >= STUCK_SECONDS {
                    return Err(self.fill_error(Some(first.line), format!(
                        "{} reads {} {} at each of its {} readings from here to line {} ({:.1} h): a stuck sensor (or a plant standing still, which the model has no place for); remove those lines: the fit reads the gap as one increment",
                        container.name,
                        first.volume,
                        self.unit(),
                        run.len(),
                        last.line,
                        span / 3600.0
                    )));
                }
            }
        }
        Ok(())
    }

    /// Per container, the falls of its readings by more than the drop
    /// threshold, in time order.
    fn falls(&self) -> Vec<Vec<Fall>> {
        let mut falls = vec![Vec::new(); self.facts.containers.len()];
        for (i, container_falls) in falls.iter_mut().enumerate() {
            let readings: Vec<_> = self.fill.rows.iter().filter(|r| r.container == i).collect();
            for pair in readings.windows(2) {
                let (a, b) = (pair[0], pair[1]);
                if b.volume - a.volume < -self.rules.drop_threshold {
                    container_falls.push(Fall {
                        t0: a.time_s,
                        t1: b.time_s,
                        v0: a.volume,
                        v1: b.volume,
                        line0: a.line,
                        line1: b.line,
                    });
                }
            }
        }
        falls
    }

    /// Whether each emptying lies at a fall of its container, shifted by
    /// `shift(row)` seconds.
    fn lined_up_by(&self, falls: &[Vec<Fall>], shift: impl Fn(&PressRow) -> f64) -> Vec<bool> {
        self.press
            .rows
            .iter()
            .map(|r| fall_at(&falls[r.container], r.time_s + shift(r)).is_some())
            .collect()
    }

    /// Whether each emptying lies at a fall; refused unless most of the
    /// emptyings of the containers the fill log covers do.
    fn line_up(&self, falls: &[Vec<Fall>], covered: &[bool]) -> Result<Vec<bool>, LogError> {
        let lined_up = self.lined_up_by(falls, |_| 0.0);
        let (apart, checked) = self.apart(&lined_up, covered);
        if (apart.len() as f64) <= (1.0 - MIN_LINED_UP) * checked as f64 {
            self.none_apart_in_a_row(&lined_up, covered)?;
            return Ok(lined_up);
        }
        Err(self.press_error(
            None,
            format!(
                "{} of its {} emptyings (the first at line {}) lie at no fall of {} by more than --drop-threshold {}, so the logs are not on one clock, or not of one period: {}. {}",
                apart.len(),
                checked,
                apart[0].line,
                self.fill.file,
                self.rules.drop_threshold,
                self.clock_cause(falls),
                self.periods()
            ),
        ))
    }

    /// The emptyings at no fall of the containers the fill log covers, and
    /// how many emptyings those containers have.
    fn apart(&self, lined_up: &[bool], covered: &[bool]) -> (Vec<&PressRow>, usize) {
        let of_covered = || {
            self.press
                .rows
                .iter()
                .zip(lined_up)
                .filter(|(r, _)| covered[r.container])
        };
        let apart = of_covered()
            .filter_map(|(r, &lined)| (!lined).then_some(r))
            .collect();
        (apart, of_covered().count())
    }

    /// No container has [`APART_IN_A_ROW`] emptyings at no fall one after
    /// another, where the logs agree elsewhere: a log changes its unit or
    /// its clock there.
    fn none_apart_in_a_row(&self, lined_up: &[bool], covered: &[bool]) -> Result<(), LogError> {
        for (i, container) in self.facts.containers.iter().enumerate() {
            if !covered[i] {
                continue;
            }
            let rows: Vec<(&PressRow, bool)> = self
                .press
                .rows
                .iter()
                .zip(lined_up.iter().copied())
                .filter(|(r, _)| r.container == i)
                .collect();
            for run in rows.chunk_by(|a, b| a.1 == b.1) {
                if !run[0].1 && run.len() >= APART_IN_A_ROW {
                    return Err(self.press_error(Some(run[0].0.line), format!(
                        "this and the next {} emptyings of {} (to line {}) lie at no fall of {} by more than --drop-threshold {}, where the logs agree before: from here one log likely changes its unit or its clock, or the fill log lacks readings",
                        run.len() - 1,
                        container.name,
                        run[run.len() - 1].0.line,
                        self.fill.file,
                        self.rules.drop_threshold
                    )));
                }
            }
        }
        Ok(())
    }

    /// The likeliest reason the emptyings miss the falls.
    fn clock_cause(&self, falls: &[Vec<Fall>]) -> String {
        let fill_span = span(self.fill.rows.iter().map(|r| r.time_s));
        let press_span = span(self.press.rows.iter().map(|r| r.time_s));
        let ratio = (fill_span.1 - fill_span.0) / (press_span.1 - press_span.0);
        let longer = ratio.max(ratio.recip());
        let unit = [
            (1000.0, "milliseconds"),
            (60.0, "minutes"),
            (3600.0, "hours"),
        ]
        .into_iter()
        .find(|(factor, _)| (0.7..1.3).contains(&(longer / factor)));
        if let Some((_, unit)) = unit {
            return format!(
                "one log's timestamps span {longer:.0}× as long as the other's: one log likely counts {unit} and the other seconds"
            );
        }
        if let Some(shift) = self.best_shift(falls) {
            return shift;
        }
        let (fill_form, press_form) = (self.fill.form, self.press.form);
        if fill_form != press_form {
            return format!(
                "{} gives {} and {} {}: a number counts seconds from its log's own origin, a date from 1970, so give both logs one way",
                self.fill.file,
                fill_form.text(),
                self.press.file,
                press_form.text()
            );
        }
        if fill_span.1 < press_span.0 || press_span.1 < fill_span.0 {
            return "the logs cover different periods: give logs of one period".to_string();
        }
        format!(
            "check that both logs come from one plant and one clock, and that the plant empties more than --drop-threshold {} at a time",
            self.rules.drop_threshold
        )
    }

    /// A shift of the press log that lines up most of its emptyings: the
    /// end of each press run logged instead of the emptying, or whole
    /// quarter hours (local time against UTC, up to 14 h either way).
    fn best_shift(&self, falls: &[Vec<Fall>]) -> Option<String> {
        let share = |lined: Vec<bool>| {
            lined.iter().filter(|&&x| x).count() as f64 / lined.len().max(1) as f64
        };
        let end_share = share(self.lined_up_by(falls, |r| -r.duration_s));
        let (quarters, quarter_share) = (-56..=56)
            .filter(|&k| k != 0)
            .map(|k| (k, share(self.lined_up_by(falls, |_| k as f64 * 900.0))))
            .max_by(|a, b| a.1.total_cmp(&b.1))?;
        if end_share >= SHIFT_LINES_UP && end_share >= quarter_share {
            return Some(format!(
                "{:.0}% of them line up once each is moved back by its duration_s: the press log likely gives the end of each press run, and the fit reads its timestamp as the moment of emptying",
                100.0 * end_share
            ));
        }
        (quarter_share >= SHIFT_LINES_UP).then(|| {
            let hours = quarters as f64 * 0.25;
            format!(
                "{:.0}% of them line up once the press log is moved {} by {} h: one log is likely in local time and the other in UTC (give both in UTC, or with their offset, `2026-03-02T07:00:00+01:00`)",
                100.0 * quarter_share,
                if hours < 0.0 { "back" } else { "on" },
                hours.abs()
            )
        })
    }

    /// The periods both logs span, for a message about their clocks.
    fn periods(&self) -> String {
        let period = |file: &str, form: TimeForm, times: Vec<(f64, u64)>| {
            let (first, last) = (times[0], times[times.len() - 1]);
            format!(
                "{file} spans {} (line {}) to {} (line {})",
                moment(first.0, form),
                first.1,
                moment(last.0, form),
                last.1
            )
        };
        format!(
            "{}; {}",
            period(
                &self.fill.file,
                self.fill.form,
                self.fill.rows.iter().map(|r| (r.time_s, r.line)).collect()
            ),
            period(
                &self.press.file,
                self.press.form,
                self.press.rows.iter().map(|r| (r.time_s, r.line)).collect()
            )
        )
    }

    /// The volumes the press log gives against the falls of the fill log
    /// its emptyings lie at: per fall, the volume of its emptyings over it.
    fn amounts_agree(&self, falls: &[Vec<Fall>], lined_up: &[bool]) -> Result<(), LogError> {
        let mut emptied: Vec<Vec<(f64, Option<&PressRow>)>> =
            falls.iter().map(|f| vec![(0.0, None); f.len()]).collect();
        for (row, _) in self.press.rows.iter().zip(lined_up).filter(|(_, &l)| l) {
            if let Some(i) = fall_at(&falls[row.container], row.time_s) {
                let entry = &mut emptied[row.container][i];
                entry.0 += self.emptied(row);
                entry.1 = entry.1.or(Some(row));
            }
        }
        let mut ratios: Vec<(f64, &PressRow, Fall)> = falls
            .iter()
            .flatten()
            .zip(emptied.iter().flatten())
            .filter_map(|(fall, &(volume, row))| Some((volume / (fall.v0 - fall.v1), row?, *fall)))
            .collect();
        let cause = if self.press.in_bales {
            format!(
                "the bales column likely holds volumes (then name it `volume`), or a bale_size in {} is not one bale's volume",
                self.facts_file
            )
        } else {
            format!(
                "one log is likely in another unit than the other (the facts' volume_unit is {})",
                self.unit()
            )
        };
        let against = |(ratio, row, fall): &(f64, &PressRow, Fall)| {
            format!(
                "{ratio:.3}× the fall {} shows there: {} {} from {}, where {} falls from {} to {} between lines {} and {}",
                self.fill.file,
                self.emptied(row),
                self.unit(),
                self.facts.containers[row.container].name,
                self.fill.file,
                fall.v0,
                fall.v1,
                fall.line0,
                fall.line1
            )
        };
        if let Some(low) = ratios.iter().find(|r| r.0 < AMOUNT_RATIO[0]) {
            return Err(self.press_error(
                Some(low.1.line),
                format!(
                    "the volume emptied here is {} (a fall is at most the volume emptied, plus noise): {cause}",
                    against(low)
                ),
            ));
        }
        ratios.sort_by(|a, b| a.0.total_cmp(&b.0));
        match ratios.get(ratios.len() / 2) {
            Some(median) if median.0 > AMOUNT_RATIO[1] => Err(self.press_error(
                None,
                format!(
                    "the volumes its emptyings give are a median of {} (line {}): {cause}",
                    against(median),
                    median.1.line
                ),
            )),
            _ => Ok(()),
        }
    }

    /// Warnings for the emptyings at no fall and the falls with no
    /// emptying, when the logs line up as a whole.
    fn unmatched(&self, falls: &[Vec<Fall>], lined_up: &[bool], covered: &[bool]) -> Vec<String> {
        let mut warnings = Vec::new();
        let (apart, checked) = self.apart(lined_up, covered);
        let apart: Vec<u64> = apart.iter().map(|r| r.line).collect();
        if !apart.is_empty() {
            warnings.push(format!(
                "{}: {} of its {} emptyings lie at no fall of {} by more than --drop-threshold {} (lines {}): the fit of the press time keeps them, the fill walk leaves them out",
                self.press.file,
                apart.len(),
                checked,
                self.fill.file,
                self.rules.drop_threshold,
                listed(&apart)
            ));
        }
        let mut hit: Vec<Vec<bool>> = falls.iter().map(|f| vec![false; f.len()]).collect();
        for row in &self.press.rows {
            if let Some(i) = fall_at(&falls[row.container], row.time_s) {
                hit[row.container][i] = true;
            }
        }
        let missed: Vec<u64> = falls
            .iter()
            .flatten()
            .zip(hit.iter().flatten())
            .filter_map(|(fall, &hit)| (!hit).then_some(fall.line1))
            .collect();
        if !missed.is_empty() {
            warnings.push(format!(
                "{}: {} of its {} falls by more than --drop-threshold {} have no emptying in {} (the readings after them: lines {}): if the press log lacks these emptyings, the rise before each is left out and the drift comes out low; if they are glitches of a sensor, remove those lines",
                self.fill.file,
                missed.len(),
                falls.iter().map(Vec::len).sum::<usize>(),
                self.rules.drop_threshold,
                self.press.file,
                listed(&missed)
            ));
        }
        warnings
    }
}

/// The refusal of an increment that noise cannot make, `None` for one it
/// can: `at` names the file and line of the reading it ends at.
pub fn jump_error(
    jump: &Jump,
    at: (&str, u64),
    container: &str,
    unit: &str,
    drop_threshold: f64,
) -> Option<LogError> {
    if jump.z.abs() <= MAX_JUMP_SDS {
        return None;
    }
    let cause = if jump.dv < 0.0 {
        format!("an emptying smaller than --drop-threshold {drop_threshold} (lower it below the plant's smallest emptying), or a glitch of the sensor (remove the line)")
    } else {
        "a glitch of the sensor (remove the line), or an emptying the press log gives late"
            .to_string()
    };
    Some(LogError {
        file: at.0.to_string(),
        line: Some(at.1),
        problem: format!(
            "{container} changes by {:+} {unit} in the {} s up to this reading, {:.0} noise standard deviations of its fit, where noise stays within {MAX_JUMP_SDS}: {cause}",
            jump.dv, jump.dt, jump.z
        ),
    })
}

/// The first and last of `times`.
fn span(times: impl Iterator<Item = f64>) -> (f64, f64) {
    times.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| {
        (lo.min(t), hi.max(t))
    })
}

/// A timestamp as its log gives it: seconds, or a UTC date.
fn moment(seconds: f64, form: TimeForm) -> String {
    match form {
        TimeForm::Dated => rfc3339(seconds).unwrap_or_else(|| format!("{seconds} s")),
        TimeForm::Seconds => format!("{seconds} s"),
    }
}

/// Up to [`LISTED`] line numbers, and how many more.
fn listed(lines: &[u64]) -> String {
    let shown: Vec<String> = lines.iter().take(LISTED).map(u64::to_string).collect();
    match lines.len().saturating_sub(LISTED) {
        0 => shown.join(", "),
        more => format!("{} and {more} more", shown.join(", ")),
    }
}
