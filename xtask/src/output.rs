//! The output discipline of every command (docs/guarantees.md): files and
//! folders written whole or not at all under the writers' lock, from the
//! `run-folder` crate; here the commands' side of it: who holds the lock
//! (the command line), and the repairs of killed runs shown as warnings.

use anyhow::Result;
use run_folder::{AtomicDir, OutLock, OutputKind};
use std::path::Path;

pub use run_folder::write_atomic;

/// Reads a config, pattern, experiment or trace file, bounded: regular
/// files only, at most 16 MB (see [`gastric_mill::limits::read_bounded`]).
pub fn read_text(path: &Path) -> Result<String> {
    Ok(gastric_mill::geometry::read_source(path)?.text)
}

/// Reads a file the commands wrote (a trajectory, a results file), bounded
/// by the output limit (see [`gastric_mill::limits::Limits::read_output_file`]).
pub fn read_output(path: &Path, limits: &gastric_mill::limits::Limits) -> Result<String> {
    Ok(limits.read_output_file(path)?.text)
}

/// Creates a folder and its parents, naming it in the error.
pub fn create_dir(dir: &Path) -> Result<()> {
    Ok(run_folder::atomic::create_dir(dir)?)
}

/// This command, as the lock file names it for a second writer.
pub fn holder() -> String {
    let args: Vec<String> = std::env::args().skip(1).collect();
    format!("`cargo xtask {}`", args.join(" "))
}

/// Shows what taking a lock repaired (left by killed runs).
pub fn warn(notes: &[String]) {
    for n in notes {
        eprintln!("warning: {n}");
    }
}

/// Locks the whole folder `dir` for this command.
pub fn lock_folder(dir: &Path) -> Result<OutLock> {
    let l = OutLock::folder(dir, &holder())?;
    warn(l.notes());
    Ok(l)
}

/// Starts writing the folder `target` of `kind` atomically, under the lock
/// of the folder that holds it (see [`AtomicDir`]), before any work:
/// refuses a target this command may not replace, or one that holds any of
/// `inputs`.
pub fn atomic_dir(target: &Path, kind: OutputKind, inputs: &[&Path]) -> Result<AtomicDir<'static>> {
    run_folder::check_inputs_outside(target, inputs)?;
    let d = AtomicDir::new(target, kind, &holder())?;
    warn(d.notes());
    Ok(d)
}

/// A CSV text from a header and rows of numbers.
pub fn csv(columns: &[&str], rows: impl IntoIterator<Item = impl AsRef<[f64]>>) -> String {
    let rows: Vec<_> = rows.into_iter().collect();
    csv_table::write(columns, rows.iter().map(|r| r.as_ref().iter().copied()))
}

static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Whether Ctrl-C was pressed since [`catch_ctrl_c`].
pub fn interrupted() -> bool {
    INTERRUPTED.load(std::sync::atomic::Ordering::Relaxed)
}

/// Ctrl-C (SIGINT) asks a run to stop at its next row, so that its
/// temporary folder is removed rather than left for the next command (and
/// an inference at its next stage, its checkpoint kept); a second Ctrl-C
/// ends the process at once.
pub fn catch_ctrl_c() {
    let _ = ctrlc::set_handler(|| {
        if INTERRUPTED.swap(true, std::sync::atomic::Ordering::Relaxed) {
            std::process::exit(130);
        }
    });
}
