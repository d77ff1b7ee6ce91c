//! The output discipline: whole or nothing, one writer, repairs of killed runs.

#![allow(clippy::unwrap_used, clippy::panic)]

use run_folder::{AtomicDir, FolderError, MARKER, OutLock, OutputKind, write_atomic};
use std::fs;
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("run-folder-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

fn listing(d: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_file_is_replaced_whole_and_leaves_no_temporary() {
    let d = scratch("file");
    let f = d.join("a.txt");
    write_atomic(&f, b"first").unwrap();
    write_atomic(&f, b"second").unwrap();
    assert_eq!(fs::read(&f).unwrap(), b"second");
    assert_eq!(listing(&d), ["a.txt"]);
    // A path without a name is refused, naming it.
    let e = write_atomic(std::path::Path::new("/"), b"x").unwrap_err();
    assert!(e.to_string().contains("does not name"), "{e}");
    fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_folder_appears_only_when_committed() {
    let d = scratch("dir");
    let target = d.join("run");
    {
        let w = AtomicDir::new(&target, OutputKind::Run, "test").unwrap();
        w.write("run.json", b"first").unwrap();
        w.commit().unwrap();
    }
    assert_eq!(listing(&target), [MARKER, "run.json"]);
    {
        let w = AtomicDir::new(&target, OutputKind::Run, "test").unwrap();
        w.write("new.txt", b"half").unwrap();
        // Dropped unfinished: the previous folder is untouched, nothing left.
    }
    assert_eq!(listing(&target), [MARKER, "run.json"]);
    assert_eq!(listing(&d), [".gastric-mill.lock", "run"]);
    let w = AtomicDir::new(&target, OutputKind::Run, "test").unwrap();
    w.write("new.txt", b"whole").unwrap();
    assert_eq!(w.commit().unwrap(), target);
    assert_eq!(listing(&target), [MARKER, "new.txt"]);
    assert_eq!(listing(&d), [".gastric-mill.lock", "run"]);
    fs::remove_dir_all(&d).unwrap();
}

/// Everything under `d`, path and bytes, to prove nothing changed.
fn tree(d: &std::path::Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![d.to_path_buf()];
    while let Some(p) = stack.pop() {
        for e in fs::read_dir(&p).unwrap() {
            let e = e.unwrap().path();
            if e.is_dir() && !e.is_symlink() {
                stack.push(e);
            } else {
                out.push((e.clone(), fs::read(&e).unwrap_or_default()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn only_a_folder_this_project_wrote_as_that_kind_is_ever_replaced() {
    let d = scratch("policy");
    // A user's folder with a subfolder, a user's file, a link to a user's
    // folder, another kind's output, a folder holding our files and theirs.
    fs::create_dir_all(d.join("user/sub")).unwrap();
    fs::write(d.join("user/sub/trace.csv"), "t,f\n").unwrap();
    fs::write(d.join("user/manifest.toml"), "x = 1\n").unwrap();
    fs::write(d.join("file"), "mine").unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(d.join("user"), d.join("link")).unwrap();
    let fit = d.join("fit");
    let w = AtomicDir::new(&fit, OutputKind::Fit, "test").unwrap();
    w.write("fit.json", b"{}").unwrap();
    w.commit().unwrap();
    fs::create_dir_all(d.join("mixed")).unwrap();
    fs::write(d.join("mixed/run.json"), "{}").unwrap();
    fs::write(d.join("mixed/notes.txt"), "mine").unwrap();
    let before = tree(&d);
    for (name, says) in [
        ("user", "did not write (it holds manifest.toml, sub)"),
        ("file", "is a file"),
        ("link", "is a link"),
        ("fit", "another command's output (fit-gm1)"),
        ("mixed", "did not write (it holds notes.txt)"),
    ] {
        if name == "link" && !cfg!(unix) {
            continue;
        }
        let Err(e) = AtomicDir::new(&d.join(name), OutputKind::Run, "test") else {
            panic!("{name} was accepted")
        };
        assert!(matches!(e, FolderError::NotOurs { .. }), "{e}");
        let msg = e.to_string();
        assert!(
            msg.contains(says) && msg.contains("nothing was changed"),
            "{msg}"
        );
    }
    assert_eq!(tree(&d), before, "a refused target was changed");
    // An empty folder, and an earlier version's run folder (no marker, only
    // a run folder's files), are replaced.
    fs::create_dir_all(d.join("empty")).unwrap();
    fs::create_dir_all(d.join("old")).unwrap();
    fs::write(d.join("old/run.json"), "{}").unwrap();
    fs::write(d.join("old/trajectory.csv"), "t\n").unwrap();
    for name in ["empty", "old"] {
        let w = AtomicDir::new(&d.join(name), OutputKind::Run, "test").unwrap();
        w.commit().unwrap();
        assert_eq!(listing(&d.join(name)), [MARKER]);
    }
    fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_target_that_turns_foreign_during_the_work_is_not_replaced_at_the_commit() {
    let d = scratch("late");
    let target = d.join("run");
    let w = AtomicDir::new(&target, OutputKind::Run, "test").unwrap();
    fs::create_dir_all(&target).unwrap();
    fs::write(target.join("mine.txt"), "user data").unwrap();
    assert!(matches!(w.commit(), Err(FolderError::NotOurs { .. })));
    assert_eq!(
        fs::read_to_string(target.join("mine.txt")).unwrap(),
        "user data"
    );
    assert_eq!(listing(&d), [".gastric-mill.lock", "run"]);
    fs::remove_dir_all(&d).unwrap();
}

#[test]
fn an_input_inside_the_target_is_refused_by_its_real_path() {
    let d = scratch("inputs");
    let target = d.join("fit");
    let w = AtomicDir::new(&target, OutputKind::Fit, "test").unwrap();
    w.write("fit.json", b"{}").unwrap();
    w.commit().unwrap();
    fs::write(target.join("manifest.toml"), "x = 1").unwrap();
    // Named through `..`: still the same file.
    let input = d.join("other/../fit/manifest.toml");
    fs::create_dir_all(d.join("other")).unwrap();
    let e = run_folder::check_inputs_outside(&target, &[&d.join("elsewhere"), &input]).unwrap_err();
    assert!(matches!(e, FolderError::InputInside { .. }), "{e}");
    run_folder::check_inputs_outside(&target, &[&d.join("other")]).unwrap();
    fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_folder_written_under_the_callers_lock_needs_that_folders_lock() {
    let d = scratch("under");
    fs::create_dir_all(d.join("a")).unwrap();
    let lock = OutLock::folder(&d.join("a"), "test").unwrap();
    let e = AtomicDir::under(&lock, &d.join("run"), OutputKind::Run)
        .err()
        .unwrap();
    assert!(matches!(e, FolderError::WrongLock { .. }), "{e}");
    AtomicDir::under(&lock, &d.join("a/run"), OutputKind::Run)
        .unwrap()
        .commit()
        .unwrap();
    // While the caller holds it, nobody else writes a folder there.
    assert!(matches!(
        AtomicDir::new(&d.join("a/other"), OutputKind::Run, "second"),
        Err(FolderError::Busy { .. })
    ));
    fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_second_writer_is_refused_naming_the_holder() {
    let d = scratch("busy");
    let _first = OutLock::folder(&d, "the first writer").unwrap();
    let Err(e) = OutLock::folder(&d, "the second writer") else {
        panic!("a second writer got the lock")
    };
    assert!(matches!(e, FolderError::Busy { .. }), "{e}");
    let msg = e.to_string();
    assert!(msg.contains("the first writer"), "{msg}");
    assert!(
        msg.contains(&format!("pid {}", std::process::id())),
        "{msg}"
    );
    drop(_first);
    OutLock::folder(&d, "the second writer").unwrap();
    fs::remove_dir_all(&d).unwrap();
}

#[test]
fn what_a_killed_writer_left_is_repaired_and_said() {
    let d = scratch("stale");
    // A pid that cannot be running (above the kernel's pid_max).
    let dead = 4_194_305u32 + 7;
    fs::create_dir_all(d.join(format!(".run.tmp-{dead}-abc"))).unwrap();
    fs::create_dir_all(d.join(format!(".prev.old-{dead}-abc"))).unwrap();
    fs::write(d.join(format!(".prev.old-{dead}-abc/x.txt")), "kept").unwrap();
    let lock = OutLock::folder(&d, "test").unwrap();
    let notes = lock.notes().join("\n");
    assert!(
        notes.contains("removed") && notes.contains(".run.tmp-"),
        "{notes}"
    );
    assert!(
        notes.contains("put back") && notes.contains("prev"),
        "{notes}"
    );
    assert_eq!(fs::read_to_string(d.join("prev/x.txt")).unwrap(), "kept");
    assert_eq!(listing(&d), [".gastric-mill.lock", "prev"]);
    fs::remove_dir_all(&d).unwrap();
}
