//! A sweep's results file, written as the runs finish and resumable
//! (docs/sweep.md), for the command line and the Python package alike: one
//! writer under the lock, the header first, each finished row appended
//! whole (line and newline in one write), and at the end the file
//! rewritten atomically in run order. A resume keeps every valid row of an
//! existing file (checked against the plan) and reruns only the others.

use crate::FolderError;
use crate::atomic::{OutLock, file_name_of, write_atomic};
use gastric_mill::limits::Limits;
use gastric_mill::sweep::{CheckedResults, Plan, results_text};
use std::collections::BTreeMap;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

type Result<T> = std::result::Result<T, FolderError>;

/// An open results file of one sweep (or one shard of it).
pub struct ResultsFile<'p> {
    plan: &'p Plan,
    path: PathBuf,
    shard: (usize, usize),
    out: fs::File,
    done: BTreeMap<usize, String>,
    notes: Vec<String>,
    _lock: OutLock,
}

impl<'p> ResultsFile<'p> {
    /// Opens `path` for the runs of `shard` of `plan`, under the lock of
    /// its folder (`holder` names this writer for a second one). A new file
    /// gets the header; an existing one is refused unless `resume`, when its
    /// valid rows are kept (the file rewritten with them only, atomically)
    /// and the others dropped, which [`notes`](Self::notes) says.
    pub fn open(
        plan: &'p Plan,
        path: &Path,
        shard: (usize, usize),
        resume: bool,
        holder: &str,
    ) -> Result<Self> {
        let dir = crate::atomic::parent_of(path);
        let lock = OutLock::acquire(dir, &file_name_of(path)?, holder)?;
        let mut notes = lock.notes().to_vec();
        let header = plan.header();
        let done = if path.exists() {
            if !resume {
                return Err(FolderError::ResultsExist {
                    path: path.to_path_buf(),
                });
            }
            let checked = read_checked(plan, path, shard)?;
            if !checked.invalid.is_empty() || checked.partial_tail {
                notes.push(format!(
                    "resume: {} valid rows kept; {} invalid rows dropped and rerun{}{}",
                    checked.rows.len(),
                    checked.invalid.len(),
                    if checked.invalid.is_empty() {
                        String::new()
                    } else {
                        format!(" ({})", checked.describe_invalid())
                    },
                    if checked.partial_tail {
                        "; an unfinished last line dropped"
                    } else {
                        ""
                    }
                ));
            }
            // Valid rows are never lost: the old file is replaced whole.
            write_atomic(path, results_text(&header, &checked.rows).as_bytes())?;
            checked.rows
        } else {
            write_atomic(path, format!("{header}\n").as_bytes())?;
            BTreeMap::new()
        };
        let out = fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|e| FolderError::io("open to append", path, e))?;
        Ok(Self {
            plan,
            path: path.to_path_buf(),
            shard,
            out,
            done,
            notes,
            _lock: lock,
        })
    }

    /// What opening repaired or dropped, one sentence each, for the caller
    /// to show as warnings.
    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    /// The rows kept from an earlier run of this file, by run index.
    pub fn done(&self) -> &BTreeMap<usize, String> {
        &self.done
    }

    /// The runs of the shard that the file does not hold yet, in order.
    pub fn pending(&self) -> Vec<usize> {
        self.plan
            .shard_runs(self.shard)
            .filter(|i| !self.done.contains_key(i))
            .collect()
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends one finished row (without its newline), in one write.
    pub fn append(&mut self, row: &str) -> Result<()> {
        let mut line = String::with_capacity(row.len() + 1);
        line.push_str(row);
        line.push('\n');
        self.out
            .write_all(line.as_bytes())
            .map_err(|e| FolderError::io("append to", &self.path, e))
    }

    /// Rewrites the file in run order (atomically), so that its bytes do not
    /// depend on the thread count or on interruptions; returns every row.
    /// Rows that fail the plan's check are a bug of the writer, reported.
    pub fn finish(self) -> Result<BTreeMap<usize, String>> {
        drop(self.out);
        let checked = read_checked(self.plan, &self.path, self.shard)?;
        if !checked.invalid.is_empty() || checked.partial_tail {
            return Err(FolderError::InvalidRows {
                path: self.path,
                count: checked.invalid.len(),
                detail: checked.describe_invalid(),
            });
        }
        write_atomic(
            &self.path,
            results_text(&self.plan.header(), &checked.rows).as_bytes(),
        )?;
        Ok(checked.rows)
    }
}

/// Reads and checks an existing results file (read only), bounded by the
/// output limit.
pub fn read_checked(plan: &Plan, path: &Path, shard: (usize, usize)) -> Result<CheckedResults> {
    let text = Limits::default().read_output_file(path)?.text;
    Ok(plan.check_results(&path.display().to_string(), &text, shard)?)
}
