//! Class names for labels, from the data's own convention: VisDrone's list for VisDrone and
//! UAVDT data, COCO's 80 (0-based, as a COCO-trained YOLO numbers them), a file of the user's
//! (one name per line, or ultralytics' `data.yaml` `names`), or the numbers themselves when
//! nothing says otherwise. A class of -1 (a format with no class column) draws no class.

use std::path::Path;

use crate::io::IoError;

/// COCO's 80 detection classes in the order YOLO models trained on COCO number them (0-based).
pub const COCO_NAMES: [&str; 80] = [
    "person",
    "bicycle",
    "car",
    "motorcycle",
    "airplane",
    "bus",
    "train",
    "truck",
    "boat",
    "traffic light",
    "fire hydrant",
    "stop sign",
    "parking meter",
    "bench",
    "bird",
    "cat",
    "dog",
    "horse",
    "sheep",
    "cow",
    "elephant",
    "bear",
    "zebra",
    "giraffe",
    "backpack",
    "umbrella",
    "handbag",
    "tie",
    "suitcase",
    "frisbee",
    "skis",
    "snowboard",
    "sports ball",
    "kite",
    "baseball bat",
    "baseball glove",
    "skateboard",
    "surfboard",
    "tennis racket",
    "bottle",
    "wine glass",
    "cup",
    "fork",
    "knife",
    "spoon",
    "bowl",
    "banana",
    "apple",
    "sandwich",
    "orange",
    "broccoli",
    "carrot",
    "hot dog",
    "pizza",
    "donut",
    "cake",
    "chair",
    "couch",
    "potted plant",
    "bed",
    "dining table",
    "toilet",
    "tv",
    "laptop",
    "mouse",
    "remote",
    "keyboard",
    "cell phone",
    "microwave",
    "oven",
    "toaster",
    "sink",
    "refrigerator",
    "book",
    "clock",
    "vase",
    "scissors",
    "teddy bear",
    "hair drier",
    "toothbrush",
];

/// VisDrone's object categories 1 to 10 (0 is an ignored region, 11 "others").
pub const VISDRONE_NAMES: [&str; 10] = [
    "pedestrian",
    "people",
    "bicycle",
    "car",
    "van",
    "truck",
    "tricycle",
    "awning-tricycle",
    "bus",
    "motor",
];

/// How class ids become words on a label.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum ClassNames {
    /// The id itself ("3").
    #[default]
    Numbers,
    /// VisDrone's categories (1 pedestrian ... 10 motor).
    Visdrone,
    /// COCO's 80 classes, 0-based (0 person, 2 car, 5 bus, 7 truck).
    Coco,
    /// The user's names: entry k names class k.
    Custom(Vec<String>),
}

impl ClassNames {
    /// `coco`, `visdrone`, `numbers`, or the path of a names file (one name per line, or an
    /// ultralytics `data.yaml` with `names`).
    pub fn parse(spec: &str) -> Result<Self, IoError> {
        match spec {
            "coco" => Ok(Self::Coco),
            "visdrone" => Ok(Self::Visdrone),
            "numbers" => Ok(Self::Numbers),
            file => Self::read(Path::new(file)),
        }
    }

    /// Reads a names file: ultralytics' `data.yaml` (`names:` as a list, `[a, b]`, or a map
    /// `0: person`), else one name per line, line 1 naming class 0.
    pub fn read(path: &Path) -> Result<Self, IoError> {
        if !path.is_file() {
            return Err(IoError::invalid(
                path,
                "class names: expected coco, visdrone, numbers or a names file",
            ));
        }
        let text = crate::io::read_text(path)?;
        let yaml = matches!(
            path.extension().and_then(|e| e.to_str()),
            Some("yaml" | "yml")
        );
        let names = if yaml {
            yaml_names(path, &text)?
        } else {
            text.lines()
                .map(|l| l.trim().to_string())
                .collect::<Vec<_>>()
        };
        let mut names = names;
        while names.last().is_some_and(|n| n.is_empty()) {
            names.pop();
        }
        if names.is_empty() {
            return Err(IoError::invalid(path, "no class names in it"));
        }
        Ok(Self::Custom(names))
    }

    /// The word for `class` (`None` for -1: no class to draw).
    pub fn name(&self, class: i32) -> Option<String> {
        if class < 0 {
            return None;
        }
        let k = class as usize;
        let named = match self {
            Self::Numbers => None,
            Self::Visdrone => k
                .checked_sub(1)
                .and_then(|i| VISDRONE_NAMES.get(i))
                .map(|s| s.to_string()),
            Self::Coco => COCO_NAMES.get(k).map(|s| s.to_string()),
            Self::Custom(v) => v.get(k).filter(|s| !s.is_empty()).cloned(),
        };
        Some(named.unwrap_or_else(|| class.to_string()))
    }
}

/// The `names` of an ultralytics `data.yaml`: a block list (`- person`), an inline list
/// (`[person, car]`) or a map (`0: person`).
fn yaml_names(path: &Path, text: &str) -> Result<Vec<String>, IoError> {
    let unquote = |s: &str| s.trim().trim_matches(|c| c == '\'' || c == '"').to_string();
    let mut lines = text
        .lines()
        .skip_while(|l| !l.trim_start().starts_with("names:"));
    let Some(first) = lines.next() else {
        return Err(IoError::invalid(path, "no `names:` in this YAML file"));
    };
    let rest = first.trim_start().trim_start_matches("names:").trim();
    if let Some(inline) = rest.strip_prefix('[') {
        let inner = inline.trim_end().trim_end_matches(']');
        return Ok(inner
            .split(',')
            .map(unquote)
            .filter(|s| !s.is_empty())
            .collect());
    }
    let mut names: Vec<String> = Vec::new();
    for l in lines {
        if !l.starts_with([' ', '\t']) || l.trim().is_empty() {
            if l.trim().is_empty() {
                continue;
            }
            break;
        }
        let item = l.trim();
        if let Some(n) = item.strip_prefix("- ") {
            names.push(unquote(n));
        } else if let Some((k, v)) = item.split_once(':') {
            let k: usize = k.trim().parse().map_err(|_| {
                IoError::invalid(path, format!("names: {k:?} is not a class number"))
            })?;
            if k >= 100_000 {
                return Err(IoError::invalid(
                    path,
                    format!("names: class {k} is too large"),
                ));
            }
            if names.len() <= k {
                names.resize(k + 1, String::new());
            }
            names[k] = unquote(v);
        }
    }
    Ok(names)
}
