//! Sequence folders: `seqinfo.ini`, frames numbered by their file names, where detections and
//! ground truth are, and video files as sequences.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use super::error::read_text;
use super::video_head::HeadStart;
use super::{IoError, ParseError};

/// `seqinfo.ini` of a MOTChallenge sequence. Only `seqLength` is required (all TrackEval
/// needs); the frame size, when absent, is read from the first image.
#[derive(Clone, Debug, PartialEq)]
pub struct SeqInfo {
    /// Sequence name.
    pub name: String,
    /// Folder of the frames, relative to the sequence folder.
    pub im_dir: String,
    /// Frames per second, when given.
    pub frame_rate: Option<f32>,
    /// Number of frames.
    pub length: u32,
    /// Frame width in pixels, when given.
    pub width: Option<u32>,
    /// Frame height in pixels, when given.
    pub height: Option<u32>,
    /// Extension of the frame files, with the dot.
    pub im_ext: String,
}

impl SeqInfo {
    /// Reads `seqinfo.ini`; errors name the file, line and key.
    pub fn read(path: &Path) -> Result<Self, IoError> {
        let text = read_text(path)?;
        let mut kv = std::collections::HashMap::new();
        for (i, raw) in text.lines().enumerate() {
            let l = raw.trim();
            if l.is_empty() || l.starts_with('[') || l.starts_with(';') || l.starts_with('#') {
                continue;
            }
            let Some((k, v)) = l.split_once('=') else {
                return Err(ParseError {
                    file: path.to_path_buf(),
                    line: i + 1,
                    field: "key=value",
                    message: format!("expected key=value, got {l:?}"),
                }
                .into());
            };
            kv.insert(k.trim().to_string(), (i + 1, v.trim().to_string()));
        }
        let bad = |k: &'static str, line: usize, message: String| -> IoError {
            ParseError {
                file: path.to_path_buf(),
                line,
                field: k,
                message,
            }
            .into()
        };
        // A positive whole number (no fraction, no exponent trickery beyond u32).
        let count = |k: &'static str| -> Result<Option<u32>, IoError> {
            let Some((line, v)) = kv.get(k) else {
                return Ok(None);
            };
            match v.parse::<u32>() {
                Ok(n) if n > 0 => Ok(Some(n)),
                _ => Err(bad(
                    k,
                    *line,
                    format!("expected a whole number from 1 to {}, got {v:?}", u32::MAX),
                )),
            }
        };
        let length = count("seqLength")?
            .ok_or_else(|| IoError::invalid(path, "missing key `seqLength` in [Sequence]"))?;
        let frame_rate = match kv.get("frameRate") {
            None => None,
            Some((line, v)) => Some(
                v.parse::<f32>()
                    .ok()
                    .filter(|x| x.is_finite() && *x > 0.0)
                    .ok_or_else(|| {
                        bad(
                            "frameRate",
                            *line,
                            format!("expected a positive number, got {v:?}"),
                        )
                    })?,
            ),
        };
        let name = match kv.get("name") {
            Some((_, v)) => v.clone(),
            None => path
                .parent()
                .and_then(|p| p.file_name())
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "sequence".into()),
        };
        Ok(Self {
            name,
            im_dir: kv
                .get("imDir")
                .map(|v| v.1.clone())
                .unwrap_or_else(|| "img1".into()),
            frame_rate,
            length,
            width: count("imWidth")?,
            height: count("imHeight")?,
            im_ext: kv
                .get("imExt")
                .map(|v| v.1.clone())
                .unwrap_or_else(|| ".jpg".into()),
        })
    }

    /// The `seqinfo.ini` text.
    pub fn to_ini(&self) -> String {
        let mut s = format!("[Sequence]\nname={}\nimDir={}\n", self.name, self.im_dir);
        if let Some(r) = self.frame_rate {
            s.push_str(&format!("frameRate={r}\n"));
        }
        s.push_str(&format!("seqLength={}\n", self.length));
        if let Some(w) = self.width {
            s.push_str(&format!("imWidth={w}\n"));
        }
        if let Some(h) = self.height {
            s.push_str(&format!("imHeight={h}\n"));
        }
        s.push_str(&format!("imExt={}\n", self.im_ext));
        s
    }
}

/// A sequence on disk: its frames in order and where its annotations are.
#[derive(Clone, Debug)]
pub struct Sequence {
    /// Sequence name (from `seqinfo.ini`, else the folder name).
    pub name: String,
    /// The sequence folder.
    pub dir: PathBuf,
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Frames per second.
    pub frame_rate: f32,
    /// The frame files, in order.
    pub frames: Vec<PathBuf>,
    /// `det/det.txt`, when present.
    pub det_path: Option<PathBuf>,
    /// `gt/gt.txt`, when present.
    pub gt_path: Option<PathBuf>,
    /// The video file and what ffprobe said of it, when the sequence is a video (then `frames`
    /// is empty).
    pub video: Option<(PathBuf, super::video::VideoInfo)>,
    /// A sequence without pixels (detections only: a `seqinfo.ini` whose image folder is
    /// absent, or `--det FILE --size WxH`): how many frames it has. `None` when it has frames.
    pub frameless: Option<usize>,
    /// A video's ffmpeg, started while ffprobe read the file; taken by the first
    /// [`Self::prefetch`].
    pub head_start: Option<Arc<Mutex<Option<HeadStart>>>>,
}

impl Sequence {
    /// Opens a MOTChallenge folder (with `seqinfo.ini`), or a plain folder of numbered images
    /// (VisDrone-MOT `sequences/<seq>/`, UAVDT `img000001.jpg`), whose size is read from the
    /// first image.
    pub fn open(dir: &Path) -> Result<Self, IoError> {
        if super::video::is_video(dir) {
            return Self::open_video(dir);
        }
        let ini = dir.join("seqinfo.ini");
        let det = dir.join("det").join("det.txt");
        let gt = dir.join("gt").join("gt.txt");
        let (name, frames, size, frame_rate) = if ini.exists() {
            let info = SeqInfo::read(&ini)?;
            let img_dir = dir.join(&info.im_dir);
            if !img_dir.exists() {
                return Self::frameless_folder(dir, &ini, info, det, gt);
            }
            // The frames are the numbered images there: seqLength must match what is present
            // (a huge seqLength is an error, not an allocation).
            let frames = numbered_images(&img_dir, Some(&info.im_ext))?;
            if frames.len() != info.length as usize {
                return Err(IoError::invalid(
                    &ini,
                    format!(
                        "seqLength={} but {} holds {} frames {}",
                        info.length,
                        img_dir.display(),
                        frames.len(),
                        match frames.len() {
                            0 => "(none)".to_string(),
                            n => format!("(1 to {n})"),
                        }
                    ),
                ));
            }
            let size = info.width.zip(info.height);
            (info.name, frames, size, info.frame_rate)
        } else {
            let img_dir = if dir.join("img1").is_dir() {
                dir.join("img1")
            } else {
                dir.to_path_buf()
            };
            let frames = numbered_images(&img_dir, None)?;
            let name = dir
                .file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "sequence".into());
            (name, frames, None, None)
        };
        let first = frames.first().ok_or_else(|| {
            IoError::invalid(
                dir,
                "no frames: expected seqinfo.ini and img1/, or numbered .jpg/.png images",
            )
        })?;
        let (width, height) = match size {
            Some(s) => s,
            None => image::image_dimensions(first).map_err(|e| IoError::Image {
                path: first.clone(),
                message: e.to_string(),
            })?,
        };
        Ok(Self {
            name,
            dir: dir.to_path_buf(),
            width,
            height,
            frame_rate: frame_rate.unwrap_or(30.0),
            frames,
            det_path: det.exists().then_some(det),
            gt_path: gt.exists().then_some(gt),
            video: None,
            frameless: None,
            head_start: None,
        })
    }

    /// A sequence folder whose `seqinfo.ini` names an image folder that is not there: tracked
    /// from its detections alone, at the size the ini gives.
    fn frameless_folder(
        dir: &Path,
        ini: &Path,
        info: SeqInfo,
        det: PathBuf,
        gt: PathBuf,
    ) -> Result<Self, IoError> {
        let (Some(width), Some(height)) = (info.width, info.height) else {
            return Err(IoError::invalid(
                ini,
                format!(
                    "no {}/ folder, so the sequence is tracked from its detections alone, and \
                     that needs the frame size: expected imWidth and imHeight in [Sequence]",
                    info.im_dir
                ),
            ));
        };
        let mut seq = Self::frameless(&info.name, dir, width, height, info.length as usize);
        seq.frame_rate = info.frame_rate.unwrap_or(30.0);
        seq.det_path = det.exists().then_some(det);
        seq.gt_path = gt.exists().then_some(gt);
        Ok(seq)
    }

    /// A sequence of `frames` frames of `width` x `height` without pixels (detections re-tracked
    /// from a log): the camera motion comes from the boxes, and there is no built-in appearance.
    pub fn frameless(name: &str, dir: &Path, width: u32, height: u32, frames: usize) -> Self {
        Self {
            name: name.to_string(),
            dir: dir.to_path_buf(),
            width,
            height,
            frame_rate: 30.0,
            frames: Vec::new(),
            det_path: None,
            gt_path: None,
            video: None,
            frameless: Some(frames),
            head_start: None,
        }
    }

    /// True for a sequence without pixels (see [`Self::frameless`]).
    pub fn is_frameless(&self) -> bool {
        self.frameless.is_some()
    }

    /// A video file as a sequence (named by the file's stem; detections come with `--det`).
    pub fn open_video(path: &Path) -> Result<Self, IoError> {
        // ffmpeg decodes while ffprobe reads the file (stopped when the probe fails).
        let head_start = path.is_file().then(|| HeadStart::start(path)).flatten();
        let info = super::video::probe(path)?;
        Ok(Self {
            name: path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "video".into()),
            dir: path.to_path_buf(),
            width: info.width,
            height: info.height,
            frame_rate: info.fps,
            frames: Vec::new(),
            det_path: None,
            gt_path: None,
            video: Some((path.to_path_buf(), info)),
            frameless: None,
            head_start: head_start.map(|h| Arc::new(Mutex::new(Some(h)))),
        })
    }

    /// Decodes the sequence's frames in order on a background thread, `depth` ahead.
    pub fn prefetch(&self, depth: usize) -> super::FramePrefetcher {
        match &self.video {
            Some((path, info)) => match self.take_head_start() {
                Some(started) => {
                    super::video::prefetch_started(path.clone(), *info, started, depth)
                }
                None => super::video::prefetch(path.clone(), *info, depth),
            },
            None => super::FramePrefetcher::new(
                self.frames.clone(),
                Some((self.width, self.height)),
                depth,
            ),
        }
    }
    /// The decoder started early, once.
    fn take_head_start(&self) -> Option<HeadStart> {
        self.head_start.as_ref()?.lock().ok()?.take()
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        match (&self.video, self.frameless) {
            (Some((_, info)), _) => info.frames,
            (None, Some(n)) => n,
            (None, None) => self.frames.len(),
        }
    }

    /// True without frames.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The numbered image files of a folder (`.jpg`, `.jpeg`, `.png`, or only `ext` when given),
/// frame k being the file whose name holds the number k: the numbers must run 1, 2, 3, ...
/// without a gap or a duplicate (`5.jpg` beside `000005.jpg` is an error, not a renumbering).
fn numbered_images(dir: &Path, ext: Option<&str>) -> Result<Vec<PathBuf>, IoError> {
    let rd = std::fs::read_dir(dir).map_err(|e| IoError::file(dir, e))?;
    let wanted = ext.map(|e| e.trim_start_matches('.').to_lowercase());
    let mut v: Vec<(u64, PathBuf)> = Vec::new();
    for entry in rd {
        let p = entry.map_err(|e| IoError::file(dir, e))?.path();
        let e = p
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_lowercase();
        let ok = match &wanted {
            Some(w) => &e == w,
            None => matches!(e.as_str(), "jpg" | "jpeg" | "png"),
        };
        if !ok {
            continue;
        }
        let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or("");
        let digits: String = stem.chars().filter(|c| c.is_ascii_digit()).collect();
        if let Ok(n) = digits.parse::<u64>() {
            v.push((n, p));
        }
    }
    v.sort();
    for (k, (n, p)) in v.iter().enumerate() {
        let expected = k as u64 + 1;
        if *n == expected {
            continue;
        }
        let message = if k > 0 && v[k - 1].0 == *n {
            format!(
                "frame {n} twice: {} and {}",
                v[k - 1].1.display(),
                p.display()
            )
        } else if k == 0 {
            format!(
                "frames must be numbered from 1, the first is {n} ({})",
                p.display()
            )
        } else {
            format!("frame {expected} is missing (the next is {})", p.display())
        };
        return Err(IoError::invalid(dir, message));
    }
    Ok(v.into_iter().map(|(_, p)| p).collect())
}
