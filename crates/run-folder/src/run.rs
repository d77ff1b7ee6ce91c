//! The files of one run, as every front end writes them.

use crate::FolderError;
use crate::atomic::{AtomicDir, OutLock, OutputKind};
use gastric_mill::activation::{SpikeTable, spikes};
use gastric_mill::closed_loop::NetTrace;
use gastric_mill::figures;
use gastric_mill::model::{MillModel, Observation};
use gastric_mill::run_config::RunConfig;
use gastric_mill::simulate::{RunOutcome, RunRecord};
use mill_view::{Frame, Rates};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

/// What drove a run: spike trains (a pattern or recorded spikes), or the
/// network model with the rates it produced.
#[derive(Clone, Copy)]
pub enum Drive<'a> {
    /// The spike trains that were run.
    Spikes(&'a SpikeTable),
    /// The network's rates, decimated like the run's trace.
    Network(&'a NetTrace),
}

/// A run folder being written: `trajectory.csv` row by row while the run
/// goes (use [`RunWriter::push`] as the run's sink), the rest at
/// [`RunWriter::finish`]. Everything goes into a temporary folder that
/// replaces the target only when whole; dropped unfinished (an error, a
/// cancelled run), it leaves nothing and the previous folder stays.
pub struct RunWriter<'a> {
    dir: AtomicDir<'a>,
    csv_path: PathBuf,
    csv: BufWriter<File>,
    row: String,
    rows: usize,
    hash: gastric_mill::model::Fnv1aStream,
    frames: Frames,
    io_error: Option<std::io::Error>,
}

/// The view's frames of a run: every `stride`-th output row and the last
/// (the one rule for a folder's view.html and a notebook's page).
struct Frames {
    stride: usize,
    rows: usize,
    kept: Vec<Frame>,
    last: Option<Frame>,
}

impl Frames {
    fn new(output_step: f64, duration: f64) -> Self {
        Self {
            stride: mill_view::stride(output_step, duration),
            rows: 0,
            kept: Vec::new(),
            last: None,
        }
    }

    fn push(&mut self, o: &Observation) {
        if self.rows % self.stride == 0 {
            self.kept.push(Frame::of(o));
            self.last = None;
        } else {
            self.last = Some(Frame::of(o));
        }
        self.rows += 1;
    }

    fn finish(mut self) -> Vec<Frame> {
        self.kept.extend(self.last.take());
        self.kept
    }
}

impl RunWriter<'static> {
    /// Starts writing the run folder `target` (for example `out/proctolin`)
    /// of a run of `duration` s with rows every `output_step` s; `holder`
    /// names the writer for a second one's error. Takes the lock of the
    /// folder that holds it; refuses a target that is not a run folder.
    pub fn create(
        target: &Path,
        holder: &str,
        output_step: f64,
        duration: f64,
    ) -> Result<Self, FolderError> {
        Self::start(
            AtomicDir::new(target, OutputKind::Run, holder)?,
            output_step,
            duration,
        )
    }
}

impl<'a> RunWriter<'a> {
    /// As [`RunWriter::create`], under `lock`, the caller's lock of the
    /// folder that holds `target`.
    pub fn create_under(
        lock: &'a OutLock,
        target: &Path,
        output_step: f64,
        duration: f64,
    ) -> Result<Self, FolderError> {
        Self::start(
            AtomicDir::under(lock, target, OutputKind::Run)?,
            output_step,
            duration,
        )
    }

    fn start(dir: AtomicDir<'a>, output_step: f64, duration: f64) -> Result<Self, FolderError> {
        let csv_path = dir.path().join("trajectory.csv");
        let file = File::create(&csv_path).map_err(|e| FolderError::io("create", &csv_path, e))?;
        let mut csv = BufWriter::new(file);
        let mut row = Observation::header();
        row.push('\n');
        csv.write_all(row.as_bytes())
            .map_err(|e| FolderError::io("write", &csv_path, e))?;
        let mut hash = gastric_mill::model::Fnv1aStream::default();
        hash.update(row.as_bytes());
        Ok(Self {
            dir,
            csv_path,
            csv,
            row,
            rows: 0,
            hash,
            frames: Frames::new(output_step, duration),
            io_error: None,
        })
    }

    /// What taking the lock repaired (left by killed writers), to be shown.
    pub fn notes(&self) -> &[String] {
        self.dir.notes()
    }

    /// One output row: into trajectory.csv, and into the view's frames
    /// (every `stride`-th row and the last). Breaks on a write error, which
    /// [`RunWriter::finish`] then reports.
    pub fn push(&mut self, o: &Observation) -> ControlFlow<()> {
        self.frames.push(o);
        self.rows += 1;
        self.row.clear();
        o.write_row(&mut self.row);
        self.row.push('\n');
        self.hash.update(self.row.as_bytes());
        match self.csv.write_all(self.row.as_bytes()) {
            Ok(()) => ControlFlow::Continue(()),
            Err(e) => {
                self.io_error = Some(e);
                ControlFlow::Break(())
            }
        }
    }

    /// Writes the rest of the folder (run.json from `record`; spikes.csv or
    /// network.csv; figure5.svg, cycles.svg, cusp-paths.svg; view.html) and
    /// swaps it in. `name` is the run's name in figures and in the view.
    pub fn finish(
        mut self,
        model: &MillModel,
        cfg: &RunConfig,
        name: &str,
        record: &RunRecord,
        outcome: &RunOutcome,
        drive: Drive<'_>,
    ) -> Result<Finished, FolderError> {
        if let Some(e) = self.io_error.take() {
            return Err(FolderError::io("write", &self.csv_path, e));
        }
        self.csv
            .flush()
            .map_err(|e| FolderError::io("write", &self.csv_path, e))?;
        let dir = &self.dir;
        // The record, stamped with what trajectory.csv holds, so that
        // readers can tell a file changed after the run.
        let stamped = RunRecord {
            trajectory: Some(gastric_mill::runs::TrajectoryStamp {
                rows: self.rows as u64,
                fnv1a: self.hash.hex(),
            }),
            ..record.clone()
        };
        dir.write(
            "run.json",
            serde_json::to_string_pretty(&stamped)?.as_bytes(),
        )?;
        let (figure, rates) = match drive {
            Drive::Spikes(table) => {
                dir.write("spikes.csv", spikes::to_csv(table).as_bytes())?;
                (
                    figures::figure5(name, table, &record.stimulate, &outcome.trace),
                    None,
                )
            }
            Drive::Network(net) => {
                dir.write("network.csv", net.to_csv().as_bytes())?;
                (
                    figures::network_figure(name, net, &outcome.trace),
                    Some(rates_of(net)),
                )
            }
        };
        dir.write("figure5.svg", figure.as_bytes())?;
        dir.write(
            "cycles.svg",
            figures::cycles(name, &outcome.trace, &outcome.cycles, &cfg.analysis).as_bytes(),
        )?;
        dir.write(
            "cusp-paths.svg",
            figures::cusp_paths(&[(name, &outcome.trace)]).as_bytes(),
        )?;
        let mut done = Finished {
            path: PathBuf::new(),
            frames: self.frames.finish(),
            info: record_info(record),
            rates,
        };
        let page = mill_view::page(
            name,
            &[done.view(model, cfg, name, outcome, drive.spikes())],
        )?;
        dir.write("view.html", page.as_bytes())?;
        drop(self.csv);
        done.path = self.dir.commit()?;
        Ok(done)
    }
}

impl<'a> Drive<'a> {
    /// The spike trains, when spikes drove the run.
    pub fn spikes(self) -> Option<&'a SpikeTable> {
        match self {
            Drive::Spikes(t) => Some(t),
            Drive::Network(_) => None,
        }
    }
}

/// A network run's rates as the view shows them.
fn rates_of(net: &NetTrace) -> Rates {
    Rates {
        t: net.t.clone(),
        types: gastric_mill::stg_network::TYPES
            .iter()
            .zip(&net.rates)
            .map(|((n, _), v)| (n.to_string(), v.clone()))
            .collect(),
    }
}

/// The line under a run's name in a view, from its record.
fn record_info(record: &RunRecord) -> String {
    info(
        &record.input,
        &record.integrator,
        &record.model_hash,
        &record.overrides,
        &record.muscle_modulators,
        record.complete,
    )
}

/// A written run folder, with what a page of several runs needs of it.
pub struct Finished {
    /// The folder.
    pub path: PathBuf,
    /// The view's frames.
    pub frames: Vec<Frame>,
    /// The line under the run's name in a view.
    pub info: String,
    /// The network's rates, when a network drove the run.
    pub rates: Option<Rates>,
}

impl Finished {
    /// What a view page needs of a run held in memory (its output `rows`
    /// every `output_step` s of a `duration` s run), with the frames
    /// `view.html` would show: nothing is written (a notebook's view).
    pub fn in_memory(
        rows: &[Observation],
        output_step: f64,
        duration: f64,
        record: &RunRecord,
        drive: Drive<'_>,
    ) -> Self {
        let mut frames = Frames::new(output_step, duration);
        for o in rows {
            frames.push(o);
        }
        Self {
            path: PathBuf::new(),
            frames: frames.finish(),
            info: record_info(record),
            rates: match drive {
                Drive::Network(net) => Some(rates_of(net)),
                Drive::Spikes(_) => None,
            },
        }
    }

    /// This run in a view page (one of several side by side).
    pub fn view<'a>(
        &'a self,
        model: &'a MillModel,
        cfg: &RunConfig,
        name: &'a str,
        outcome: &'a RunOutcome,
        spikes: Option<&'a SpikeTable>,
    ) -> mill_view::Run<'a> {
        mill_view::Run {
            name,
            info: &self.info,
            skeleton: model.skeleton(),
            load: model.external_load().config(),
            frames: &self.frames,
            spikes,
            rates: self.rates.as_ref(),
            cycles: &outcome.cycles,
            closed_below: cfg.closed_gap_below(model),
        }
    }
}

/// The line under a run's name in a view: its input, integrator, model
/// hash, overrides, muscle modulators, and whether it stopped early.
pub fn info(
    input: &str,
    integrator: &str,
    model_hash: &str,
    overrides: &[String],
    modulators: &[String],
    complete: bool,
) -> String {
    let mut s = format!("input {input}; {integrator}; model {model_hash}");
    if !overrides.is_empty() {
        s.push_str(&format!("; --set {}", overrides.join(" ")));
    }
    if !modulators.is_empty() {
        s.push_str(&format!("; on the muscles: {}", modulators.join(", ")));
    }
    if !complete {
        s.push_str("; INCOMPLETE (stopped early)");
    }
    s
}
