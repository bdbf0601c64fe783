//! External embeddings (`--embeddings FILE`): one vector per detection from the user's own ReID
//! model, in a text file of lines `frame,left,top,width,height,v1,v2,...,vD` — the first five
//! fields as in that detection's `det.txt` line (matched to within 0.01 px), then the vector.
//! Every line must have the same D. Blank lines and `#` comments are skipped.

use std::collections::HashMap;
use std::path::Path;

use crate::io::{IoError, ParseError};

/// The vectors of one frame: (left, top, width, height, vector) per detection.
type FrameVectors = Vec<([f64; 4], Vec<f32>)>;

/// A user's own appearance embeddings, one vector per detection, looked up by frame and box.
#[derive(Debug)]
pub struct Embeddings {
    /// Length of every vector.
    pub dim: usize,
    /// frame -> (box, vector)
    by_frame: HashMap<u32, FrameVectors>,
}

/// Largest magnitude of an embedding value.
pub const MAX_VALUE: f32 = 1e6;

impl Embeddings {
    /// Reads text lines `frame,left,top,width,height,v1,...,vD` (all lines the same D).
    pub fn read(path: &Path) -> Result<Self, IoError> {
        let text = crate::io::read_text(path)?;
        let mut by_frame: HashMap<u32, FrameVectors> = HashMap::new();
        let mut dim = None;
        for (i, raw) in text.lines().enumerate() {
            let l = raw.trim();
            if l.is_empty() || l.starts_with('#') {
                continue;
            }
            let err = |field: &'static str, message: String| ParseError {
                file: path.to_path_buf(),
                line: i + 1,
                field,
                message,
            };
            let parts: Vec<&str> = l.split(',').map(str::trim).collect();
            if parts.len() < 6 {
                return Err(err(
                    "vector",
                    format!(
                        "need frame,left,top,width,height and at least one value, got {} fields",
                        parts.len()
                    ),
                )
                .into());
            }
            let frame: u32 = parts[0]
                .parse()
                .map_err(|_| err("frame", format!("not a frame number: {:?}", parts[0])))?;
            let mut b = [0f64; 4];
            for k in 0..4 {
                b[k] = parts[1 + k]
                    .parse()
                    .map_err(|_| err("box", format!("not a number: {:?}", parts[1 + k])))?;
            }
            let v: Result<Vec<f32>, _> = parts[5..].iter().map(|x| x.parse::<f32>()).collect();
            let v = v.map_err(|_| err("vector", "a value is not a number".into()))?;
            // Bounded so that similarities (sums of squares) stay finite in f32.
            if let Some(x) = v.iter().find(|x| !x.is_finite() || x.abs() > MAX_VALUE) {
                return Err(err(
                    "vector",
                    format!("value {x} is not a finite number of magnitude at most {MAX_VALUE:e}"),
                )
                .into());
            }
            if frame == 0 {
                return Err(err("frame", "frame numbers start at 1".into()).into());
            }
            if b.iter().any(|x| !x.is_finite()) {
                return Err(err("box", "not a finite number".into()).into());
            }
            match dim {
                None => dim = Some(v.len()),
                Some(d) if d != v.len() => {
                    return Err(err(
                        "vector",
                        format!("{} values, earlier lines have {d}", v.len()),
                    )
                    .into());
                }
                _ => {}
            }
            by_frame.entry(frame).or_default().push((b, v));
        }
        let dim = dim.ok_or_else(|| IoError::invalid(path, "no embedding lines in the file"))?;
        Ok(Self { dim, by_frame })
    }

    /// The vector of the detection with this frame and box, if the file has it.
    pub fn get(&self, frame: u32, b: &crate::geometry::BoxLTWH) -> Option<&[f32]> {
        self.by_frame.get(&frame)?.iter().find_map(|(bb, v)| {
            let close = (bb[0] - b.left).abs() < 0.01
                && (bb[1] - b.top).abs() < 0.01
                && (bb[2] - b.width).abs() < 0.01
                && (bb[3] - b.height).abs() < 0.01;
            close.then_some(v.as_slice())
        })
    }
}
