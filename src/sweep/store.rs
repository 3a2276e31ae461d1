//! The result store: one SQLite file per sweep output folder, with the
//! scenario it was made from, one row per finished cell and per episode,
//! and sample traces. A cell and its episodes commit in one transaction, so
//! a sweep killed at any moment loses no finished cell and keeps no half one.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use anyhow::{bail, ensure, Context};
use rusqlite::{params, Connection, OptionalExtension};

use super::grid::Grid;
use super::growth::MissingForGrowth;
use super::integrity;
use super::record::{CellKey, EpisodeRecord, Stage, SweepResults, TraceRecord};
use super::theta_hour::ThetaHourStudy;
use crate::metrics::Metric;
use crate::ppo::convergence::TrainingConvergence;
use crate::scenario::Scenario;

pub const STORE_FILE: &str = "results.sqlite";
/// Bumped whenever the tables change (8 added each press's busy seconds
/// and the volume of higher- and lower-peak empties); a store of another
/// format is refused.
const STORE_FORMAT: &str = "9";

/// The store of `dir`.
pub fn store_path(dir: &Path) -> PathBuf {
    dir.join(STORE_FILE)
}

pub struct Store {
    connection: Connection,
    path: PathBuf,
    /// An advisory lock on the store file, held while the store is open:
    /// exclusive for a writer, shared for a reader, so two runs never write
    /// one store and a report never reads one being written.
    _lock: std::fs::File,
}

/// Whether a store is opened to read it or to add cells.
#[derive(Clone, Copy, PartialEq)]
enum Access {
    Read,
    Write,
}

/// Takes the advisory lock of `path` for `access`, or says who holds it.
fn lock(path: &Path, access: Access) -> anyhow::Result<std::fs::File> {
    let file = std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let taken = match access {
        Access::Read => file.try_lock_shared(),
        Access::Write => file.try_lock(),
    };
    match taken {
        Ok(()) => Ok(file),
        Err(std::fs::TryLockError::WouldBlock) => bail!(
            "{} is in use by another run (a sweep, merge or report): wait for it to finish",
            path.display()
        ),
        Err(std::fs::TryLockError::Error(e)) => {
            Err(e).with_context(|| format!("locking {}", path.display()))
        }
    }
}

/// Whether the SQLite database at `path` is in write-ahead mode (bytes 18
/// and 19 of its header are 2) with no `-wal` file beside it, or an empty
/// one: a run that has ended leaves none, having moved the log into the
/// store, so a store that then cannot be read lacks what was in the log.
fn wal_missing(path: &Path) -> bool {
    use std::io::Read;
    let mut header = [0u8; 20];
    let in_wal_mode = std::fs::File::open(path)
        .and_then(|mut file| file.read_exact(&mut header))
        .is_ok()
        && header.starts_with(b"SQLite format 3\0")
        && header[18..20] == [2, 2];
    let log = std::fs::metadata(format!("{}-wal", path.display()));
    in_wal_mode && log.map_or(true, |log| log.len() == 0)
}

/// Holds a merge's target folder (made if needed) for one merge at a time:
/// a second merge into it is refused while the first runs, instead of
/// both writing the one temporary store.
pub fn lock_merge_target(dir: &Path) -> anyhow::Result<std::fs::File> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let folder = std::fs::File::open(dir).with_context(|| format!("opening {}", dir.display()))?;
    match folder.try_lock() {
        Ok(()) => Ok(folder),
        Err(std::fs::TryLockError::WouldBlock) => bail!(
            "{} is in use by another run (a merge into it): wait for it to finish",
            dir.display()
        ),
        Err(std::fs::TryLockError::Error(e)) => {
            Err(e).with_context(|| format!("locking {}", dir.display()))
        }
    }
}

/// The episodes table's metric columns, one per metric named by its
/// descriptor, in [`Metric::ALL`] order.
fn metric_columns() -> String {
    Metric::ALL
        .iter()
        .map(|m| format!("{} REAL", m.name()))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The metric columns' names, as a SELECT or INSERT lists them.
fn metric_names() -> String {
    Metric::ALL
        .iter()
        .map(|m| m.name())
        .collect::<Vec<_>>()
        .join(", ")
}

impl Store {
    /// Creates a new store for `scenario` and `grid`; refuses to overwrite one.
    pub fn create(path: &Path, scenario: &Scenario, grid: &Grid) -> anyhow::Result<Self> {
        ensure!(
            !path.exists(),
            "{} already exists: run the sweep without --fresh to resume it, or with --fresh to start over",
            path.display()
        );
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let connection =
            Connection::open(path).with_context(|| format!("creating {}", path.display()))?;
        let lock = lock(path, Access::Write)?;
        connection.execute_batch(&format!(
            "PRAGMA journal_mode = WAL;
             CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
             CREATE TABLE cells (id TEXT PRIMARY KEY, stage TEXT NOT NULL, batch INTEGER,
                 layout TEXT NOT NULL, containers INTEGER NOT NULL,
                 variant TEXT NOT NULL, agent TEXT NOT NULL, theta REAL, seed INTEGER NOT NULL,
                 digest TEXT NOT NULL);
             CREATE TABLE episodes (cell TEXT NOT NULL REFERENCES cells(id), rollout INTEGER NOT NULL,
                 episode INTEGER NOT NULL, shift_seed INTEGER NOT NULL, {}, valid_per_container TEXT NOT NULL,
                 invalid_per_container TEXT NOT NULL, busy_seconds_per_press TEXT NOT NULL,
                 PRIMARY KEY (cell, rollout));
             CREATE TABLE traces (cell TEXT PRIMARY KEY REFERENCES cells(id), containers TEXT NOT NULL,
                 volumes TEXT NOT NULL);",
            metric_columns()
        ))?;
        let insert = "INSERT INTO meta (key, value) VALUES (?1, ?2)";
        connection.execute(insert, params!["scenario_hash", scenario.hash])?;
        connection.execute(insert, params!["scenario_source", scenario.source])?;
        connection.execute(insert, params!["scenario_text", scenario.text])?;
        connection.execute(insert, params!["roster_text", scenario.roster_text])?;
        connection.execute(insert, params!["crate_version", env!("CARGO_PKG_VERSION")])?;
        connection.execute(insert, params!["store_format", STORE_FORMAT])?;
        let grid = serde_json::to_string(grid)?;
        connection.execute(insert, params!["grid", grid])?;
        connection.execute(
            insert,
            params!["meta_sha256", meta_digest(&scenario.hash, &grid)],
        )?;
        Ok(Self {
            connection,
            path: path.to_path_buf(),
            _lock: lock,
        })
    }

    /// Deletes a store and its SQLite journal files, refusing one that
    /// another run has open.
    pub fn remove(path: &Path) -> anyhow::Result<()> {
        let _held = lock(path, Access::Write)?;
        for suffix in ["", "-wal", "-shm"] {
            let file = PathBuf::from(format!("{}{suffix}", path.display()));
            match std::fs::remove_file(&file) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(e).with_context(|| format!("removing {}", file.display())),
            }
        }
        Ok(())
    }

    /// Opens an existing store to resume it; refuses one made from another
    /// scenario or for another grid.
    pub fn resume(path: &Path, scenario: &Scenario, grid: &Grid) -> anyhow::Result<Self> {
        let store = Self::open_for(path, Access::Write)?;
        let stored = store.meta("scenario_hash")?;
        ensure!(
            stored == scenario.hash,
            "{} was made from a different scenario (sha256 {} there, {} in {}): resuming would mix results; start a new sweep in another folder (--out), or replace it with --fresh",
            path.display(),
            &stored[..16.min(stored.len())],
            &scenario.hash[..16],
            scenario.source
        );
        let stored = store.grid()?;
        ensure!(
            &stored == grid,
            "{} was made for another grid (layouts {}, agents {}, variants {}): resuming would mix results; resume with the same --layouts/--agents/--variants, start a new sweep in another folder (--out), or replace it with --fresh",
            path.display(),
            stored.layouts.iter().map(|(l, _)| l.as_str()).collect::<Vec<_>>().join(","),
            stored.agents.iter().map(|a| a.name()).collect::<Vec<_>>().join(","),
            stored.variants.join(",")
        );
        Ok(store)
    }

    /// The grid the store was made for.
    pub fn grid(&self) -> anyhow::Result<Grid> {
        serde_json::from_str(&self.meta("grid")?)
            .with_context(|| format!("{}: unreadable grid", self.path.display()))
    }

    /// Opens an existing store for reading.
    pub fn open(path: &Path) -> anyhow::Result<Self> {
        Self::open_for(path, Access::Read)
    }

    /// Opens an existing store to add cells to it (`merge` into it).
    pub fn open_to_write(path: &Path) -> anyhow::Result<Self> {
        Self::open_for(path, Access::Write)
    }

    fn open_for(path: &Path, access: Access) -> anyhow::Result<Self> {
        if let Some(folder) = path.parent().filter(|p| p.is_file()) {
            bail!(
                "{} is a file, not a sweep's output folder (one holding {STORE_FILE})",
                folder.display()
            );
        }
        ensure!(
            !path.is_dir(),
            "{} is a folder, not a result store: give the sweep's output folder that holds it",
            path.display()
        );
        ensure!(
            path.is_file(),
            "{}: no result store there (run `bunkerlab sweep` first)",
            path.display()
        );
        let lock = lock(path, access)?;
        // Read before SQLite opens the store, which makes an empty log.
        let log_missing = wal_missing(path);
        // Never created here: a missing store is the error above.
        let connection =
            Connection::open_with_flags(path, rusqlite::OpenFlags::SQLITE_OPEN_READ_WRITE)
                .with_context(|| format!("opening {}", path.display()))?;
        let store = Self {
            connection,
            path: path.to_path_buf(),
            _lock: lock,
        };
        if let Err(error) = store.meta("scenario_hash") {
            if log_missing {
                bail!(
                    "{}: the store is incomplete: it was written in write-ahead mode and its log {}-wal, which holds what the run last wrote, is missing (a store copied while its run was going, or without its -wal file); copy the store with its -wal file, or after its run has ended",
                    path.display(),
                    path.display()
                );
            }
            return Err(error)
                .with_context(|| format!("{}: not a bunkerlab result store", path.display()));
        }
        let format = store.meta("store_format").unwrap_or_else(|_| "1".into());
        ensure!(
            format == STORE_FORMAT,
            "{}: a result store of format {format}, made by another version of bunkerlab (this one reads format {STORE_FORMAT}); rerun the sweep into a new folder",
            path.display()
        );
        Ok(store)
    }

    fn meta(&self, key: &str) -> anyhow::Result<String> {
        self.optional_meta(key)?
            .with_context(|| format!("{}: missing `{key}`", self.path.display()))
    }

    /// A `meta` value that older runs may not have written.
    fn optional_meta(&self, key: &str) -> anyhow::Result<Option<String>> {
        self.connection
            .query_row("SELECT value FROM meta WHERE key = ?1", [key], |row| {
                row.get(0)
            })
            .optional()
            .with_context(|| format!("{}: unreadable `{key}`", self.path.display()))
    }

    /// Stores `value` as JSON under meta `key`, replacing what an earlier
    /// run of the sweep stored there.
    fn record_json(&self, key: &str, value: &impl serde::Serialize) -> anyhow::Result<()> {
        self.connection
            .execute(
                "INSERT OR REPLACE INTO meta (key, value) VALUES (?1, ?2)",
                params![key, serde_json::to_string(value)?],
            )
            .with_context(|| format!("{}: recording `{key}`", self.path.display()))?;
        Ok(())
    }

    /// The list [`Store::record_json`] stored under `key`; empty before a
    /// run stored one.
    fn json_list<T: serde::de::DeserializeOwned>(&self, key: &str) -> anyhow::Result<Vec<T>> {
        self.optional_meta(key)?.map_or(Ok(Vec::new()), |text| {
            serde_json::from_str(&text)
                .with_context(|| format!("{}: unreadable `{key}`", self.path.display()))
        })
    }

    /// Records how the training of the sweep's policies ended.
    pub fn record_training(&self, training: &[TrainingConvergence]) -> anyhow::Result<()> {
        self.record_json("training", &training)
    }

    /// What [`Store::record_training`] recorded; empty before a run loaded
    /// its policies.
    fn training(&self) -> anyhow::Result<Vec<TrainingConvergence>> {
        self.json_list("training")
    }

    /// Records the inputs the range lacked to grow.
    pub fn record_growth_missing(&self, missing: &[MissingForGrowth]) -> anyhow::Result<()> {
        self.record_json("growth_missing", &missing)
    }

    /// What [`Store::record_growth_missing`] recorded.
    fn growth_missing(&self) -> anyhow::Result<Vec<MissingForGrowth>> {
        self.json_list("growth_missing")
    }

    /// Records the θ-by-hour studies finished so far.
    pub fn record_theta_by_hour(&self, studies: &[ThetaHourStudy]) -> anyhow::Result<()> {
        self.record_json("theta_by_hour", &studies)
    }

    /// What [`Store::record_theta_by_hour`] recorded.
    pub fn theta_by_hour(&self) -> anyhow::Result<Vec<ThetaHourStudy>> {
        self.json_list("theta_by_hour")
    }

    /// Ids of the cells already committed.
    pub fn finished_cells(&self) -> anyhow::Result<BTreeSet<String>> {
        let mut statement = self.connection.prepare("SELECT id FROM cells")?;
        let ids = statement
            .query_map([], |row| row.get(0))?
            .collect::<Result<_, _>>()?;
        Ok(ids)
    }

    /// Commits a cell with its episodes (and a trace) atomically.
    pub fn commit_cell(
        &mut self,
        cell: &CellKey,
        episodes: &[EpisodeRecord],
        trace: Option<&TraceRecord>,
    ) -> anyhow::Result<()> {
        let tx = self.connection.transaction()?;
        insert_cell(&tx, cell, &cell_digest(&cell.id(), episodes.iter(), trace))?;
        for episode in episodes {
            insert_episode(&tx, episode)?;
        }
        if let Some(trace) = trace {
            insert_trace(&tx, trace)?;
        }
        tx.commit()?;
        Ok(())
    }

    /// Everything in the store, in canonical order (by cell id, then
    /// rollout), once its rows pass [`integrity::problems`].
    pub fn contents(&self) -> anyhow::Result<SweepResults> {
        let (results, cells) = self
            .rows()
            .with_context(|| format!("{}: unreadable rows", self.path.display()))?;
        let mut problems = Vec::new();
        let (hash, grid) = (self.meta("scenario_hash")?, self.meta("grid")?);
        if results.scenario.hash != hash || self.meta("meta_sha256")? != meta_digest(&hash, &grid) {
            problems.push("its scenario or grid is not the one it was made with".to_string());
        }
        let digests = self
            .cell_digests()
            .with_context(|| format!("{}: unreadable cell digests", self.path.display()))?;
        let episodes = by_cell_ref(&results.episodes);
        let traces: BTreeMap<String, &TraceRecord> =
            results.traces.iter().map(|t| (t.cell.id(), t)).collect();
        for (id, digest) in &digests {
            let rows = episodes.get(id).map_or(&[][..], Vec::as_slice);
            if *digest != cell_digest(id, rows.iter().copied(), traces.get(id).copied()) {
                problems.push(format!("cell {id}: its rows do not match their digest"));
            }
        }
        problems.extend(integrity::problems(
            &results.scenario,
            &results.grid,
            &cells,
            &episodes,
            &results.traces,
        ));
        ensure!(
            problems.is_empty(),
            "{}: the store is damaged or was altered ({} problems); refusing to read it:{}\nrerun the sweep into a new folder (or, for a shard, rerun that shard)",
            self.path.display(),
            problems.len(),
            integrity::describe(&problems)
        );
        Ok(results)
    }

    fn rows(&self) -> anyhow::Result<(SweepResults, BTreeMap<String, CellKey>)> {
        let scenario = Scenario::from_texts(
            &self.meta("scenario_source")?,
            &self.meta("scenario_text")?,
            "<stored roster>",
            &self.meta("roster_text")?,
        )
        .map_err(|e| {
            anyhow::anyhow!(
                "{}: the stored scenario no longer validates: {e}",
                self.path.display()
            )
        })?;
        let cells = self.cells()?;
        let metrics = metric_names();
        let mut statement = self.connection.prepare(&format!(
            "SELECT cell, rollout, episode, shift_seed, {metrics}, valid_per_container, invalid_per_container,
             busy_seconds_per_press FROM episodes ORDER BY cell, rollout"
        ))?;
        let n = Metric::ALL.len();
        let mut episodes = Vec::new();
        let mut rows = statement.query([])?;
        while let Some(row) = rows.next()? {
            let cell = cell_of(&cells, row.get(0)?)?;
            let metrics = (0..n)
                .map(|i| {
                    row.get::<_, Option<f64>>(4 + i)
                        .map(|v| v.unwrap_or(f64::NAN))
                })
                .collect::<Result<Vec<_>, _>>()?;
            episodes.push(EpisodeRecord {
                cell,
                rollout: row.get::<_, i64>(1)? as usize,
                episode: row.get::<_, i64>(2)? as u64,
                shift_seed: row.get::<_, i64>(3)? as u64,
                metrics,
                valid_per_container: serde_json::from_str(&row.get::<_, String>(4 + n)?)?,
                invalid_per_container: serde_json::from_str(&row.get::<_, String>(5 + n)?)?,
                busy_seconds_per_press: serde_json::from_str(&row.get::<_, String>(6 + n)?)?,
            });
        }
        let mut statement = self
            .connection
            .prepare("SELECT cell, containers, volumes FROM traces ORDER BY cell")?;
        let mut traces = Vec::new();
        let mut rows = statement.query([])?;
        while let Some(row) = rows.next()? {
            let cell = cell_of(&cells, row.get(0)?)?;
            traces.push(TraceRecord {
                cell,
                containers: serde_json::from_str(&row.get::<_, String>(1)?)?,
                volumes: serde_json::from_str(&row.get::<_, String>(2)?)?,
            });
        }
        let results = SweepResults {
            scenario,
            grid: self.grid()?,
            episodes,
            traces,
            training: self.training()?,
            growth_missing: self.growth_missing()?,
            theta_by_hour: self.theta_by_hour()?,
        };
        Ok((results, cells))
    }

    fn cell_digests(&self) -> anyhow::Result<BTreeMap<String, String>> {
        let mut statement = self.connection.prepare("SELECT id, digest FROM cells")?;
        let digests = statement
            .query_map([], |row| Ok((row.get(0)?, row.get(1)?)))?
            .collect::<Result<_, _>>()?;
        Ok(digests)
    }

    fn cells(&self) -> anyhow::Result<BTreeMap<String, CellKey>> {
        let mut statement = self.connection.prepare(
            "SELECT id, stage, batch, layout, containers, variant, agent, theta, seed FROM cells ORDER BY id",
        )?;
        let conversion = |column: usize, e: Box<dyn std::error::Error + Send + Sync>| {
            rusqlite::Error::FromSqlConversionFailure(column, rusqlite::types::Type::Text, e)
        };
        let cells = statement
            .query_map([], |row| {
                let stage: String = row.get(1)?;
                let batch = row.get::<_, Option<i64>>(2)?.map(|b| b as usize);
                Ok((
                    row.get::<_, String>(0)?,
                    CellKey {
                        stage: Stage::from_parts(&stage, batch).ok_or_else(|| {
                            conversion(1, format!("unknown stage {stage} {batch:?}").into())
                        })?,
                        layout: row.get(3)?,
                        containers: row.get::<_, i64>(4)? as usize,
                        variant: row.get(5)?,
                        agent: row
                            .get::<_, String>(6)?
                            .parse()
                            .map_err(|e| conversion(6, Box::new(e)))?,
                        theta: row.get(7)?,
                        seed: row.get::<_, i64>(8)? as u64,
                    },
                ))
            })?
            .collect::<Result<_, _>>()?;
        Ok(cells)
    }

    /// Every row of every table as text, sorted: two stores with the same
    /// dump hold the same results, whatever their page layout.
    pub fn dump(&self) -> anyhow::Result<Vec<String>> {
        let mut lines = Vec::new();
        for table in ["meta", "cells", "episodes", "traces"] {
            let mut statement = self.connection.prepare(&format!("SELECT * FROM {table}"))?;
            let columns = statement.column_count();
            let mut rows = statement.query([])?;
            while let Some(row) = rows.next()? {
                let values: Vec<String> = (0..columns)
                    .map(|i| row.get_ref(i).map(|v| format!("{v:?}")))
                    .collect::<Result<_, _>>()?;
                lines.push(format!("{table}: {}", values.join(" | ")));
            }
        }
        lines.sort();
        Ok(lines)
    }

    /// Copies every cell of `other` (a shard's store of the same scenario
    /// and grid) that this store lacks; a cell both hold must hold the same
    /// shifts, or the merge is refused.
    pub fn merge_from(&mut self, other: &Store) -> anyhow::Result<usize> {
        let (mine, theirs) = (self.meta("scenario_hash")?, other.meta("scenario_hash")?);
        if mine != theirs {
            bail!(
                "{} was made from a different scenario than {} (sha256 {} vs {}): refusing to merge",
                other.path.display(),
                self.path.display(),
                &theirs[..16.min(theirs.len())],
                &mine[..16.min(mine.len())]
            );
        }
        ensure!(
            self.grid()? == other.grid()?,
            "{} was made for another grid than {}: refusing to merge (shards of one sweep share the grid)",
            other.path.display(),
            self.path.display()
        );
        // Digests, not contents: the target grows with every shard merged
        // into it, and rereading it whole for each would make a merge of
        // many shards quadratic.
        let have = self.cell_digests()?;
        let theirs = other.contents()?;
        let traces: BTreeMap<String, &TraceRecord> =
            theirs.traces.iter().map(|t| (t.cell.id(), t)).collect();
        let mut added = 0;
        let tx = self.connection.transaction()?;
        for (id, episodes) in by_cell_ref(&theirs.episodes) {
            let trace = traces.get(&id).copied();
            let digest = cell_digest(&id, episodes.iter().copied(), trace);
            match have.get(&id) {
                Some(kept) if *kept != digest => bail!(
                    "{} holds cell {id} with other results than a store merged before it: refusing to merge (shards of one sweep never share a cell; was one of them run with other code, or edited?)",
                    other.path.display()
                ),
                Some(_) => continue,
                None => {}
            }
            insert_cell(&tx, &episodes[0].cell, &digest)?;
            for episode in &episodes {
                insert_episode(&tx, episode)?;
            }
            if let Some(trace) = trace {
                insert_trace(&tx, trace)?;
            }
            added += 1;
        }
        tx.commit()?;
        if self.training()?.is_empty() {
            self.record_training(&theirs.training)?;
        }
        if self.growth_missing()?.is_empty() {
            self.record_growth_missing(&theirs.growth_missing)?;
        }
        // Shards study the groups they ran: the merge keeps each study once.
        let mut studies = self.theta_by_hour()?;
        let before = studies.len();
        for study in theirs.theta_by_hour {
            if !studies.iter().any(|s| s.key() == study.key()) {
                studies.push(study);
            }
        }
        if studies.len() > before {
            self.record_theta_by_hour(&studies)?;
        }
        Ok(added)
    }

    /// A new store with `from`'s scenario metadata (for `merge`).
    pub fn create_like(path: &Path, from: &Store) -> anyhow::Result<Self> {
        let contents = from.contents()?;
        let mut scenario = contents.scenario;
        scenario.source = from.meta("scenario_source")?;
        let store = Self::create(path, &scenario, &contents.grid)?;
        store.record_training(&contents.training)?;
        store.record_growth_missing(&contents.growth_missing)?;
        if !contents.theta_by_hour.is_empty() {
            store.record_theta_by_hour(&contents.theta_by_hour)?;
        }
        Ok(store)
    }
}

fn cell_of(cells: &BTreeMap<String, CellKey>, id: String) -> anyhow::Result<CellKey> {
    cells
        .get(&id)
        .cloned()
        .with_context(|| format!("a row refers to unknown cell {id}"))
}

fn insert_cell(tx: &rusqlite::Transaction, cell: &CellKey, digest: &str) -> anyhow::Result<()> {
    tx.execute(
        "INSERT INTO cells (id, stage, batch, layout, containers, variant, agent, theta, seed, digest) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10)",
        params![cell.id(), cell.stage.name(), cell.stage.batch().map(|b| b as i64), cell.layout, cell.containers as i64, cell.variant, cell.agent.name(), cell.theta, cell.seed as i64, digest],
    )?;
    Ok(())
}

/// SHA-256 over a cell's rows as they read back (a non-finite metric is
/// stored as NULL and reads as NaN): a row edited, dropped or damaged after
/// the commit no longer matches.
fn cell_digest<'a>(
    id: &str,
    episodes: impl Iterator<Item = &'a EpisodeRecord>,
    trace: Option<&TraceRecord>,
) -> String {
    use sha2::{Digest, Sha256};
    let mut hasher = Sha256::new();
    hasher.update(id.as_bytes());
    for e in episodes {
        hasher.update(format!("\n{} {} {}", e.rollout, e.episode, e.shift_seed));
        for v in &e.metrics {
            let stored = if v.is_finite() { *v } else { f64::NAN };
            hasher.update(stored.to_bits().to_le_bytes());
        }
        hasher.update(format!(
            "{:?}{:?}{:?}",
            e.valid_per_container, e.invalid_per_container, e.busy_seconds_per_press
        ));
    }
    if let Some(trace) = trace {
        hasher.update(serde_json::to_string(&trace.containers).unwrap_or_default());
        hasher.update(serde_json::to_string(&trace.volumes).unwrap_or_default());
    }
    crate::scenario::sha256_hex(&hasher.finalize())
}

/// SHA-256 binding the store's scenario hash to its grid.
fn meta_digest(scenario_hash: &str, grid: &str) -> String {
    crate::scenario::sha256_hex(format!("{scenario_hash}\0{grid}").as_bytes())
}

/// Episodes by cell id, each cell's in rollout order.
fn by_cell_ref(episodes: &[EpisodeRecord]) -> BTreeMap<String, Vec<&EpisodeRecord>> {
    let mut cells: BTreeMap<String, Vec<&EpisodeRecord>> = BTreeMap::new();
    for episode in episodes {
        cells.entry(episode.cell.id()).or_default().push(episode);
    }
    cells
}

fn insert_episode(tx: &rusqlite::Transaction, e: &EpisodeRecord) -> anyhow::Result<()> {
    let n = Metric::ALL.len();
    let names = metric_names();
    let placeholders = (1..=n + 7)
        .map(|i| format!("?{i}"))
        .collect::<Vec<_>>()
        .join(", ");
    let sql = format!(
        "INSERT INTO episodes (cell, rollout, episode, shift_seed, {names}, valid_per_container, invalid_per_container, busy_seconds_per_press) VALUES ({placeholders})"
    );
    let mut values: Vec<rusqlite::types::Value> = vec![
        e.cell.id().into(),
        (e.rollout as i64).into(),
        (e.episode as i64).into(),
        (e.shift_seed as i64).into(),
    ];
    values.extend(e.metrics.iter().map(|&v| {
        if v.is_finite() {
            v.into()
        } else {
            rusqlite::types::Value::Null
        }
    }));
    values.push(serde_json::to_string(&e.valid_per_container)?.into());
    values.push(serde_json::to_string(&e.invalid_per_container)?.into());
    values.push(serde_json::to_string(&e.busy_seconds_per_press)?.into());
    tx.prepare_cached(&sql)?
        .execute(rusqlite::params_from_iter(values))?;
    Ok(())
}

fn insert_trace(tx: &rusqlite::Transaction, t: &TraceRecord) -> anyhow::Result<()> {
    tx.execute(
        "INSERT INTO traces (cell, containers, volumes) VALUES (?1, ?2, ?3)",
        params![
            t.cell.id(),
            serde_json::to_string(&t.containers)?,
            serde_json::to_string(&t.volumes)?
        ],
    )?;
    Ok(())
}
