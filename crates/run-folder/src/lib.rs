//! The output folder of a run, written whole or not at all, for the
//! command line and the Python package alike (docs/guarantees.md):
//!
//! * [`atomic`]: a file is written under a unique temporary name beside its
//!   target and renamed over it when whole; a folder is written as a
//!   temporary folder and swapped in when whole; whatever is written into is
//!   held under an OS lock, and what killed writers left is cleaned up.
//! * [`RunWriter`]: the files of one run (`trajectory.csv` streamed row by
//!   row, `run.json`, the spikes or the network's rates, the figures and
//!   `view.html`), so that every front end writes the same folder.
//! * [`ResultsFile`]: a sweep's results file, appended row by row and
//!   resumable.

pub mod atomic;
mod results;
mod run;

pub use atomic::{
    AtomicDir, MARKER, OutLock, OutputKind, check_inputs_outside, check_replaceable, parent_of,
    write_atomic,
};
pub use results::{ResultsFile, read_checked};
pub use run::{Drive, Finished, RunWriter, info};

use std::path::PathBuf;

/// What can go wrong writing an output folder.
#[derive(Debug, thiserror::Error)]
pub enum FolderError {
    /// A file-system operation failed.
    #[error("cannot {action} {}: {cause}", path.display())]
    Io {
        /// What was being done ("write", "create the folder", ...).
        action: &'static str,
        /// On what.
        path: PathBuf,
        /// The OS's reason.
        cause: std::io::Error,
    },
    /// A file could not be written; its previous contents are unchanged.
    #[error("cannot write {} (nothing was changed): {cause}", path.display())]
    Unchanged {
        /// The file.
        path: PathBuf,
        /// The OS's reason.
        cause: std::io::Error,
    },
    /// Another writer holds the lock.
    #[error(
        "{} is being written by another gastric-mill command ({holder}); \
         wait for it to finish, or write somewhere else (--out)",
        path.display()
    )]
    Busy {
        /// What is being written.
        path: PathBuf,
        /// The holder's pid and command, as it wrote them.
        holder: String,
    },
    /// The target holds something this command may not replace.
    #[error(
        "{} {found}: nothing was changed, since this command replaces only {kind} \
         that gastric-mill wrote; move it away yourself, or write somewhere else",
        path.display()
    )]
    NotOurs {
        /// The target.
        path: PathBuf,
        /// What is there.
        found: String,
        /// What the command writes.
        kind: &'static str,
    },
    /// An input of the command lies inside what it would replace.
    #[error(
        "{} is an input of this command and lies inside {}, which the command would \
         replace: nothing was changed; write somewhere else",
        input.display(),
        target.display()
    )]
    InputInside {
        /// The input.
        input: PathBuf,
        /// The folder that would be replaced.
        target: PathBuf,
    },
    /// A caller passed the lock of another folder (a bug).
    #[error(
        "writing {} needs the lock of the folder that holds it, not of {}",
        path.display(),
        held.display()
    )]
    WrongLock {
        /// The target.
        path: PathBuf,
        /// The folder whose lock was held.
        held: PathBuf,
    },
    /// A path without a file name (`/`, `..`).
    #[error("{} does not name a file or folder", path.display())]
    NoName {
        /// The path.
        path: PathBuf,
    },
    /// The view page refused the run's frames.
    #[error(transparent)]
    View(#[from] mill_view::ViewError),
    /// A sweep's results file exists and was not to be resumed.
    #[error(
        "{} exists: resume it (`--resume`; `resume=True` in Python) to finish it, or remove it",
        path.display()
    )]
    ResultsExist {
        /// The results file.
        path: PathBuf,
    },
    /// Rows this writer appended fail the plan's check (a bug).
    #[error(
        "{}: {count} rows written by this run are invalid ({detail}); this is a bug, please report it",
        path.display()
    )]
    InvalidRows {
        /// The results file.
        path: PathBuf,
        /// How many rows.
        count: usize,
        /// The first of them, line by line.
        detail: String,
    },
    /// A results file could not be read.
    #[error(transparent)]
    Model(#[from] gastric_mill::ModelError),
    /// A results file fails the plan's check.
    #[error(transparent)]
    Sweep(#[from] gastric_mill::SweepError),
    /// The record could not be serialised.
    #[error("cannot write run.json: {0}")]
    Json(#[from] serde_json::Error),
}

impl FolderError {
    /// An I/O error on `path`.
    pub fn io(action: &'static str, path: impl Into<PathBuf>, cause: std::io::Error) -> Self {
        Self::Io {
            action,
            path: path.into(),
            cause,
        }
    }
}
