//! Writers. Every file is written to a temporary name beside its target and renamed into place,
//! so an interrupted run never leaves a partial file that looks complete.

use std::io::Write;
use std::path::Path;

use crate::detection::TrackRow;
use super::IoError;

/// Writes `contents` to `path` through a temporary file and a rename.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<(), IoError> {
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
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(IoError::file(path, e));
    }
    Ok(())
}

fn fmt_num(x: f64) -> String {
    // Two decimals are below a pixel's hundredth and keep files small; drop trailing zeros.
    let s = format!("{x:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

/// MOTChallenge results: `frame,id,left,top,width,height,score,-1,-1,-1`.
pub fn mot_results_text(rows: &[TrackRow]) -> String {
    let mut s = String::with_capacity(rows.len() * 40);
    for r in rows {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},-1,-1,-1\n",
            r.frame,
            r.id,
            fmt_num(r.bbox.left),
            fmt_num(r.bbox.top),
            fmt_num(r.bbox.width),
            fmt_num(r.bbox.height),
            fmt_num(r.score as f64)
        ));
    }
    s
}

/// Writes MOTChallenge results (`frame,id,left,top,width,height,score,-1,-1,-1`) atomically (a temporary file, then a rename).
pub fn write_mot_results(path: &Path, rows: &[TrackRow]) -> Result<(), IoError> {
    write_atomic(path, mot_results_text(rows).as_bytes())
}

/// VisDrone-MOT results: `frame,id,left,top,width,height,score,category,-1,-1`.
pub fn write_visdrone_results(path: &Path, rows: &[TrackRow]) -> Result<(), IoError> {
    let mut s = String::with_capacity(rows.len() * 40);
    for r in rows {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},-1,-1\n",
            r.frame,
            r.id,
            fmt_num(r.bbox.left),
            fmt_num(r.bbox.top),
            fmt_num(r.bbox.width),
            fmt_num(r.bbox.height),
            fmt_num(r.score as f64),
            r.class
        ));
    }
    write_atomic(path, s.as_bytes())
}
