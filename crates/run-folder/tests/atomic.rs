//! The output discipline: whole or nothing, one writer, repairs of killed runs.

#![allow(clippy::unwrap_used, clippy::panic)]

use run_folder::{AtomicDir, FolderError, OutLock, write_atomic};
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
    fs::create_dir_all(&target).unwrap();
    fs::write(target.join("old.txt"), "previous").unwrap();
    {
        let w = AtomicDir::new(&target, "test").unwrap();
        w.write("new.txt", b"half").unwrap();
        // Dropped unfinished: the previous folder is untouched, nothing left.
    }
    assert_eq!(listing(&target), ["old.txt"]);
    assert_eq!(listing(&d), [".run.lock", "run"]);
    let w = AtomicDir::new(&target, "test").unwrap();
    w.write("new.txt", b"whole").unwrap();
    assert_eq!(w.commit().unwrap(), target);
    assert_eq!(listing(&target), ["new.txt"]);
    assert_eq!(listing(&d), [".run.lock", "run"]);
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
