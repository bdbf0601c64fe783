use std::path::PathBuf;

/// A malformed line in an input file.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
#[error("{}:{line}: field `{field}`: {message}", file.display())]
pub struct ParseError {
    /// The file.
    pub file: PathBuf,
    /// 1-based line number.
    pub line: usize,
    /// The field that failed.
    pub field: &'static str,
    /// What was wrong and what was expected.
    pub message: String,
}

/// Why reading or writing a file failed.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    #[error(transparent)]
    /// A malformed line (file, line, field).
    Parse(#[from] ParseError),
    #[error("{}: {error}", path.display())]
    /// The file could not be read or written.
    File {
        /// The file.
        path: PathBuf,
        /// The operating system's error (in the message, not chained as a source, so it is
        /// printed once).
        error: std::io::Error,
    },
    #[error("{}: cannot decode image: {message}", path.display())]
    /// An image could not be decoded.
    Image {
        /// The image file.
        path: PathBuf,
        /// The decoder's error.
        message: String,
    },
    #[error("{}: {message}", path.display())]
    /// A file or folder is not what was expected.
    Invalid {
        /// The file or folder.
        path: PathBuf,
        /// What is wrong and what was expected.
        message: String,
    },
}

impl IoError {
    /// The file at `path` could not be read or written.
    pub fn file(path: &std::path::Path, error: std::io::Error) -> Self {
        IoError::File {
            path: path.to_path_buf(),
            error,
        }
    }
    /// The file or folder at `path` is not what was expected.
    pub fn invalid(path: &std::path::Path, message: impl Into<String>) -> Self {
        IoError::Invalid {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

/// Reads a whole text file, naming it in the error; a UTF-8 byte-order mark is dropped.
pub(crate) fn read_text(path: &std::path::Path) -> Result<String, IoError> {
    let text = std::fs::read_to_string(path).map_err(|e| IoError::file(path, e))?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_string(),
        None => text,
    })
}
