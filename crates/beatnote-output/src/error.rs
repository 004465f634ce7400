//! The crate's error type.

use std::io;
use std::path::PathBuf;

/// Everything that can go wrong while writing or reading an output file.
///
/// Every message starts with the operation and the path it applied to, e.g.
/// `writing /out/depth.exr: No space left on device (os error 28)`.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A filesystem operation failed, or an encoder failed while streaming
    /// into the file (the encoder's error is wrapped in the [`io::Error`]).
    #[error("{op} {path}: {source}")]
    Io {
        /// What was being done, as a verb phrase ("writing", "syncing", ...).
        op: &'static str,
        /// The file or directory concerned.
        path: PathBuf,
        /// The underlying error.
        source: io::Error,
    },

    /// Moving the finished temporary file over the target failed.
    #[error("renaming {from} to {to}: {source}")]
    Rename {
        /// The temporary file (already removed again when this is returned).
        from: PathBuf,
        /// The target that was to be replaced; it is untouched.
        to: PathBuf,
        /// The underlying error.
        source: io::Error,
    },

    /// The EXR decoder rejected a file.
    #[error("reading {path}: {source}")]
    ExrRead {
        /// The file being read.
        path: PathBuf,
        /// The decoder's error.
        source: exr::error::Error,
    },

    /// The data handed to a writer is inconsistent (wrong buffer length,
    /// duplicate channel name, ...). Nothing was written.
    #[error("writing {path}: {reason}")]
    InvalidInput {
        /// The file that was not written.
        path: PathBuf,
        /// What is wrong with the input.
        reason: String,
    },
}

impl OutputError {
    pub(crate) fn invalid(path: &std::path::Path, reason: impl Into<String>) -> Self {
        Self::InvalidInput {
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }
}
