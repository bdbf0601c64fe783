//! The library's one error type: every fallible public function returns [`Result`].

use crate::gpu::GpuError;
use crate::io::IoError;

/// Why a HomView call failed.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading or writing a file failed, or a file is malformed (names file, line and field).
    #[error(transparent)]
    Io(#[from] IoError),
    /// The GPU failed, or no adapter was found.
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// A setting is unknown or has a bad value.
    #[error("{0}")]
    Config(String),
    /// Input handed to the library is unusable (wrong frame size, frames out of order, ...).
    #[error("{0}")]
    Input(String),
}

/// `Result` with HomView's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
