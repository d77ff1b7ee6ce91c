//! One inference run by several processes at once (a cluster's tasks), as
//! a sweep is sharded: every process runs the same seeded method, so every
//! one proposes the same batches; each simulates its share of a batch
//! (the points `k` with `k % count == index`), writes their numbers to a
//! folder all of them see, and reads the others' from it. So every process
//! holds the whole batch, to the bit, and goes on exactly as one process
//! alone would: the result is the unsharded one.
//!
//! A batch's files are named by a hash of the inference's fingerprint and
//! the batch's points and bounds, so a file can only be read for the batch
//! it was written for; a process that restarts (from the checkpoint) finds
//! its earlier results there and runs only what is missing. All the shards
//! must run at the same time (one job of `count` tasks, `srun`; not an
//! array throttled below its size): a shard waits for the others' results
//! at most `timeout`, then stops with an error that names the missing one.

use crate::MillInferError;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Most shards of one inference.
pub const MAX_SHARDS: usize = 4096;

/// This process's part of a sharded inference.
#[derive(Debug, Clone, PartialEq)]
pub struct Shard {
    /// Which shard this is, `0..count`; shard 0 writes the checkpoints and
    /// the results.
    pub index: usize,
    /// How many shards run the inference.
    pub count: usize,
    /// The folder the shards exchange their results in (shared by all).
    pub dir: PathBuf,
    /// How long to wait for another shard's results.
    pub timeout: Duration,
}

/// The first line of a result file.
const HEADER: &str = "# gastric-mill inference shard results";

impl Shard {
    /// Shard `index` of `count` (`--shard I/N`), exchanging in `dir`.
    pub fn new(
        index: usize,
        count: usize,
        dir: PathBuf,
        timeout: Duration,
    ) -> Result<Self, MillInferError> {
        if !(1..=MAX_SHARDS).contains(&count) || index >= count {
            return Err(MillInferError::Shard {
                why: format!(
                    "--shard {index}/{count}: I must lie in 0..N and N in 1..={MAX_SHARDS}"
                ),
            });
        }
        Ok(Self {
            index,
            count,
            dir,
            timeout,
        })
    }

    /// Whether this shard writes the checkpoints and the results.
    pub fn leads(&self) -> bool {
        self.index == 0
    }

    /// The numbers of the whole batch `points` (with `bounds`): this
    /// shard's by `run` (given the indices of its points, in order),
    /// the others' read from their files.
    pub fn evaluate(
        &self,
        fingerprint: &str,
        points: &[Vec<f64>],
        bounds: &[f64],
        run: impl FnOnce(&[usize]) -> Vec<f64>,
    ) -> Result<Vec<f64>, MillInferError> {
        let batch = self.dir.join(batch_id(fingerprint, points, bounds));
        let mine: Vec<usize> = self.points_of(self.index, points.len());
        let own = batch.join(file_name(self.index, self.count));
        let values = match read_results(&own, mine.len()) {
            Some(v) => v,
            None => {
                let v = run(&mine);
                write_atomic(&own, &results_text(&v)).map_err(|e| self.io(&own, &e))?;
                v
            }
        };
        let mut out = vec![f64::NAN; points.len()];
        for (&k, v) in mine.iter().zip(values) {
            out[k] = v;
        }
        for j in (0..self.count).filter(|&j| j != self.index) {
            let theirs = self.points_of(j, points.len());
            let file = batch.join(file_name(j, self.count));
            let values = self.wait_for(&file, theirs.len(), j)?;
            for (&k, v) in theirs.iter().zip(values) {
                out[k] = v;
            }
        }
        Ok(out)
    }

    /// The indices of shard `j`'s points in a batch of `n`.
    fn points_of(&self, j: usize, n: usize) -> Vec<usize> {
        (j..n).step_by(self.count).collect()
    }

    /// Shard `j`'s results in `file`, waited for up to the timeout.
    fn wait_for(&self, file: &Path, n: usize, j: usize) -> Result<Vec<f64>, MillInferError> {
        let start = Instant::now();
        let mut pause = Duration::from_millis(2);
        loop {
            if let Some(v) = read_results(file, n) {
                return Ok(v);
            }
            if start.elapsed() >= self.timeout {
                return Err(MillInferError::Shard {
                    why: format!(
                        "shard {j} of {} wrote no results to {} within {} s: is it running? All shards must run at the same time (one job of {} tasks)",
                        self.count,
                        file.display(),
                        self.timeout.as_secs_f64(),
                        self.count
                    ),
                });
            }
            std::thread::sleep(pause);
            pause = (pause * 2).min(Duration::from_millis(200));
        }
    }

    /// Marks this shard done and, for the leading shard, removes the
    /// exchange folder once every shard is (each has then read all it
    /// needs); the others' marks are waited for up to the timeout.
    pub fn finish(&self) -> Result<(), MillInferError> {
        let mark = |j: usize| self.dir.join(format!("done-{j}-of-{}", self.count));
        write_atomic(&mark(self.index), "done\n").map_err(|e| self.io(&mark(self.index), &e))?;
        if !self.leads() {
            return Ok(());
        }
        let start = Instant::now();
        while !(0..self.count).all(|j| mark(j).exists()) {
            if start.elapsed() >= self.timeout {
                return Err(MillInferError::Shard {
                    why: format!(
                        "not every shard finished within {} s; {} is left in place",
                        self.timeout.as_secs_f64(),
                        self.dir.display()
                    ),
                });
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        std::fs::remove_dir_all(&self.dir).map_err(|e| self.io(&self.dir, &e))
    }

    fn io(&self, path: &Path, e: &dyn std::fmt::Display) -> MillInferError {
        MillInferError::Shard {
            why: format!("{}: {e}", path.display()),
        }
    }
}

/// Writes `text` to `path` whole or not at all (a temporary file in the
/// same folder, renamed): another shard never reads half a file.
fn write_atomic(path: &Path, text: &str) -> std::io::Result<()> {
    use std::io::Write;
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let mut f = tempfile::NamedTempFile::new_in(dir)?;
    f.write_all(text.as_bytes())?;
    f.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// The folder name of a batch: a hash of what its numbers depend on.
fn batch_id(fingerprint: &str, points: &[Vec<f64>], bounds: &[f64]) -> String {
    use std::fmt::Write;
    let mut bits = String::with_capacity(17 * (points.len() * 8 + bounds.len()));
    for p in points {
        for v in p {
            let _ = write!(bits, "{:x},", v.to_bits());
        }
        bits.push(';');
    }
    for b in bounds {
        let _ = write!(bits, "{:x},", b.to_bits());
    }
    let h = mill_model::model::fnv1a(&[fingerprint, &points.len().to_string(), &bits]);
    format!("batch-{h:016x}")
}

fn file_name(index: usize, count: usize) -> String {
    format!("shard-{index}-of-{count}.txt")
}

/// A result file's text: the header, the count, one number per line
/// (Rust's shortest round-trip form, `NaN` and `inf` included).
fn results_text(values: &[f64]) -> String {
    use std::fmt::Write;
    let mut s = format!("{HEADER}\n{}\n", values.len());
    for v in values {
        let _ = writeln!(s, "{v}");
    }
    s
}

/// The `n` numbers of a result file, if it is there and whole.
fn read_results(file: &Path, n: usize) -> Option<Vec<f64>> {
    let text = std::fs::read_to_string(file).ok()?;
    let mut lines = text.lines();
    if lines.next()? != HEADER || lines.next()?.parse::<usize>().ok()? != n {
        return None;
    }
    let v: Vec<f64> = lines.map(|l| l.parse().ok()).collect::<Option<_>>()?;
    (v.len() == n).then_some(v)
}
