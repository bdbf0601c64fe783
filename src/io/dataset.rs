//! Dataset layouts: a path given to `homview track` is one sequence folder, or a root holding
//! many — a MOTChallenge split (`<seq>/seqinfo.ini`), a VisDrone-MOT split (`sequences/<seq>/`,
//! `annotations/<seq>.txt`) or a UAVDT root (`M0101/img000001.jpg`, `GT/M0101_gt_whole.txt`).

use std::path::{Path, PathBuf};

use super::IoError;

/// How a dataset root is laid out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// One sequence folder (MOTChallenge, or a folder of numbered frames).
    Sequence,
    /// A folder of MOTChallenge sequence folders.
    MotSplit,
    /// VisDrone-MOT: `sequences/<seq>/` and `annotations/<seq>.txt`.
    Visdrone,
    /// UAVDT: `<seq>/img000001.jpg` and `GT/<seq>_gt_whole.txt`.
    Uavdt,
}

impl Layout {
    /// A short name for messages.
    pub fn name(&self) -> &'static str {
        match self {
            Layout::Sequence => "sequence",
            Layout::MotSplit => "MOTChallenge split",
            Layout::Visdrone => "VisDrone-MOT split",
            Layout::Uavdt => "UAVDT root",
        }
    }
}

fn has_images(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|rd| {
        rd.flatten().any(|e| {
            let p = e.path();
            p.is_file()
                && matches!(
                    p.extension()
                        .and_then(|x| x.to_str())
                        .map(str::to_lowercase)
                        .as_deref(),
                    Some("jpg" | "jpeg" | "png")
                )
        })
    })
}

fn is_sequence(dir: &Path) -> bool {
    dir.join("seqinfo.ini").is_file() || dir.join("img1").is_dir() || has_images(dir)
}

/// Visible subfolders of `dir`, sorted by name.
fn subfolders(dir: &Path) -> Result<Vec<PathBuf>, IoError> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| IoError::file(dir, e))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .filter(|p| {
            !p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with('.'))
        })
        .collect();
    v.sort();
    Ok(v)
}

/// The layout of `path` and the sequence folders it holds, sorted by name.
pub fn expand(path: &Path) -> Result<(Layout, Vec<PathBuf>), IoError> {
    if path.is_file() && super::video::is_video(path) {
        return Ok((Layout::Sequence, vec![path.to_path_buf()]));
    }
    if !path.is_dir() {
        return Err(IoError::invalid(
            path,
            "not a video file nor a folder (a sequence folder or a dataset root)",
        ));
    }
    if is_sequence(path) {
        return Ok((Layout::Sequence, vec![path.to_path_buf()]));
    }
    let vd = path.join("sequences");
    if vd.is_dir() {
        let seqs: Vec<PathBuf> = subfolders(&vd)?
            .into_iter()
            .filter(|p| is_sequence(p))
            .collect();
        return Ok((Layout::Visdrone, seqs));
    }
    let seqs: Vec<PathBuf> = subfolders(path)?
        .into_iter()
        .filter(|p| is_sequence(p))
        .collect();
    if seqs.is_empty() {
        return Err(IoError::invalid(
            path,
            "holds no sequences (expected seqinfo.ini, img1/, numbered frames, sequences/<seq>/ or <seq>/ folders)",
        ));
    }
    let layout = if path.join("GT").is_dir() {
        Layout::Uavdt
    } else {
        Layout::MotSplit
    };
    Ok((layout, seqs))
}

/// Which share of `items` (sorted) shard `index` of `count` takes: every `count`-th, from
/// position `index` (deterministic, so every machine of an array job agrees).
pub fn shard<T: Clone>(items: &[T], index: usize, count: usize) -> Vec<T> {
    items
        .iter()
        .enumerate()
        .filter(|(k, _)| count > 0 && k % count == index)
        .map(|(_, t)| t.clone())
        .collect()
}
