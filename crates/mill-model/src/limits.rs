//! Limits on the work a command may start, checked before any work: a typo
//! (`--duration 1e12`, `output_step = 1e-7`, a spike at t = 1e9 s) must be
//! refused with the estimate in the message, not run until the disk or the
//! memory is full. Every limit has a documented default (docs/guarantees.md)
//! and a command-line flag to raise it.

use crate::ModelError;
use crate::model::{IntegratorKind, MillModel, MillState, Observation};

/// The limits in force. Defaults: [`Limits::default`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Longest simulated time of one run, s (`--max-duration`).
    pub max_duration: f64,
    /// Most integration steps of one fixed-step run (`--max-steps`); the
    /// adaptive methods stop at this budget instead.
    pub max_steps: u64,
    /// Most bytes of trajectory (or results) one command may write (`--max-output`).
    pub max_output_bytes: u64,
    /// Most spikes of one motor input, read or generated (`--max-spikes`).
    pub max_spikes: u64,
    /// Most runs of one sweep (`--max-runs`).
    pub max_runs: u64,
    /// Highest stimulation frequency of an isometric rig, Hz
    /// (`--max-stimulus-hz`).
    pub max_stimulus_hz: f64,
    /// Largest muscle strength `f_max` of an isometric rig, mN (`--max-force`).
    pub max_force_mn: f64,
    /// How the messages name the settings that change a limit: the command
    /// line's flags (`--max-spikes`) or Python's arguments (`max_spikes=`).
    pub names: Names,
}

/// Who reads the limits' messages, and so how a setting is spelled in them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Names {
    /// Command-line flags: `--max-spikes`, `--output-step`.
    #[default]
    Flags,
    /// Python keyword arguments: `max_spikes=`, `output_step=`.
    Python,
}

impl Limits {
    /// The setting `name` (snake case, as `max_spikes`) as the reader spells it.
    pub fn setting(&self, name: &str) -> String {
        match self.names {
            Names::Flags => format!("--{}", name.replace('_', "-")),
            Names::Python => format!("{name}="),
        }
    }
}

impl Default for Limits {
    /// A day of simulated time; 10^9 steps (10^6 s at 1 ms, about half an
    /// hour of computing); 2 GB of output (about six simulated hours of the
    /// default trajectory); 5 million spikes (a two-hour recording of every
    /// gastric cell at 50 Hz is 4 million); a million sweep runs.
    fn default() -> Self {
        Self {
            max_duration: 86_400.0,
            max_steps: 1_000_000_000,
            max_output_bytes: 2_000_000_000,
            max_spikes: 5_000_000,
            max_runs: 1_000_000,
            // A motor axon's refractory period (about 1 ms) bounds what it
            // can follow; wire stimulation of these muscles uses 1-100 Hz.
            max_stimulus_hz: 1000.0,
            // 100 N: the fits refuse tensions above it as a units mistake
            // (a lobster's gm1 develops hundreds of mN).
            max_force_mn: 1e5,
            names: Names::Flags,
        }
    }
}

/// The longest row of a spike file the size check allows for: a neuron
/// name, a cell id and a time at full precision ("LPG,12,1234.5678901234567")
/// take under 32 bytes; 64 leaves room for comments and padding.
pub const MAX_BYTES_PER_SPIKE: u64 = 64;

/// The most bytes of one config, pattern, model, experiment or trace file
/// (16 MB: the largest shipped config is under 20 kB, a 10-minute tension
/// trace at 1 kHz about 15 MB).
pub const MAX_TEXT_BYTES: u64 = 16_000_000;

/// Reads the text of the input file `path`, bounded: only a regular file
/// is read (a FIFO, which would block, a device such as /dev/zero, which
/// never ends, and a folder are refused by name), and at most `max_bytes`
/// are read, counted while reading (a file's stat size is not trusted).
/// `raise` says how to read a larger file, for the message. Text that is
/// not UTF-8 is refused naming the line of the first bad byte.
pub fn read_bounded(
    path: &std::path::Path,
    max_bytes: u64,
    raise: &str,
) -> Result<crate::model::Source, ModelError> {
    let bytes = read_bounded_bytes(path, max_bytes, raise)?;
    let file = path.display().to_string();
    match String::from_utf8(bytes) {
        Ok(text) => Ok(crate::model::Source { name: file, text }),
        Err(e) => {
            let at = e.utf8_error().valid_up_to();
            let line = 1 + e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count();
            Err(ModelError::Read {
                file,
                rule: format!("line {line}: not UTF-8 text (byte {at}); save the file as UTF-8"),
            })
        }
    }
}

/// The bytes of the input file `path`, bounded as [`read_bounded`] says.
pub fn read_bounded_bytes(
    path: &std::path::Path,
    max_bytes: u64,
    raise: &str,
) -> Result<Vec<u8>, ModelError> {
    use std::io::Read;
    let file = path.display().to_string();
    let err = |rule: String| ModelError::Read {
        file: file.clone(),
        rule,
    };
    let meta = std::fs::metadata(path).map_err(|e| err(format!("cannot read it: {e}")))?;
    if !meta.is_file() {
        let ft = meta.file_type();
        #[cfg(unix)]
        let kind = {
            use std::os::unix::fs::FileTypeExt;
            if ft.is_fifo() {
                "a FIFO (named pipe)"
            } else if ft.is_char_device() || ft.is_block_device() {
                "a device"
            } else if ft.is_socket() {
                "a socket"
            } else if ft.is_dir() {
                "a folder"
            } else {
                "not a regular file"
            }
        };
        #[cfg(not(unix))]
        let kind = if ft.is_dir() {
            "a folder"
        } else {
            "not a regular file"
        };
        return Err(err(format!("is {kind}; only regular files are read")));
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(max_bytes.saturating_add(1)).read_to_end(&mut bytes))
        .map_err(|e| err(format!("cannot read it: {e}")))?;
    if bytes.len() as u64 > max_bytes {
        return Err(refuse(
            "input",
            format!(
                "{file} is larger than {}, the most read of such a file; {raise}",
                human_bytes(max_bytes as f64)
            ),
        ));
    }
    Ok(bytes)
}

/// What a run would cost, estimated before it starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunEstimate {
    /// Integration steps (fixed-step methods; adaptive: `None`, bounded by the budget).
    pub steps: Option<u64>,
    /// Trajectory rows.
    pub rows: u64,
    /// Trajectory bytes (rows times the width of a typical row).
    pub bytes: u64,
}

/// A quantity in bytes, for messages: "7.3 GB".
pub fn human_bytes(b: f64) -> String {
    const UNITS: [&str; 5] = ["B", "kB", "MB", "GB", "TB"];
    let mut v = b;
    let mut u = 0;
    while v >= 1000.0 && u + 1 < UNITS.len() {
        v /= 1000.0;
        u += 1;
    }
    if u == 0 {
        format!("{v:.0} {}", UNITS[u])
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

fn refuse(what: &str, rule: String) -> ModelError {
    ModelError::Limit {
        what: what.to_owned(),
        rule,
    }
}

impl Limits {
    /// Checks a run of `duration` seconds of `model` under `solver` that
    /// writes its trajectory when `writes_trajectory`; the estimate, or an
    /// error that gives it and says which flag or setting changes the outcome.
    pub fn check_run(
        &self,
        model: &MillModel,
        solver: &crate::model::SolverConfig,
        duration: f64,
        writes_trajectory: bool,
    ) -> Result<RunEstimate, ModelError> {
        self.check_duration(duration, "")?;
        let fixed = match solver.integrator {
            IntegratorKind::Rk4 => true,
            IntegratorKind::Adaptive | IntegratorKind::Rosenbrock => false,
        };
        let steps = fixed.then(|| (duration / solver.dt).ceil());
        if let Some(s) = steps {
            if s > self.max_steps as f64 {
                return Err(refuse(
                    "steps",
                    format!(
                        "this run would take {s:.3e} steps of {} s, more than the limit of {:.3e}; \
                         raise {set_max_steps} or choose a longer dt",
                        solver.dt,
                        self.max_steps as f64,
                        set_max_steps = self.setting("max_steps")
                    ),
                ));
            }
        }
        let rows = (duration / solver.output_step).floor() + 2.0;
        let bytes = rows * row_bytes(model) as f64;
        if writes_trajectory && bytes > self.max_output_bytes as f64 {
            return Err(refuse(
                "output",
                format!(
                    "this run would write {} of trajectory ({rows:.3e} rows every {} s); \
                     raise {set_max_output} or coarsen output_step ({set_output_step})",
                    human_bytes(bytes),
                    solver.output_step,
                    set_output_step = self.setting("output_step"),
                    set_max_output = self.setting("max_output")
                ),
            ));
        }
        if rows > 1e12 {
            return Err(refuse(
                "output",
                format!("this run would have {rows:.3e} output times; coarsen output_step"),
            ));
        }
        Ok(RunEstimate {
            steps: steps.map(|s| s as u64),
            rows: rows as u64,
            bytes: bytes as u64,
        })
    }

    /// Checks a simulated time: finite, > 0 and within the limit. `origin`
    /// says where the value came from, for the message (e.g. "by default
    /// the last spike of rec.csv + 2 s"; empty: nothing to add).
    pub fn check_duration(&self, duration: f64, origin: &str) -> Result<(), ModelError> {
        let origin = if origin.is_empty() {
            String::new()
        } else {
            format!(" ({origin})")
        };
        if !(duration.is_finite() && duration > 0.0) {
            return Err(refuse(
                "duration",
                format!(
                    "the simulated time{origin} must be a finite number of seconds > 0, not {duration}"
                ),
            ));
        }
        if duration > self.max_duration {
            return Err(refuse(
                "duration",
                format!(
                    "this run would simulate {duration} s{origin}, more than the limit of {} s; \
                     give a shorter duration or raise {set_max_duration}",
                    self.max_duration,
                    set_max_duration = self.setting("max_duration")
                ),
            ));
        }
        Ok(())
    }

    /// Checks the size of a spike file before it is read: a file larger than
    /// [`MAX_BYTES_PER_SPIKE`] per allowed spike is refused unread.
    pub fn check_spike_file(&self, name: &str, bytes: u64) -> Result<(), ModelError> {
        let allowed = self.max_spikes.saturating_mul(MAX_BYTES_PER_SPIKE);
        if bytes > allowed {
            return Err(refuse(
                "spikes",
                format!(
                    "{name} is {}, more than the {} that {:.3e} spikes (the limit) take at up to \
                     {MAX_BYTES_PER_SPIKE} bytes a row; raise {set_max_spikes} if that is meant",
                    human_bytes(bytes as f64),
                    human_bytes(allowed as f64),
                    self.max_spikes as f64,
                    set_max_spikes = self.setting("max_spikes")
                ),
            ));
        }
        Ok(())
    }

    /// Reads a spike file, at most as many bytes as the spike limit allows
    /// (see [`Limits::check_spike_file`]), counted while reading.
    pub fn read_spike_file(
        &self,
        path: &std::path::Path,
    ) -> Result<crate::model::Source, ModelError> {
        let allowed = self.max_spikes.saturating_mul(MAX_BYTES_PER_SPIKE);
        read_bounded(
            path,
            allowed,
            &format!(
                "{:.3e} spikes (the limit) take at most that at {MAX_BYTES_PER_SPIKE} bytes a row; \
                 raise {set_max_spikes} if that is meant",
                self.max_spikes as f64,
                set_max_spikes = self.setting("max_spikes")
            ),
        )
        .map_err(|e| match e {
            ModelError::Limit { rule, .. } => refuse("spikes", rule),
            e => e,
        })
    }

    /// Reads a file the commands wrote (a trajectory, a results file), at
    /// most the output limit, counted while reading. Bytes that are not
    /// UTF-8 (a damaged tail) become U+FFFD, so that the rows holding them
    /// fail their own checks, by line, and the rest is kept.
    pub fn read_output_file(
        &self,
        path: &std::path::Path,
    ) -> Result<crate::model::Source, ModelError> {
        let bytes = read_bounded_bytes(
            path,
            self.max_output_bytes,
            &format!("raise {} if that is meant", self.setting("max_output")),
        )?;
        Ok(crate::model::Source {
            name: path.display().to_string(),
            text: String::from_utf8_lossy(&bytes).into_owned(),
        })
    }

    /// Checks an isometric rig before any run (`file` names it): every
    /// stimulation frequency within `--max-stimulus-hz`, the muscle's
    /// `f_max` within `--max-force`, and the RK4 step `dt` no longer than the
    /// output interval (a longer one would be run at the output interval:
    /// a setting the user gave must not be changed silently).
    pub fn check_rig(
        &self,
        file: &str,
        frequencies_hz: &[f64],
        f_max: f64,
        dt: f64,
        output_step: f64,
    ) -> Result<(), ModelError> {
        if let Some(f) = frequencies_hz
            .iter()
            .find(|&&f| !(f <= self.max_stimulus_hz))
        {
            return Err(refuse(
                "stimulus",
                format!(
                    "{file} stimulates at {f} Hz, above the {} Hz a motor axon or a wire \
                     electrode can drive a muscle at ({:.3e} spikes a second); raise \
                     {set_max_stimulus_hz} if that is meant",
                    self.max_stimulus_hz,
                    f,
                    set_max_stimulus_hz = self.setting("max_stimulus_hz")
                ),
            ));
        }
        if !(f_max <= self.max_force_mn) {
            return Err(refuse(
                "force",
                format!(
                    "{file}: muscle.f_max = {f_max} mN is above {} mN ({} N): a units mistake? \
                     raise {set_max_force} if that is meant",
                    self.max_force_mn,
                    self.max_force_mn / 1000.0,
                    set_max_force = self.setting("max_force")
                ),
            ));
        }
        if !(dt <= output_step) {
            return Err(ModelError::Invalid {
                file: file.to_owned(),
                key: "dt".into(),
                value: dt.to_string(),
                rule: format!(
                    "must not exceed output_step = {output_step} s (the run would be stepped at \
                     the output interval instead); make dt smaller or output_step larger"
                ),
            });
        }
        Ok(())
    }

    /// Checks a number of spikes (`what`: where they come from).
    pub fn check_spikes(&self, what: &str, spikes: f64) -> Result<(), ModelError> {
        if spikes > self.max_spikes as f64 {
            return Err(refuse(
                "spikes",
                format!(
                    "{what} has {spikes:.3e} spikes (about {} in memory), more than the limit of {:.3e}; \
                     raise {set_max_spikes} if that is meant",
                    human_bytes(spikes * 16.0),
                    self.max_spikes as f64,
                    set_max_spikes = self.setting("max_spikes")
                ),
            ));
        }
        Ok(())
    }

    /// Checks a sweep of `runs` runs of `duration` seconds each, whose
    /// results rows are about `row_bytes` wide.
    pub fn check_sweep(&self, runs: f64, duration: f64, row_bytes: f64) -> Result<(), ModelError> {
        if runs > self.max_runs as f64 {
            return Err(refuse(
                "runs",
                format!(
                    "this sweep has {runs:.3e} runs ({:.3e} simulated s, about {} of results), \
                     more than the limit of {:.3e} runs; raise {set_max_runs} or shrink the design",
                    runs * duration,
                    human_bytes(runs * row_bytes),
                    self.max_runs as f64,
                    set_max_runs = self.setting("max_runs")
                ),
            ));
        }
        let bytes = runs * row_bytes;
        if bytes > self.max_output_bytes as f64 {
            return Err(refuse(
                "output",
                format!(
                    "this sweep would write {} of results; raise {set_max_output}",
                    human_bytes(bytes),
                    set_max_output = self.setting("max_output")
                ),
            ));
        }
        Ok(())
    }
}

/// The width of a trajectory row at rest, plus a margin for longer numbers.
fn row_bytes(model: &MillModel) -> usize {
    let mut row = String::new();
    let y = model.rest_state().unwrap_or_else(|_| MillState::zeros());
    model
        .observe(0.123_456_789, &y, &[0.5; crate::model::N_NEURONS])
        .write_row(&mut row);
    let header = Observation::header();
    (row.len() + 1).max(header.len()) + row.len() / 5
}
