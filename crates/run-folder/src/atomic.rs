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

fn file_name_of(path: &Path) -> Result<String> {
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
        Ok(Self { _file: file, notes })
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

/// An output folder written atomically: files go to a unique hidden
/// temporary folder beside the target (`.NAME.tmp-PID-RANDOM`), which
/// replaces the target only on [`AtomicDir::commit`]. Dropped without
/// commit, the temporary folder is removed and the target is untouched.
/// Holds the lock `.NAME.lock` beside the target from start to commit.
pub struct AtomicDir {
    tmp: tempfile::TempDir,
    target: PathBuf,
    lock: OutLock,
}

impl AtomicDir {
    /// Starts writing `target` (its name already checked by the caller).
    pub fn new(target: &Path, holder: &str) -> Result<Self> {
        let parent = parent_of(target);
        let name = file_name_of(target)?;
        let lock = OutLock::acquire(parent, &name, holder)?;
        let tmp = tempfile::Builder::new()
            .prefix(&temp_prefix(&name))
            .tempdir_in(parent)
            .map_err(|e| FolderError::io("create a temporary folder in", parent, e))?;
        Ok(Self {
            tmp,
            target: target.to_path_buf(),
            lock,
        })
    }

    /// The temporary folder, for streamed files.
    pub fn path(&self) -> &Path {
        self.tmp.path()
    }

    /// What taking the lock repaired (see [`OutLock::notes`]).
    pub fn notes(&self) -> &[String] {
        self.lock.notes()
    }

    /// Writes one whole file into the folder.
    pub fn write(&self, name: &str, contents: &[u8]) -> Result<()> {
        let p = self.path().join(name);
        fs::write(&p, contents).map_err(|e| FolderError::io("write", p, e))
    }

    /// Replaces the target with the finished folder. The previous target is
    /// moved aside first (`.NAME.old-...`) and removed after; a kill between
    /// the two renames leaves it there, and the next writer puts it back.
    pub fn commit(self) -> Result<PathBuf> {
        // The lock is held until the end of this function.
        let Self { tmp, target, lock } = self;
        let tmp = tmp.keep();
        let result = (|| -> Result<()> {
            if target.exists() {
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
