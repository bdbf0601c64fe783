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

/// The fields of one line, kept inline up to [`INLINE_FIELDS`] (a detections file has millions
/// of lines: no allocation per line), on the heap beyond; reads as a slice of fields.
pub(crate) enum Fields<'a> {
    /// The first `.1` entries are the fields.
    Inline([&'a str; INLINE_FIELDS], usize),
    /// A line with more fields than fit inline.
    Heap(Vec<&'a str>),
}

/// Fields kept inline (every MOTChallenge, VisDrone and UAVDT line has 10 or fewer).
pub(crate) const INLINE_FIELDS: usize = 12;

impl<'a> Fields<'a> {
    fn collect(parts: impl Iterator<Item = &'a str>) -> Self {
        let mut inline = [""; INLINE_FIELDS];
        let mut parts = parts;
        for n in 0..INLINE_FIELDS {
            match parts.next() {
                Some(p) => inline[n] = p,
                None => return Fields::Inline(inline, n),
            }
        }
        match parts.next() {
            None => Fields::Inline(inline, INLINE_FIELDS),
            Some(p) => {
                let mut all = inline.to_vec();
                all.push(p);
                all.extend(parts);
                Fields::Heap(all)
            }
        }
    }
}

impl<'a> std::ops::Deref for Fields<'a> {
    type Target = [&'a str];
    fn deref(&self) -> &[&'a str] {
        match self {
            Fields::Inline(f, n) => &f[..*n],
            Fields::Heap(v) => v,
        }
    }
}

/// Splits a text file into (1-based line number, fields) for non-empty lines.
/// Accepts commas or whitespace as separators, as MOTChallenge tools do.
pub(crate) fn split_lines(text: &str) -> impl Iterator<Item = (usize, Fields<'_>)> {
    text.lines().enumerate().filter_map(|(i, l)| {
        let l = l.trim();
        if l.is_empty() || l.starts_with('#') {
            return None;
        }
        let parts = if l.contains(',') {
            Fields::collect(l.split(',').map(str::trim))
        } else {
            Fields::collect(l.split_whitespace())
        };
        Some((i + 1, parts))
    })
}

#[cfg(test)]
mod tests {
    use super::{split_lines, INLINE_FIELDS};

    /// The splitting as it was written with a vector per line.
    fn reference(text: &str) -> Vec<(usize, Vec<&str>)> {
        text.lines()
            .enumerate()
            .filter_map(|(i, l)| {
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
            .collect()
    }

    #[test]
    fn lines_split_into_the_same_fields_inline_and_beyond() {
        // Lines of 1 to 30 fields (inline and on the heap), comma- or space-separated, with
        // blank fields, padding, blank lines and comments, from a xorshift generator.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move |n: u64| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state % n
        };
        let mut text = String::new();
        let mut longest = 0;
        for _ in 0..500 {
            match next(10) {
                0 => text.push('\n'),
                1 => text.push_str("# a comment, with commas\n"),
                _ => {
                    let n = 1 + next(30) as usize;
                    longest = longest.max(n);
                    let sep = if next(2) == 0 { "," } else { " \t" };
                    let fields: Vec<String> = (0..n)
                        .map(|k| match next(4) {
                            0 if sep == "," => String::new(),
                            1 => format!(" {k}.5 "),
                            _ => format!("{}", next(1000)),
                        })
                        .collect();
                    text.push_str(&format!("  {}\n", fields.join(sep)));
                }
            }
        }
        assert!(
            longest > INLINE_FIELDS,
            "some lines must go beyond the inline fields"
        );
        let got: Vec<(usize, Vec<&str>)> =
            split_lines(&text).map(|(i, f)| (i, f.to_vec())).collect();
        let want = reference(&text);
        assert!(want.len() > 300, "{} lines", want.len());
        assert_eq!(got, want);
    }
}
