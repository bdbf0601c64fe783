//! Sequence input and output: MOTChallenge folders, VisDrone-MOT and UAVDT annotations,
//! results writers and a prefetching frame decoder. Knows nothing of tracking.

pub mod dataset;
mod decimal;
pub mod det_stream;
pub mod detections;
mod error;
pub mod ffmpeg_log;
pub mod frames;
pub mod live;
pub mod mot;
pub mod pixels;
pub mod sequence;
pub mod uavdt;
pub mod video;
pub mod video_head;
pub mod visdrone;
pub mod write;

pub(crate) use error::read_text;
pub use error::{IoError, ParseError};
pub use frames::{FramePrefetcher, LoadedFrame};
pub use mot::{homography_txt, read_detections, read_gt, read_homography_txt, read_results, GtBox};
pub use pixels::RgbaPixels;
pub use sequence::{SeqInfo, Sequence};
pub use write::{
    results_file_name, temp_path, write_atomic, write_atomic_as, write_mot_results,
    write_mot_results_as, write_visdrone_results, write_visdrone_results_as, Replace,
};

/// Parses one comma-separated field; the error names file, line and field.
pub(crate) fn field<T: std::str::FromStr>(
    parts: &[&str],
    i: usize,
    name: &'static str,
    file: &std::path::Path,
    line: usize,
) -> Result<T, ParseError> {
    let raw = parts.get(i).ok_or_else(|| ParseError {
        file: file.to_path_buf(),
        line,
        field: name,
        message: format!(
            "missing (line has {} fields, need at least {})",
            parts.len(),
            i + 1
        ),
    })?;
    raw.trim().parse::<T>().map_err(|_| ParseError {
        file: file.to_path_buf(),
        line,
        field: name,
        message: format!("cannot parse {:?} as a number", raw.trim()),
    })
}

/// Splits a text file into (1-based line number, fields) for non-empty lines.
/// Accepts commas or whitespace as separators, as MOTChallenge tools do.
pub(crate) fn split_lines(text: &str) -> impl Iterator<Item = (usize, Vec<&str>)> {
    text.lines().enumerate().filter_map(|(i, l)| {
        let l = l.trim();
        if l.is_empty() || l.starts_with('#') {
            return None;
        }
        let parts: Vec<&str> = if l.contains(',') {
            l.split(',').map(str::trim).collect()
        } else {
            l.split_whitespace().collect()
        };
        Some((i + 1, parts))
    })
}
