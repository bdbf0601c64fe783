//! The line format of a detection stream: one JSON object per frame (see the parent module),
//! read into detections by the rule every input follows ([`crate::Detection::checked`]).

use crate::detection::Detection;

/// Which video frame a line is for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FrameKey {
    /// Its number, from 1 in arrival order.
    Number(u32),
    /// Its presentation time, seconds from the stream's first frame.
    Pts(f64),
}

/// One line of a detection stream.
#[derive(Clone, Debug, PartialEq)]
pub struct DetLine {
    /// The video stream it is for, from 1 (`"stream"`; 1 when absent).
    pub stream: u32,
    /// Which frame of it.
    pub key: FrameKey,
    /// The detections (their `frame` field is 0 for a line keyed by time).
    pub detections: Vec<Detection>,
    /// What was corrected (scores outside [0, 1] clamped), one note per detection.
    pub clamped: Vec<String>,
}

/// One JSON line as detections of a frame, or what is wrong with it.
pub fn parse_line(line: &str) -> Result<DetLine, String> {
    let v: serde_json::Value = serde_json::from_str(line).map_err(|e| format!("not JSON ({e})"))?;
    let stream = match v.get("stream") {
        None => 1,
        Some(k) => k
            .as_u64()
            .filter(|&k| k >= 1 && k <= u32::MAX as u64)
            .ok_or("\"stream\" is not a stream number from 1")? as u32,
    };
    let key = match (v.get("frame"), v.get("pts")) {
        (Some(f), _) => FrameKey::Number(
            f.as_u64()
                .filter(|&f| f >= 1 && f <= u32::MAX as u64)
                .ok_or("\"frame\" is not a frame number from 1")? as u32,
        ),
        (None, Some(t)) => FrameKey::Pts(
            t.as_f64()
                .filter(|t| t.is_finite() && *t >= 0.0)
                .ok_or("\"pts\" is not a time in seconds from 0")?,
        ),
        (None, None) => {
            return Err("no \"frame\" (a frame number from 1) or \"pts\" (seconds)".into())
        }
    };
    let frame = match key {
        FrameKey::Number(n) => n,
        FrameKey::Pts(_) => 0,
    };
    let rows = v
        .get("detections")
        .and_then(|d| d.as_array())
        .ok_or("no \"detections\" array")?;
    let mut out = Vec::with_capacity(rows.len());
    let mut clamped = Vec::new();
    for (k, r) in rows.iter().enumerate() {
        let nums: Option<Vec<f64>> = r
            .as_array()
            .map(|a| a.iter().map(|x| x.as_f64()).collect::<Option<Vec<f64>>>())
            .unwrap_or(None);
        let n = nums
            .filter(|n| (n.len() == 5 || n.len() == 6) && n.iter().all(|x| x.is_finite()))
            .ok_or_else(|| {
                format!("detection {k}: expected [x1, y1, x2, y2, score, class] (finite numbers)")
            })?;
        // The rule every input follows (x2 < x1 is a negative width; a score outside [0, 1]
        // is clamped and said).
        let (d, note) =
            Detection::from_corners(frame, [n[0], n[1], n[2], n[3]], n[4], n.get(5).copied())
                .map_err(|why| format!("detection {k}: {why}"))?;
        if let Some(note) = note {
            clamped.push(format!("detection {k}: {note}"));
        }
        out.push(d);
    }
    Ok(DetLine {
        stream,
        key,
        detections: out,
        clamped,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_read_and_bad_ones_named() {
        let l = parse_line(
            r#"{"frame": 3, "detections": [[1, 2, 11, 22, 0.9, 4], [0, 0, 5, 5, 0.5]]}"#,
        )
        .unwrap();
        let d = l.detections;
        assert_eq!((l.stream, l.key), (1, FrameKey::Number(3)));
        let two = parse_line(r#"{"stream": 2, "pts": 0.5, "detections": []}"#).unwrap();
        assert_eq!((two.stream, two.key), (2, FrameKey::Pts(0.5)));
        assert_eq!(d.len(), 2);
        assert_eq!(
            (d[0].bbox.width, d[0].bbox.height, d[0].class),
            (10.0, 20.0, 4)
        );
        assert_eq!(d[1].class, 0);
        for bad in [
            "not json",
            r#"{"detections": []}"#,
            r#"{"frame": 0, "detections": []}"#,
            r#"{"pts": -1, "detections": []}"#,
            r#"{"pts": "soon", "detections": []}"#,
            r#"{"stream": 0, "frame": 1, "detections": []}"#,
            r#"{"frame": 1, "detections": [[1, 2, 3]]}"#,
            r#"{"frame": 1, "detections": [[5, 2, 3, 4, 0.5, 1]]}"#,
            r#"{"frame": 1, "detections": [[1, 2, 3, 4, 0.5, 1.5]]}"#,
        ] {
            assert!(parse_line(bad).is_err(), "{bad}");
        }
    }
}
