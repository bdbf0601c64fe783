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

/// Largest input file HomView reads whole (detections, annotations, results, images): 4 GiB.
/// Far beyond any real sequence's files; `/dev/zero` or a runaway file stops here, not in the
/// out-of-memory killer.
pub const MAX_INPUT_BYTES: u64 = 4 << 30;

/// Reads a whole regular file, naming it in the error. FIFOs, devices and sockets are refused
/// (a FIFO would hang the run, `/dev/zero` fill the memory), and so is a file over
/// [`MAX_INPUT_BYTES`].
pub(crate) fn read_bytes(path: &std::path::Path) -> Result<Vec<u8>, IoError> {
    use std::io::Read;
    let meta = std::fs::metadata(path).map_err(|e| IoError::file(path, e))?;
    if meta.is_dir() {
        return Err(IoError::invalid(path, "is a folder, expected a file"));
    }
    if !meta.is_file() {
        return Err(IoError::invalid(
            path,
            "not a regular file (a FIFO, device or socket): HomView reads inputs only from regular files",
        ));
    }
    if meta.len() > MAX_INPUT_BYTES {
        return Err(IoError::invalid(
            path,
            format!(
                "{} bytes: larger than the {} bytes HomView reads from one input file",
                meta.len(),
                MAX_INPUT_BYTES
            ),
        ));
    }
    let file = std::fs::File::open(path).map_err(|e| IoError::file(path, e))?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    // `take` bounds a file that grows while it is read.
    file.take(MAX_INPUT_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| IoError::file(path, e))?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(IoError::invalid(
            path,
            format!("grew past the {MAX_INPUT_BYTES} bytes HomView reads from one input file"),
        ));
    }
    Ok(bytes)
}

/// Reads a whole text file (a regular file, see [`read_bytes`]), naming it in the error; a
/// UTF-8 byte-order mark is dropped.
pub(crate) fn read_text(path: &std::path::Path) -> Result<String, IoError> {
    let bytes = read_bytes(path)?;
    let text = String::from_utf8(bytes).map_err(|e| {
        IoError::invalid(
            path,
            format!(
                "not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_string(),
        None => text,
    })
}
