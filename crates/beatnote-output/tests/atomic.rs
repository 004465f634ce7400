//! `write_atomic`: replace-or-nothing semantics.

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use beatnote_output::{OutputError, write_atomic};

fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// A fresh directory holding one file, `name`, with `contents`; its path.
fn existing_file(name: &str, contents: &[u8]) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    fs::write(&path, contents).unwrap();
    (dir, path)
}

#[test]
fn failing_writer_leaves_target_and_no_temp_files() {
    let (dir, path) = existing_file("depth.exr", b"previous contents");

    let err = write_atomic(&path, |w| {
        w.write_all(&[0xAB; 100_000])?; // more than the buffer: reaches the file
        Err(io::Error::other("encoder gave up"))
    })
    .unwrap_err();

    assert!(
        matches!(err, OutputError::Io { op: "writing", .. }),
        "{err:?}"
    );
    assert_eq!(
        err.to_string(),
        format!("writing {}: encoder gave up", path.display())
    );
    assert_eq!(fs::read(&path).unwrap(), b"previous contents");
    assert_eq!(entries(dir.path()), ["depth.exr"]);
}

#[test]
fn panicking_writer_leaves_no_temp_files() {
    let (dir, path) = existing_file("p.png", b"old");
    let result = std::panic::catch_unwind(|| {
        let _ = write_atomic(&path, |w| {
            w.write_all(b"half")?;
            panic!("boom");
        });
    });
    assert!(result.is_err());
    assert_eq!(fs::read(&path).unwrap(), b"old");
    assert_eq!(entries(dir.path()), ["p.png"]);
}

#[test]
fn success_replaces_the_file() {
    let (dir, path) = existing_file("depth.exr", b"previous contents that are longer");

    write_atomic(&path, |w| w.write_all(b"new")).unwrap();

    assert_eq!(fs::read(&path).unwrap(), b"new");
    assert_eq!(entries(dir.path()), ["depth.exr"]);
}

#[test]
fn creates_missing_parent_directories() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a/b/c/out.bin");
    write_atomic(&path, |w| w.write_all(b"x")).unwrap();
    assert_eq!(fs::read(&path).unwrap(), b"x");
    assert_eq!(entries(&dir.path().join("a/b/c")), ["out.bin"]);
}

#[test]
fn many_writes_to_one_directory_do_not_collide() {
    let dir = tempfile::tempdir().unwrap();
    std::thread::scope(|s| {
        for t in 0..8 {
            let dir = dir.path();
            s.spawn(move || {
                for i in 0..10 {
                    let path = dir.join(format!("f{t}.bin"));
                    write_atomic(&path, |w| write!(w, "{t}-{i}")).unwrap();
                }
            });
        }
    });
    let names = entries(dir.path());
    assert_eq!(names.len(), 8, "{names:?}");
    assert_eq!(
        fs::read_to_string(dir.path().join("f3.bin")).unwrap(),
        "3-9"
    );
}

#[test]
fn unusable_paths_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    // The parent "directory" is a regular file.
    let blocker = dir.path().join("file");
    fs::write(&blocker, b"").unwrap();
    let err = write_atomic(blocker.join("x.png"), |w| w.write_all(b"x")).unwrap_err();
    assert!(
        err.to_string()
            .contains(&*blocker.join("x.png").to_string_lossy()),
        "{err}"
    );
    // A path with no file name.
    assert!(write_atomic(Path::new("/"), |_| Ok(())).is_err());
}
