//! Atomic files and folders under the writers' lock.
//!
//! * A file is written under a unique temporary name beside its target and
//!   renamed over it when whole ([`write_atomic`]).
//! * A folder is written as a unique temporary folder beside its target and
//!   swapped in when whole ([`AtomicDir`]); dropped unfinished, it is removed.
//! * Whatever is written into is held under an exclusive lock ([`OutLock`],
//!   an OS file lock through fs4: released by the kernel when the process
//!   dies, so a killed run never leaves a stale lock); a second writer gets
//!   an error naming the folder and the holder.
//! * Temporary files and folders left by killed runs are removed (or, for a
//!   previous result moved aside, put back) by the next writer that takes
//!   the lock; each such repair is reported in [`OutLock::notes`].
//!
//! Names that come from configs are checked by
//! [`gastric_mill::config::check_name`] before they reach this module.

use crate::FolderError;
use std::fs;
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

type Result<T> = std::result::Result<T, FolderError>;

/// Creates a folder and its parents.
pub fn create_dir(dir: &Path) -> Result<()> {
    fs::create_dir_all(dir).map_err(|e| FolderError::io("create the folder", dir, e))
}

/// The folder that holds `path` (`.` for a bare name).
pub fn parent_of(path: &Path) -> &Path {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

pub(crate) fn file_name_of(path: &Path) -> Result<String> {
    match path.file_name() {
        Some(n) => Ok(n.to_string_lossy().into_owned()),
        None => Err(FolderError::NoName {
            path: path.to_path_buf(),
        }),
    }
}

/// The prefix of the temporary names of `name`'s writers: `.NAME.tmp-PID-`.
fn temp_prefix(name: &str) -> String {
    format!(".{name}.tmp-{}-", std::process::id())
}

/// Writes `contents` to `path` atomically: a unique temporary file beside
/// it, synced, then renamed over it. On any error the temporary file is
/// removed and `path` is as it was.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    let dir = parent_of(path);
    create_dir(dir)?;
    let name = file_name_of(path)?;
    let prefix = temp_prefix(&name);
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix);
    // tempfile's 0600 is for secrets; results are ordinary files.
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o644));
    let mut tmp = builder
        .tempfile_in(dir)
        .map_err(|e| FolderError::io("create a temporary file in", dir, e))?;
    tmp.write_all(contents)
        .and_then(|()| tmp.as_file().sync_all())
        .map_err(|cause| FolderError::Unchanged {
            path: path.to_path_buf(),
            cause,
        })?;
    tmp.persist(path)
        .map_err(|e| FolderError::io("rename into", path, e.error))?;
    Ok(())
}

/// An exclusive lock on what is written: the file `DIR/.KEY.lock`, locked
/// by the OS (fs4) for as long as this value lives. The lock file itself
/// stays (removing it would race with the next writer); it holds the
/// holder's pid and command for the message a second writer gets.
pub struct OutLock {
    _file: fs::File,
    dir: PathBuf,
    key: String,
    notes: Vec<String>,
}

impl OutLock {
    /// Takes the lock `dir/.key.lock` (creating `dir`), then cleans what
    /// killed writers of `key` left in `dir`. Fails at once, naming the
    /// folder and the holder, if another process holds it. `holder` says
    /// who this writer is (`cargo xtask simulate ...`), for that message.
    pub fn acquire(dir: &Path, key: &str, holder: &str) -> Result<Self> {
        create_dir(dir)?;
        let path = dir.join(format!(".{key}.lock"));
        let mut file = fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| FolderError::io("open the lock file", &path, e))?;
        match fs4::FileExt::try_lock(&file) {
            Ok(()) => {}
            Err(fs4::TryLockError::WouldBlock) => {
                let mut text = String::new();
                file.read_to_string(&mut text).ok();
                let text = text.trim();
                return Err(FolderError::Busy {
                    path: dir.join(key),
                    holder: if text.is_empty() {
                        "holder unknown".into()
                    } else {
                        text.into()
                    },
                });
            }
            Err(fs4::TryLockError::Error(e)) => {
                return Err(FolderError::io("lock", &path, e));
            }
        }
        let me = format!("pid {}: {holder}", std::process::id());
        // Best effort: the lock is what protects, this text only informs.
        let _ = file
            .set_len(0)
            .and_then(|()| file.rewind())
            .and_then(|()| file.write_all(me.as_bytes()));
        let notes = clean_stale(dir, if key == FOLDER_KEY { None } else { Some(key) });
        Ok(Self {
            _file: file,
            dir: dir.to_path_buf(),
            key: key.to_owned(),
            notes,
        })
    }

    /// Locks the whole folder `dir` (writers of several things into it).
    pub fn folder(dir: &Path, holder: &str) -> Result<Self> {
        Self::acquire(dir, FOLDER_KEY, holder)
    }

    /// What was repaired on taking the lock (left by killed writers), one
    /// sentence each, for the caller to show as warnings.
    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    /// Whether this is the lock of the whole folder `dir`.
    fn locks_folder(&self, dir: &Path) -> bool {
        self.key == FOLDER_KEY && same_place(&self.dir, dir)
    }
}

/// Whether two paths name the same folder (by canonical path; as given
/// when either cannot be resolved).
fn same_place(a: &Path, b: &Path) -> bool {
    match (fs::canonicalize(a), fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}

/// The lock key of a whole output folder.
const FOLDER_KEY: &str = "gastric-mill";

/// Under the lock: removes the temporary files and folders (`.NAME.tmp-*`)
/// of killed writers in `dir` (of `name` only, when given), and puts back a
/// previous result that a killed commit had moved aside (`.NAME.old-*`)
/// when nothing replaced it; says what it did.
fn clean_stale(dir: &Path, name: Option<&str>) -> Vec<String> {
    let mut notes = Vec::new();
    let Ok(entries) = fs::read_dir(dir) else {
        return notes;
    };
    for entry in entries.flatten() {
        let file_name = entry.file_name().to_string_lossy().into_owned();
        let Some(rest) = file_name.strip_prefix('.') else {
            continue;
        };
        let (target, kind) = if let Some(i) = rest.find(".tmp-") {
            (&rest[..i], "tmp")
        } else if let Some(i) = rest.find(".old-") {
            (&rest[..i], "old")
        } else {
            continue;
        };
        if name.is_some_and(|n| n != target) || writer_alive(rest) {
            continue;
        }
        let path = entry.path();
        let target_path = dir.join(target);
        if kind == "old" && !target_path.exists() {
            if fs::rename(&path, &target_path).is_ok() {
                notes.push(format!(
                    "put back {}, the previous result that a killed run had moved aside",
                    target_path.display()
                ));
            }
            continue;
        }
        let removed = if path.is_dir() {
            fs::remove_dir_all(&path)
        } else {
            fs::remove_file(&path)
        };
        if removed.is_ok() {
            notes.push(format!(
                "removed {}, left unfinished by a run that was killed",
                path.display()
            ));
        }
    }
    notes
}

/// Whether the process that made a temporary name (`NAME.tmp-PID-...`)
/// still runs; where that cannot be told (no /proc), assume it does unless
/// it is this process.
fn writer_alive(name: &str) -> bool {
    let pid = name
        .split_once(".tmp-")
        .or_else(|| name.split_once(".old-"))
        .and_then(|(_, rest)| rest.split('-').next())
        .and_then(|p| p.parse::<u32>().ok());
    match pid {
        Some(p) if p == std::process::id() => false,
        Some(p) if Path::new("/proc/self").exists() => Path::new(&format!("/proc/{p}")).exists(),
        _ => true,
    }
}

/// The kinds of folder this project writes, and so may replace. Each such
/// folder carries the marker file [`MARKER`] naming its kind and the
/// version that wrote it; a folder without it (a user's, or one of another
/// kind) is never replaced (docs/guarantees.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputKind {
    /// A run folder (`simulate`, Python's `Run.save`).
    Run,
    /// A fit folder (`fit-gm1`).
    Fit,
    /// An isometric protocol's folder (`isometric` with a `[protocol]`).
    Protocol,
    /// The muscles' actions (`actions`: each muscle stimulated alone).
    Actions,
    /// An inference's results (`infer`).
    Inference,
}

/// The marker file of a folder this project wrote.
pub const MARKER: &str = ".gastric-mill-output";

impl OutputKind {
    /// The kind's name in the marker.
    pub fn name(self) -> &'static str {
        match self {
            Self::Run => "run",
            Self::Fit => "fit-gm1",
            Self::Protocol => "isometric-protocol",
            Self::Actions => "actions",
            Self::Inference => "inference",
        }
    }

    /// What the kind is, for messages.
    fn what(self) -> &'static str {
        match self {
            Self::Run => "run folders (of simulate or Run.save)",
            Self::Fit => "fit folders (of fit-gm1)",
            Self::Protocol => "isometric protocol folders (of isometric)",
            Self::Actions => "muscle action folders (of actions)",
            Self::Inference => "inference folders (of infer)",
        }
    }

    fn from_name(name: &str) -> Option<Self> {
        [
            Self::Run,
            Self::Fit,
            Self::Protocol,
            Self::Actions,
            Self::Inference,
        ]
        .into_iter()
        .find(|k| k.name() == name)
    }

    /// The files the kind's folders held before the marker existed, and the
    /// one without which such a folder is not recognised: an unmarked
    /// folder holding these files and nothing else is an earlier version's
    /// output of this kind, and may be replaced.
    fn unmarked_files(self) -> (&'static [&'static str], &'static str) {
        match self {
            Self::Run => (
                &[
                    "trajectory.csv",
                    "run.json",
                    "spikes.csv",
                    "network.csv",
                    "figure5.svg",
                    "cycles.svg",
                    "cusp-paths.svg",
                    "view.html",
                ],
                "run.json",
            ),
            Self::Fit => (
                &[
                    "report.txt",
                    "fit.json",
                    "fit.svg",
                    "gm1.toml",
                    "activation.toml",
                    "muscles.toml",
                ],
                "fit.json",
            ),
            Self::Protocol => (
                &["traces.csv", "peaks.csv", "protocol.svg", "protocol.toml"],
                "peaks.csv",
            ),
            // New with the marker: no earlier version wrote one unmarked, so
            // an unmarked folder is never replaced.
            Self::Actions | Self::Inference => (&[], ""),
        }
    }

    /// The marker's text.
    fn marker(self) -> String {
        format!(
            "# Written by gastric-mill as its `{}` output. The next command of this kind may\n\
             # replace this folder whole: to keep it, move it elsewhere.\n\
             kind = \"{}\"\nversion = \"{}\"\n",
            self.name(),
            self.name(),
            env!("CARGO_PKG_VERSION")
        )
    }
}

/// The kind a marker file names, if it is one.
fn marker_kind(dir: &Path) -> Option<std::result::Result<OutputKind, String>> {
    let text = read_small(&dir.join(MARKER))?;
    let kind = text.lines().find_map(|l| {
        let (k, v) = l.split_once('=')?;
        (k.trim() == "kind").then(|| v.trim().trim_matches('"').to_owned())
    })?;
    Some(OutputKind::from_name(&kind).ok_or(kind))
}

/// A small file's text (at most 4 kB, a regular file), or `None`.
fn read_small(path: &Path) -> Option<String> {
    let meta = fs::symlink_metadata(path).ok()?;
    if !meta.is_file() {
        return None;
    }
    let mut text = String::new();
    fs::File::open(path)
        .ok()?
        .take(4096)
        .read_to_string(&mut text)
        .ok()?;
    Some(text)
}

/// Refuses, before any work, to replace `target` with a folder of `kind`
/// unless nothing is there, or an empty folder, or a folder this project
/// wrote as that kind (its marker, or an earlier version's files and
/// nothing else). A user's file or folder, a link, or another command's
/// output is named in the error and left alone.
pub fn check_replaceable(target: &Path, kind: OutputKind) -> Result<()> {
    let refuse = |found: String| {
        Err(FolderError::NotOurs {
            path: target.to_path_buf(),
            found,
            kind: kind.what(),
        })
    };
    let meta = match fs::symlink_metadata(target) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(FolderError::io("look at", target, e)),
        Ok(m) => m,
    };
    if meta.file_type().is_symlink() {
        return refuse("is a link".into());
    }
    if !meta.is_dir() {
        return refuse("is a file".into());
    }
    match marker_kind(target) {
        Some(Ok(k)) if k == kind => return Ok(()),
        Some(Ok(k)) => return refuse(format!("is another command's output ({})", k.name())),
        Some(Err(other)) => return refuse(format!("is marked as a `{other}` output")),
        None => {}
    }
    let entries: Vec<(String, bool)> = fs::read_dir(target)
        .map_err(|e| FolderError::io("read the folder", target, e))?
        .flatten()
        .map(|e| {
            let is_file = e.file_type().is_ok_and(|t| t.is_file());
            (e.file_name().to_string_lossy().into_owned(), is_file)
        })
        .collect();
    if entries.is_empty() {
        return Ok(());
    }
    let (known, key) = kind.unmarked_files();
    let foreign: Vec<&str> = entries
        .iter()
        .filter(|(n, is_file)| !*is_file || !known.contains(&n.as_str()))
        .map(|(n, _)| n.as_str())
        .collect();
    if foreign.is_empty() && entries.iter().any(|(n, _)| n == key) {
        return Ok(());
    }
    let mut shown: Vec<&str> = if foreign.is_empty() {
        entries.iter().map(|(n, _)| n.as_str()).collect()
    } else {
        foreign
    };
    shown.sort_unstable();
    let more = shown.len().saturating_sub(4);
    shown.truncate(4);
    refuse(format!(
        "is a folder gastric-mill did not write (it holds {}{})",
        shown.join(", "),
        if more > 0 {
            format!(" and {more} more")
        } else {
            String::new()
        }
    ))
}

/// Refuses, before any work, an input that lies inside `target`, which
/// the command would replace (compared by canonical path, so links and
/// `..` do not hide it).
pub fn check_inputs_outside(target: &Path, inputs: &[&Path]) -> Result<()> {
    let Ok(t) = fs::canonicalize(target) else {
        return Ok(()); // nothing there yet: nothing inside it
    };
    for input in inputs {
        if let Ok(i) = fs::canonicalize(input) {
            if i.starts_with(&t) {
                return Err(FolderError::InputInside {
                    input: input.to_path_buf(),
                    target: target.to_path_buf(),
                });
            }
        }
    }
    Ok(())
}

/// Who holds the lock of the folder that holds an [`AtomicDir`]'s target.
enum Held<'a> {
    Own(OutLock),
    /// Borrowed for as long as the folder is written.
    Caller(std::marker::PhantomData<&'a OutLock>),
}

/// An output folder written atomically: files go to a unique hidden
/// temporary folder beside the target (`.NAME.tmp-PID-RANDOM`), which
/// replaces the target only on [`AtomicDir::commit`]. Dropped without
/// commit, the temporary folder is removed and the target is untouched.
///
/// One lock protocol for every writer: whatever is written in a folder is
/// written under that folder's lock (`.gastric-mill.lock`), taken here or
/// held by the caller ([`AtomicDir::under`]) from before any work to the
/// commit. Only a folder of the same [`OutputKind`] is ever replaced
/// ([`check_replaceable`], at the start and again at the commit).
pub struct AtomicDir<'a> {
    tmp: tempfile::TempDir,
    target: PathBuf,
    kind: OutputKind,
    lock: Held<'a>,
}

impl AtomicDir<'static> {
    /// Starts writing `target` (its name already checked by the caller),
    /// taking the lock of the folder that holds it.
    pub fn new(target: &Path, kind: OutputKind, holder: &str) -> Result<Self> {
        // Refused before anything is created (the lock file); checked
        // again under the lock.
        check_replaceable(target, kind)?;
        let lock = OutLock::folder(parent_of(target), holder)?;
        Self::start(target, kind, Held::Own(lock))
    }
}

impl<'a> AtomicDir<'a> {
    /// Starts writing `target` under `lock`, the caller's lock of the
    /// folder that holds it (a command writing several folders there).
    pub fn under(lock: &'a OutLock, target: &Path, kind: OutputKind) -> Result<Self> {
        let parent = parent_of(target);
        if !lock.locks_folder(parent) {
            return Err(FolderError::WrongLock {
                path: target.to_path_buf(),
                held: lock.dir.clone(),
            });
        }
        Self::start(target, kind, Held::Caller(std::marker::PhantomData))
    }

    fn start(target: &Path, kind: OutputKind, lock: Held<'a>) -> Result<Self> {
        let parent = parent_of(target);
        let name = file_name_of(target)?;
        check_replaceable(target, kind)?;
        let tmp = tempfile::Builder::new()
            .prefix(&temp_prefix(&name))
            .tempdir_in(parent)
            .map_err(|e| FolderError::io("create a temporary folder in", parent, e))?;
        let dir = Self {
            tmp,
            target: target.to_path_buf(),
            kind,
            lock,
        };
        dir.write(MARKER, kind.marker().as_bytes())?;
        Ok(dir)
    }

    /// Refuses any of `inputs` that lies inside the target (see
    /// [`check_inputs_outside`]); call before any work.
    pub fn check_inputs(&self, inputs: &[&Path]) -> Result<()> {
        check_inputs_outside(&self.target, inputs)
    }

    /// The temporary folder, for streamed files.
    pub fn path(&self) -> &Path {
        self.tmp.path()
    }

    /// What taking the lock repaired (see [`OutLock::notes`]); nothing when
    /// the caller holds the lock.
    pub fn notes(&self) -> &[String] {
        match &self.lock {
            Held::Own(l) => l.notes(),
            Held::Caller(_) => &[],
        }
    }

    /// Writes one whole file into the folder.
    pub fn write(&self, name: &str, contents: &[u8]) -> Result<()> {
        let p = self.path().join(name);
        fs::write(&p, contents).map_err(|e| FolderError::io("write", p, e))
    }

    /// Replaces the target with the finished folder, if the target is still
    /// one this kind may replace. The previous target is moved aside first
    /// (`.NAME.old-...`) and removed after; a kill between the two renames
    /// leaves it there, and the next writer puts it back.
    pub fn commit(self) -> Result<PathBuf> {
        // The lock is held until the end of this function.
        let Self {
            tmp,
            target,
            kind,
            lock,
        } = self;
        let tmp = tmp.keep();
        let result = (|| -> Result<()> {
            check_replaceable(&target, kind)?;
            if fs::symlink_metadata(&target).is_ok() {
                let tmp_name = file_name_of(&tmp)?;
                let old = tmp.with_file_name(tmp_name.replacen(".tmp-", ".old-", 1));
                fs::rename(&target, &old).map_err(|e| FolderError::io("move aside", &target, e))?;
                if let Err(e) = fs::rename(&tmp, &target) {
                    // Put the previous result back before reporting.
                    fs::rename(&old, &target).ok();
                    return Err(FolderError::io("rename into", &target, e));
                }
                fs::remove_dir_all(&old).ok();
            } else {
                fs::rename(&tmp, &target)
                    .map_err(|e| FolderError::io("rename into", &target, e))?;
            }
            Ok(())
        })();
        if result.is_err() {
            fs::remove_dir_all(&tmp).ok();
        }
        drop(lock);
        result.map(|()| target)
    }
}
