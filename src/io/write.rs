//! Writers. Every file is written to a temporary name beside its target and renamed into place,
//! so an interrupted run never leaves a partial file that looks complete.

use std::io::Write;
use std::path::Path;

use super::IoError;
use crate::detection::TrackRow;

/// The results file name `<name>.txt` for sequence `name`, which must be a plain file name:
/// not empty, no path separator, not `.` or `..`, no leading dot, no control character (a
/// sequence's name comes from its `seqinfo.ini`, which someone else wrote).
pub fn results_file_name(name: &str) -> Result<String, String> {
    let why = if name.is_empty() {
        Some("is empty")
    } else if name.contains(['/', '\\']) {
        Some("contains a path separator")
    } else if name.starts_with('.') {
        Some("starts with a dot")
    } else if name.chars().any(char::is_control) {
        Some("contains a control character")
    } else if name.len() > 200 {
        Some("is longer than 200 bytes")
    } else {
        None
    };
    match why {
        Some(w) => Err(format!(
            "sequence name {name:?} {w}: it must be a plain file name"
        )),
        None => Ok(format!("{name}.txt")),
    }
}

/// Whether process `pid` is running (Linux: /proc; elsewhere assumed running, so nothing of
/// another live process is ever removed).
pub fn process_alive(pid: u32) -> bool {
    let proc = Path::new("/proc");
    !proc.is_dir() || proc.join(pid.to_string()).exists()
}

/// The temporary name beside `path` that this process writes before renaming into place:
/// `.<name>.<pid>.tmp`, or `.<name>.<pid>.<suffix>` (`partial.mp4` for a video ffmpeg must
/// recognise by its extension). One name per process, so concurrent runs never share one.
pub fn temp_path(path: &Path, suffix: &str) -> std::path::PathBuf {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    dir.join(format!(".{name}.{}.{suffix}", std::process::id()))
}

/// Removes `.<name>.<pid>.<suffix>` files in `dir` left by killed HomView processes (this
/// naming is ours; a file of a live process is left alone).
pub fn remove_stale_temp_files_of(path: &Path, suffix: &str) {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if let Some(name) = path.file_name() {
        remove_stale(dir, &name.to_string_lossy(), suffix);
    }
}

fn remove_stale_temp_files(dir: &Path, name: &str) {
    remove_stale(dir, name, "tmp")
}

fn remove_stale(dir: &Path, name: &str, suffix: &str) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    let prefix = format!(".{name}.");
    for e in rd.flatten() {
        let file = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = file
            .strip_prefix(&prefix)
            .and_then(|r| r.strip_suffix(&format!(".{suffix}")))
            .and_then(|p| p.parse::<u32>().ok())
        else {
            continue;
        };
        if pid != std::process::id() && !process_alive(pid) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Writes `contents` to `path` through a temporary file and a rename; stale temporary files of
/// killed runs for the same target are removed.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<(), IoError> {
    write_atomic_as(path, contents, Replace::Yes)
}

/// Whether a write may replace a file that exists.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Replace {
    /// Replace it (`--force`).
    Yes,
    /// Fail if it exists when the new file is put in place, even if it appeared while the
    /// work ran (another run's results are never replaced silently).
    No,
}

/// As [`write_atomic`]; with [`Replace::No`] the temporary file is linked into place, which
/// fails when `path` exists (an exclusive create: no check-then-write race).
pub fn write_atomic_as(path: &Path, contents: &[u8], replace: Replace) -> Result<(), IoError> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| IoError::file(dir, e))?;
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()?;
        match replace {
            Replace::Yes => std::fs::rename(&tmp, path),
            Replace::No => std::fs::hard_link(&tmp, path).and_then(|()| std::fs::remove_file(&tmp)),
        }
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        if e.kind() == std::io::ErrorKind::AlreadyExists {
            return Err(IoError::invalid(
                path,
                "exists (it appeared while this run worked: another run?); left as it is \
                 (pass --force to replace results files)",
            ));
        }
        return Err(IoError::file(path, e));
    }
    remove_stale_temp_files(dir, &name);
    Ok(())
}

/// Every number of every row is finite (a results file never holds inf or NaN).
fn check_finite(path: &Path, rows: &[TrackRow]) -> Result<(), IoError> {
    for r in rows {
        let b = &r.bbox;
        if ![b.left, b.top, b.width, b.height, r.score as f64]
            .iter()
            .all(|v| v.is_finite())
        {
            return Err(IoError::invalid(
                path,
                format!(
                    "refusing to write a non-finite box for track {} in frame {}: {:?} score {}",
                    r.id, r.frame, b, r.score
                ),
            ));
        }
    }
    Ok(())
}

/// MOTChallenge results: `frame,id,left,top,width,height,score,-1,-1,-1`.
pub fn mot_results_text(rows: &[TrackRow]) -> String {
    let mut s = String::with_capacity(rows.len() * 40);
    for r in rows {
        push_row_start(&mut s, r);
        s.push_str(",-1,-1,-1\n");
    }
    s
}

/// `frame,id,left,top,width,height,score` of a row (numbers with at most two decimals).
fn push_row_start(s: &mut String, r: &TrackRow) {
    use std::fmt::Write;
    let _ = write!(s, "{},{}", r.frame, r.id);
    let b = &r.bbox;
    for v in [b.left, b.top, b.width, b.height, r.score as f64] {
        s.push(',');
        super::decimal::push_two_decimals(s, v);
    }
}

/// Writes MOTChallenge results (`frame,id,left,top,width,height,score,-1,-1,-1`) atomically (a temporary file, then a rename).
pub fn write_mot_results(path: &Path, rows: &[TrackRow]) -> Result<(), IoError> {
    write_mot_results_as(path, rows, Replace::Yes)
}

/// As [`write_mot_results`], replacing an existing file only with [`Replace::Yes`].
pub fn write_mot_results_as(
    path: &Path,
    rows: &[TrackRow],
    replace: Replace,
) -> Result<(), IoError> {
    check_finite(path, rows)?;
    write_atomic_as(path, mot_results_text(rows).as_bytes(), replace)
}

/// VisDrone-MOT results: `frame,id,left,top,width,height,score,category,-1,-1`.
pub fn write_visdrone_results(path: &Path, rows: &[TrackRow]) -> Result<(), IoError> {
    write_visdrone_results_as(path, rows, Replace::Yes)
}

/// As [`write_visdrone_results`], replacing an existing file only with [`Replace::Yes`].
pub fn write_visdrone_results_as(
    path: &Path,
    rows: &[TrackRow],
    replace: Replace,
) -> Result<(), IoError> {
    check_finite(path, rows)?;
    let mut s = String::with_capacity(rows.len() * 40);
    for r in rows {
        use std::fmt::Write;
        push_row_start(&mut s, r);
        let _ = writeln!(s, ",{},-1,-1", r.class);
    }
    write_atomic_as(path, s.as_bytes(), replace)
}
