//! Atomic file replacement: write a temporary sibling, fsync, rename.

use std::ffi::OsString;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::OutputError;

/// Distinguishes temp files of concurrent writes within one process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Atomically creates or replaces the file at `path` with whatever `write`
/// produces.
///
/// * The parent directory is created if it does not exist.
/// * `write` receives a buffered writer on a fresh temporary file
///   `.<file name>.tmp-<pid>-<counter>` in the **same directory** as `path`
///   (so the final rename never crosses filesystems). The writer is
///   [`Write`](std::io::Write) + [`Seek`](std::io::Seek), which suits encoders that patch
///   offsets (EXR) as well as streaming ones (PNG); the raw [`File`] is
///   reachable through [`BufWriter::get_mut`].
/// * On success the data is flushed and `fsync`ed, the temp file is renamed
///   over `path`, and (on Unix) the directory is synced on a best-effort basis
///   so the rename itself is durable.
/// * On any error — including a panic inside `write` — the temp file is
///   removed and an existing file at `path` is left untouched.
///
/// Encoders whose errors are not [`io::Error`] can wrap them with
/// [`io::Error::other`]; the message ends up in the returned
/// [`OutputError::Io`] (`writing <path>: <message>`).
///
/// # Errors
///
/// [`OutputError::Io`] if creating the directory or temp file, the closure,
/// flushing or syncing fails; [`OutputError::Rename`] if the final rename
/// fails; [`OutputError::InvalidInput`] if `path` has no file name.
pub fn write_atomic<F>(path: impl AsRef<Path>, write: F) -> Result<(), OutputError>
where
    F: FnOnce(&mut BufWriter<File>) -> io::Result<()>,
{
    let mut file = AtomicFile::create(path)?;
    write(&mut file.writer).map_err(io_err("writing", &file.path))?;
    file.commit()
}

/// A file written in pieces and made visible atomically: the same temporary-sibling,
/// fsync and rename as [`write_atomic`], for writers that cannot produce the whole file
/// inside one closure (a render streaming its tiles). Dropped without
/// [`commit`](Self::commit), it removes the temporary file and leaves `path` untouched.
pub struct AtomicFile {
    writer: BufWriter<File>,
    guard: TempGuard,
    path: PathBuf,
    dir: PathBuf,
}

impl AtomicFile {
    pub fn create(path: impl AsRef<Path>) -> Result<Self, OutputError> {
        let path = path.as_ref();
        let Some(file_name) = path.file_name() else {
            return Err(OutputError::invalid(path, "the path does not name a file"));
        };
        let dir = match path.parent() {
            Some(dir) if !dir.as_os_str().is_empty() => dir,
            _ => Path::new("."),
        };
        fs::create_dir_all(dir).map_err(io_err("creating the parent directory of", path))?;
        let (file, temp) = create_temp(dir, file_name)?;
        Ok(Self {
            writer: BufWriter::new(file),
            guard: TempGuard(Some(temp)),
            path: path.to_path_buf(),
            dir: dir.to_path_buf(),
        })
    }

    /// The final path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn write_all(&mut self, bytes: &[u8]) -> Result<(), OutputError> {
        use std::io::Write;
        self.writer
            .write_all(bytes)
            .map_err(io_err("writing", &self.path))
    }

    /// Flushes, syncs, closes and renames over the final path.
    pub fn commit(self) -> Result<(), OutputError> {
        let Self {
            writer,
            mut guard,
            path,
            dir,
        } = self;
        let file = writer
            .into_inner()
            .map_err(|e| io_err("writing", &path)(e.into_error()))?;
        file.sync_all().map_err(io_err("syncing", &path))?;
        // Closed before the rename: Windows cannot rename an open file.
        drop(file);
        let temp = guard.path().to_path_buf();
        fs::rename(&temp, &path).map_err(|source| OutputError::Rename {
            from: temp,
            to: path.clone(),
            source,
        })?;
        guard.disarm();
        sync_dir(&dir);
        Ok(())
    }
}

/// Builds the `map_err` adapter for an I/O step on `path`.
fn io_err(op: &'static str, path: &Path) -> impl FnOnce(io::Error) -> OutputError {
    move |source| OutputError::Io {
        op,
        path: path.to_path_buf(),
        source,
    }
}

/// Creates `.<name>.tmp-<pid>-<n>` in `dir` with `create_new`, skipping names
/// left behind by a crashed process that happened to have the same pid.
fn create_temp(dir: &Path, file_name: &std::ffi::OsStr) -> Result<(File, PathBuf), OutputError> {
    const ATTEMPTS: usize = 64;
    let mut last_error = None;
    for _ in 0..ATTEMPTS {
        let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let mut name = OsString::from(".");
        name.push(file_name);
        name.push(format!(".tmp-{}-{n}", std::process::id()));
        let temp = dir.join(name);
        match OpenOptions::new().write(true).create_new(true).open(&temp) {
            Ok(file) => return Ok((file, temp)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => last_error = Some((e, temp)),
            Err(source) => {
                return Err(OutputError::Io {
                    op: "creating temporary file",
                    path: temp,
                    source,
                });
            }
        }
    }
    let (source, path) = last_error.expect("at least one attempt was made");
    Err(OutputError::Io {
        op: "creating temporary file",
        path,
        source,
    })
}

/// Makes a completed rename durable. Best effort: some filesystems refuse to
/// sync directories, and the data itself is already on disk.
fn sync_dir(dir: &Path) {
    #[cfg(unix)]
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    #[cfg(not(unix))]
    let _ = dir;
}

/// Removes the temporary file on drop unless disarmed.
struct TempGuard(Option<PathBuf>);

impl TempGuard {
    fn path(&self) -> &Path {
        self.0.as_deref().expect("guard is armed")
    }

    fn disarm(&mut self) {
        self.0 = None;
    }
}

impl Drop for TempGuard {
    fn drop(&mut self) {
        if let Some(path) = self.0.take() {
            let _ = fs::remove_file(path);
        }
    }
}

/// Converts an encoder error into the [`io::Error`] that
/// [`write_atomic`]'s closure returns, unwrapping plain I/O errors.
pub(crate) fn exr_to_io(error: exr::error::Error) -> io::Error {
    match error {
        exr::error::Error::Io(e) => e,
        other => io::Error::other(other),
    }
}
