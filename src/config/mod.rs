//! Every setting of HomView in one place: a TOML file with one table per stage — `[track]`
//! (association and lifecycle), `[fhe]` (key-frame interval and the derivation between key
//! frames), `[he]` (key-frame matching), `[features]` (FAST and BRIEF), `[gates]` (when a
//! homography estimate is rejected), `[link]` (offline tracklet linking) — then `--set table.key=value` overrides.
//! `homview config` prints the full default file with each field's documentation, read from the
//! doc comments of the structs themselves (so the two cannot drift apart).

use serde::{Deserialize, Serialize};

use crate::features::extractor::FeatureConfig;
use crate::fhe::{FheConfig, HeConfig};
use crate::geometry::validity::Gates;
use crate::track::{LinkConfig, TrackerConfig};
use crate::{Error, Result};

mod validate;

/// All settings, one field per TOML table.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// `[track]`: association, lifecycle, VCIL.
    pub track: TrackerConfig,
    /// `[fhe]`: key-frame interval and how frames between key frames are derived.
    pub fhe: FheConfig,
    /// `[he]`: key-frame matching and RANSAC.
    pub he: HeConfig,
    /// `[features]`: corners and descriptors of key frames.
    pub features: FeatureConfig,
    /// `[gates]`: when a homography estimate is rejected.
    pub gates: Gates,
    /// `[link]`: offline tracklet linking across gaps.
    pub link: LinkConfig,
}

/// The tables, the struct behind each, and that struct's source (for the field docs).
const TABLES: [(&str, &str, &str); 6] = [
    ("track", "TrackerConfig", include_str!("../track/config.rs")),
    ("fhe", "FheConfig", include_str!("../fhe/config.rs")),
    ("he", "HeConfig", include_str!("../fhe/keyframe.rs")),
    (
        "features",
        "FeatureConfig",
        include_str!("../features/extractor.rs"),
    ),
    ("gates", "Gates", include_str!("../geometry/validity.rs")),
    ("link", "LinkConfig", include_str!("../track/config.rs")),
];

/// (field, doc comment) of every configurable field of `struct_name` in `source`, in order;
/// fields marked `#[serde(skip)]` are left out.
fn field_docs(source: &str, struct_name: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let head = format!("pub struct {struct_name} {{");
    let Some(start) = source.find(&head) else {
        return out;
    };
    let (mut doc, mut skip) = (Vec::new(), false);
    for line in source[start + head.len()..].lines() {
        let l = line.trim();
        if l == "}" {
            break;
        }
        if let Some(d) = l.strip_prefix("///") {
            doc.push(d.trim().to_string());
        } else if l.starts_with("#[serde(skip") {
            skip = true;
        } else if let Some(rest) = l.strip_prefix("pub ") {
            if let Some((name, _)) = rest.split_once(':') {
                if !skip {
                    out.push((name.trim().to_string(), doc.join(" ")));
                }
            }
            doc.clear();
            skip = false;
        }
    }
    out
}

impl Config {
    /// The FHE settings with the key-frame, feature and gate tables filled in.
    pub fn fhe_config(&self) -> FheConfig {
        let mut f = self.fhe.clone();
        f.he = self.he.clone();
        f.he.features = self.features.clone();
        f.he.gates = self.gates.clone();
        f
    }

    /// Reads a TOML file with any subset of the settings. Keys outside any table are taken as
    /// `[track]` settings (the layout of files written before the tables existed).
    pub fn from_toml_file(path: &std::path::Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::Config(format!("{}: {e}", path.display())))?;
        Self::from_toml_str(&text).map_err(|e| Error::Config(format!("{}: {e}", path.display())))
    }

    /// Parses TOML text with any subset of the settings (see [`Self::from_toml_file`]).
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let mut table: toml::Table =
            toml::from_str(text).map_err(|e| Error::Config(e.to_string()))?;
        let bare: Vec<String> = table
            .iter()
            .filter(|(k, v)| !v.is_table() || !TABLES.iter().any(|t| t.0 == k.as_str()))
            .map(|(k, _)| k.clone())
            .collect();
        if !bare.is_empty() {
            let mut track = match table.remove("track") {
                Some(toml::Value::Table(t)) => t,
                _ => toml::Table::new(),
            };
            for k in bare {
                if let Some(v) = table.remove(&k) {
                    track.insert(k, v);
                }
            }
            table.insert("track".into(), toml::Value::Table(track));
        }
        let config: Self = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| Error::Config(e.to_string()))?;
        config.validate()?;
        Ok(config)
    }

    /// Applies `table.key=value` overrides (TOML values; a bare `key` is a `[track]` key).
    pub fn with_overrides(&self, sets: &[String]) -> Result<Self> {
        if sets.is_empty() {
            return Ok(self.clone());
        }
        let bad = |s: &str, why: String| Error::Config(format!("--set {s:?}: {why}"));
        let mut root = toml::Table::try_from(self).map_err(|e| Error::Config(e.to_string()))?;
        for s in sets {
            let (k, v) = s
                .split_once('=')
                .ok_or_else(|| bad(s, "expected table.key=value".into()))?;
            let (table, key) = k.trim().split_once('.').unwrap_or(("track", k.trim()));
            let key = match crate::track::config::ALIASES.iter().find(|a| a.0 == key) {
                Some(&(_, name)) if table == "track" => name,
                _ => key,
            };
            let Some((_, struct_name, source)) = TABLES.iter().find(|t| t.0 == table) else {
                let names: Vec<&str> = TABLES.iter().map(|t| t.0).collect();
                return Err(bad(
                    s,
                    format!("no table {table:?} (tables: {})", names.join(", ")),
                ));
            };
            if !field_docs(source, struct_name).iter().any(|f| f.0 == key) {
                return Err(bad(s, format!("no setting named {key:?} in [{table}]")));
            }
            let v = v.trim();
            // A bare word is a string (`--set duplicates=on`, as a shell leaves it), where TOML
            // would ask for quotes; numbers, booleans, arrays and quoted strings are TOML's.
            let bare_word = v.starts_with(|c: char| c.is_ascii_alphabetic())
                && v.chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
            let value: toml::Value = match toml::from_str::<toml::Table>(&format!("x = {v}")) {
                Ok(mut t) => t.remove("x").ok_or_else(|| bad(s, "no value".into()))?,
                Err(_) if bare_word => toml::Value::String(v.to_string()),
                Err(e) => return Err(bad(s, e.to_string())),
            };
            if let Some(toml::Value::Table(t)) = root.get_mut(table) {
                t.insert(key.to_string(), value);
            }
        }
        let config: Self = toml::Value::Table(root)
            .try_into()
            .map_err(|e: toml::de::Error| Error::Config(format!("--set: {e}")))?;
        config.validate()?;
        Ok(config)
    }

    /// The full default settings as a TOML file, each field preceded by its documentation.
    /// Fields with no default value (`None`) are written commented out.
    pub fn documented_defaults() -> String {
        let root = toml::Table::try_from(Config::default()).unwrap_or_default();
        let mut s = String::from(
            "# HomView settings: every field with its default. Pass a file with any subset to\n\
             # --config; override one field with --set table.key=value.\n",
        );
        for (table, struct_name, source) in TABLES {
            let values = root.get(table).and_then(|v| v.as_table());
            s.push_str(&format!("\n[{table}]\n"));
            for (key, doc) in field_docs(source, struct_name) {
                for line in wrap(&doc, 96) {
                    s.push_str(&format!("# {line}\n"));
                }
                match values.and_then(|t| t.get(&key)) {
                    Some(v) => s.push_str(&format!("{key} = {}\n", shown(v))),
                    None => s.push_str(&format!("# {key} = (unset)\n")),
                }
            }
        }
        s
    }
}

/// A value as the settings file shows it: an `f32` field (serialized through `f64`) with its
/// shortest decimal, `0.02` rather than `0.019999999552965164`.
fn shown(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) if (*f as f32) as f64 == *f && f.is_finite() => {
            let short = (*f as f32).to_string();
            if short.contains(['.', 'e', 'i', 'N']) {
                short
            } else {
                format!("{short}.0")
            }
        }
        v => v.to_string(),
    }
}

/// Words of `text` in lines of at most `width` characters.
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for w in text.split_whitespace() {
        let last = lines.last_mut().expect("one line at least");
        if !last.is_empty() && last.len() + 1 + w.len() > width {
            lines.push(w.to_string());
        } else {
            if !last.is_empty() {
                last.push(' ');
            }
            last.push_str(w);
        }
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn documented_defaults_show_short_floats_and_read_back() {
        let text = Config::documented_defaults();
        assert!(text.contains("lost_growth = 0.02\n"), "{text}");
        assert!(!text.contains("99999"), "{text}");
        let back: Config = toml::from_str(&text).unwrap();
        assert_eq!(back, Config::default());
    }

    #[test]
    fn every_serialized_field_is_documented() {
        let root = toml::Table::try_from(Config::default()).unwrap();
        for (table, struct_name, source) in TABLES {
            let docs = field_docs(source, struct_name);
            let values = root[table].as_table().unwrap();
            for key in values.keys() {
                let doc = docs.iter().find(|d| &d.0 == key);
                assert!(
                    doc.is_some_and(|d| !d.1.is_empty()),
                    "[{table}] {key} has no doc comment in {struct_name}"
                );
            }
            // Fields without a default value (None) are not serialized.
            let unset = match table {
                "features" => 1,
                "track" => 2,
                _ => 0,
            };
            assert_eq!(docs.len(), values.len() + unset, "[{table}]");
        }
    }

    #[test]
    fn documented_defaults_read_back_as_the_defaults() {
        let text = Config::documented_defaults();
        assert_eq!(Config::from_toml_str(&text).unwrap(), Config::default());
        assert!(text.contains("[gates]") && text.contains("# first_level = (unset)"));
    }

    #[test]
    fn the_defaults_are_valid_and_bad_values_are_named() {
        Config::default().validate().unwrap();
        for (set, name) in [
            ("high_score=nan", "high_score"),
            ("box_smoothing=2", "box_smoothing"),
            ("appearance_threshold=1", "appearance_threshold"),
            ("fhe.h=0", "h"),
            ("gates.det_range=[2.0, 1.0]", "det_range"),
            ("features.threshold=0", "threshold"),
            ("slots=0", "slots"),
        ] {
            let e = Config::default()
                .with_overrides(&[set.into()])
                .unwrap_err()
                .to_string();
            assert!(e.contains(name) && e.contains("must"), "{set}: {e}");
        }
        assert!(Config::from_toml_str("[track]\nhigh_score = 1.5\n").is_err());
    }

    #[test]
    fn overrides_and_bare_keys() {
        let c = Config::default()
            .with_overrides(&[
                "fhe.h=20".into(),
                "high_score=0.6".into(),
                "he.ratio=0.8".into(),
            ])
            .unwrap();
        assert_eq!((c.fhe.h, c.track.high_score, c.he.ratio), (20, 0.6, 0.8));
        assert_eq!(c.fhe_config().he.ratio, 0.8);
        // A bare word is a string, as if quoted; one that is no value of its setting is an
        // error that names the values.
        let word = Config::default()
            .with_overrides(&["duplicates=on".into(), "track.birth=fixed".into()])
            .unwrap();
        let quoted = Config::default()
            .with_overrides(&["duplicates=\"on\"".into(), "track.birth=\"fixed\"".into()])
            .unwrap();
        assert_eq!(word, quoted);
        assert_ne!(word, Config::default());
        let e = Config::default()
            .with_overrides(&["duplicates=maybe".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("maybe") && e.contains("auto"), "{e}");
        for bad in [
            "fhe.nope=1",
            "nope.h=1",
            "fhe.h",
            "fhe.h=\"x\"",
            "fhe.h=x",
            "fhe.h=1 2",
        ] {
            assert!(
                Config::default().with_overrides(&[bad.into()]).is_err(),
                "{bad}"
            );
        }
        let byte = Config::default()
            .with_overrides(&[
                "track_buffer=60".into(),
                "track.track_high_thresh=0.7".into(),
            ])
            .unwrap();
        assert_eq!((byte.track.lost_buffer, byte.track.high_score), (60, 0.7));
        let file =
            Config::from_toml_str("[track]\ntrack_buffer = 45\nlost_buffer_s = 2.0\n").unwrap();
        assert_eq!(file.track.lost_buffer, 45);
        assert_eq!(file.track.for_frame_rate(25.0).lost_buffer, 50);
        let old = Config::from_toml_str("high_score = 0.7\n[fhe]\nh = 5\n").unwrap();
        assert_eq!((old.track.high_score, old.fhe.h), (0.7, 5));
        assert!(Config::from_toml_str("[fhe]\nhh = 5\n").is_err());
    }
}
