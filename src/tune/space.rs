//! The search space of `homview tune`: the settings worth fitting to a user's own flights,
//! each with its kind and range (inside what [`crate::Config::validate`] accepts; a test checks
//! both ends of every range pass it). `homview tune --space-template` prints it as TOML for the
//! user to narrow (`--space FILE`).

use crate::config::Config;

/// What values a setting takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// A number in [lo, hi].
    Float {
        /// Lowest.
        lo: f64,
        /// Highest.
        hi: f64,
    },
    /// A whole number in [lo, hi].
    Int {
        /// Lowest.
        lo: i64,
        /// Highest.
        hi: i64,
    },
    /// true or false.
    Bool,
}

/// One tunable setting: `table.key` as `--set` spells it.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// `table.key`.
    pub name: String,
    /// Its kind and range.
    pub kind: Kind,
}

/// A value of a setting in a trial.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(untagged)]
pub enum Value {
    /// A true / false setting.
    Bool(bool),
    /// A whole number.
    Int(i64),
    /// A number.
    Float(f64),
}

impl Value {
    /// The value as TOML text (for `--set`).
    pub fn toml(&self) -> String {
        match self {
            Value::Bool(b) => b.to_string(),
            Value::Int(i) => i.to_string(),
            // Always with a decimal point: TOML reads "1" as an integer.
            Value::Float(f) => format!("{f:?}"),
        }
    }

    /// The value on [0, 1] within `kind`'s range (booleans 0 or 1).
    pub fn unit(&self, kind: &Kind) -> f64 {
        match (self, kind) {
            (Value::Float(v), Kind::Float { lo, hi }) => (v - lo) / (hi - lo).max(1e-12),
            (Value::Int(v), Kind::Int { lo, hi }) => {
                (*v - lo) as f64 / ((hi - lo) as f64).max(1e-12)
            }
            (Value::Bool(b), _) => *b as u8 as f64,
            _ => 0.5,
        }
    }
}

impl Kind {
    /// The value at `u` on [0, 1] of the range.
    pub fn at(&self, u: f64) -> Value {
        let u = u.clamp(0.0, 1.0);
        match *self {
            Kind::Float { lo, hi } => Value::Float(lo + u * (hi - lo)),
            Kind::Int { lo, hi } => Value::Int((lo as f64 + u * (hi - lo) as f64).round() as i64),
            Kind::Bool => Value::Bool(u >= 0.5),
        }
    }
}

/// The default search space: association thresholds, the lifecycle's buffers and the
/// appearance and motion weights.
pub fn default_space() -> Vec<Param> {
    let f = |name: &str, lo: f64, hi: f64| Param {
        name: name.into(),
        kind: Kind::Float { lo, hi },
    };
    let i = |name: &str, lo: i64, hi: i64| Param {
        name: name.into(),
        kind: Kind::Int { lo, hi },
    };
    vec![
        f("track.high_score", 0.2, 0.9),
        f("track.low_score", 0.0, 0.5),
        f("track.new_track_score", 0.2, 0.95),
        f("track.match_high", 0.05, 0.9),
        f("track.match_low", 0.05, 0.9),
        f("track.match_tentative", 0.05, 0.9),
        f("track.appearance_weight", 0.0, 3.0),
        f("track.motion_weight", 0.0, 3.0),
        i("track.lost_buffer", 5, 150),
        i("track.interpolate_gaps", 0, 40),
        Param {
            name: "link.enabled".into(),
            kind: Kind::Bool,
        },
    ]
}

/// The space as TOML: one table per setting with its kind and range, for `--space`.
pub fn template(space: &[Param]) -> String {
    let mut s = String::from(
        "# homview tune's search space: delete a setting to leave it at its value in --config,\n\
         # narrow a range to search less. Kinds: float, int, bool.\n",
    );
    for p in space {
        s += &format!("\n[\"{}\"]\n", p.name);
        match p.kind {
            Kind::Float { lo, hi } => s += &format!("kind = \"float\"\nlo = {lo:?}\nhi = {hi:?}\n"),
            Kind::Int { lo, hi } => s += &format!("kind = \"int\"\nlo = {lo}\nhi = {hi}\n"),
            Kind::Bool => s += "kind = \"bool\"\n",
        }
    }
    s
}

/// One setting's entry in a space file: every key known, none misspelt.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RangeEntry {
    kind: String,
    lo: Option<toml::Value>,
    hi: Option<toml::Value>,
}

/// Reads a space written as [`template`] writes it; every setting must be one of
/// [`default_space`]'s, every key one of `kind`, `lo`, `hi` (of the setting's type), lo not
/// above hi, and the range within the setting's.
pub fn parse(text: &str) -> Result<Vec<Param>, String> {
    let table: toml::Table = toml::from_str(text).map_err(|e| e.to_string())?;
    let known = default_space();
    let mut out = Vec::new();
    for (name, v) in &table {
        let base = known
            .iter()
            .find(|p| &p.name == name)
            .ok_or_else(|| format!("{name:?} is not a tunable setting (see --space-template)"))?;
        if !v.is_table() {
            return Err(format!("{name:?}: expected a table with kind, lo, hi"));
        }
        let entry: RangeEntry = v
            .clone()
            .try_into()
            .map_err(|e| format!("{name:?}: {} (expected kind, lo, hi)", e.to_string().trim()))?;
        let kind = match (entry.kind.as_str(), base.kind) {
            ("float", Kind::Float { lo, hi }) => {
                let num = |k: &str, x: &Option<toml::Value>, d: f64| match x {
                    None => Ok(d),
                    Some(x) => x
                        .as_float()
                        .or(x.as_integer().map(|i| i as f64))
                        .filter(|f| f.is_finite())
                        .ok_or_else(|| format!("{name:?}: {k} = {x} is not a number")),
                };
                let given = (num("lo", &entry.lo, lo)?, num("hi", &entry.hi, hi)?);
                let (a, b) = range_within(name, given, (lo, hi))?;
                Kind::Float { lo: a, hi: b }
            }
            ("int", Kind::Int { lo, hi }) => {
                let int = |k: &str, x: &Option<toml::Value>, d: i64| match x {
                    None => Ok(d),
                    Some(x) => x
                        .as_integer()
                        .ok_or_else(|| format!("{name:?}: {k} = {x} is not a whole number")),
                };
                let given = (int("lo", &entry.lo, lo)?, int("hi", &entry.hi, hi)?);
                let (a, b) = range_within(name, given, (lo, hi))?;
                Kind::Int { lo: a, hi: b }
            }
            ("bool", Kind::Bool) => {
                if entry.lo.is_some() || entry.hi.is_some() {
                    return Err(format!("{name:?}: a true/false setting has no lo or hi"));
                }
                Kind::Bool
            }
            (k, base) => {
                return Err(format!(
                    "{name:?}: kind {k:?} is not this setting's kind ({})",
                    match base {
                        Kind::Float { .. } => "float",
                        Kind::Int { .. } => "int",
                        Kind::Bool => "bool",
                    }
                ))
            }
        };
        out.push(Param {
            name: name.clone(),
            kind,
        });
    }
    if out.is_empty() {
        return Err("the space names no setting".into());
    }
    Ok(out)
}

/// The range `(lo, hi)` a space file gives setting `name`, checked: lo not above hi, both
/// within the setting's own range `(min, max)`.
fn range_within<T: PartialOrd + std::fmt::Display + Copy>(
    name: &str,
    (lo, hi): (T, T),
    (min, max): (T, T),
) -> Result<(T, T), String> {
    if lo > hi {
        return Err(format!("{name:?}: lo {lo} must not be above hi {hi}"));
    }
    if !(min <= lo && hi <= max) {
        return Err(format!(
            "{name:?}: lo {lo}, hi {hi} must lie within {min} to {max}"
        ));
    }
    Ok((lo, hi))
}

impl Param {
    /// Why `v` is not a value of this setting's range (`None`: it is).
    pub fn refuse(&self, v: &Value) -> Option<String> {
        let (name, shown) = (&self.name, v.toml());
        match (self.kind, v) {
            (Kind::Float { lo, hi }, Value::Float(x)) if !(lo <= *x && *x <= hi) => Some(format!(
                "{name} = {shown} is outside the search's range {lo} to {hi}"
            )),
            (Kind::Float { lo, hi }, Value::Int(x)) if !(lo <= *x as f64 && *x as f64 <= hi) => {
                Some(format!(
                    "{name} = {shown} is outside the search's range {lo} to {hi}"
                ))
            }
            (Kind::Float { .. }, Value::Float(_) | Value::Int(_)) => None,
            (Kind::Int { lo, hi }, Value::Int(x)) if !(lo <= *x && *x <= hi) => Some(format!(
                "{name} = {shown} is outside the search's range {lo} to {hi}"
            )),
            (Kind::Int { .. }, Value::Int(_)) | (Kind::Bool, Value::Bool(_)) => None,
            _ => Some(format!("{name} = {shown} is not of this setting's kind")),
        }
    }
}

/// `base` with the trial's values applied.
pub fn apply(base: &Config, space: &[Param], values: &[Value]) -> crate::Result<Config> {
    let sets: Vec<String> = space
        .iter()
        .zip(values)
        .map(|(p, v)| format!("{}={}", p.name, v.toml()))
        .collect();
    base.with_overrides(&sets)
}

/// The values `config` has for the settings of `space` (clamped into their ranges).
pub fn values_of(config: &Config, space: &[Param]) -> Vec<Value> {
    let root = toml::Table::try_from(config).unwrap_or_default();
    space
        .iter()
        .map(|p| {
            let (table, key) = p.name.split_once('.').unwrap_or(("track", &p.name));
            let v = root.get(table).and_then(|t| t.get(key));
            match p.kind {
                Kind::Float { lo, hi } => Value::Float(
                    v.and_then(|x| x.as_float().or(x.as_integer().map(|i| i as f64)))
                        .unwrap_or(lo)
                        .clamp(lo, hi),
                ),
                Kind::Int { lo, hi } => {
                    Value::Int(v.and_then(|x| x.as_integer()).unwrap_or(lo).clamp(lo, hi))
                }
                Kind::Bool => Value::Bool(v.and_then(|x| x.as_bool()).unwrap_or(false)),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The name of the first setting of `space` of the same kind as `like`.
    fn space_of(space: &[Param], like: Kind) -> String {
        let same = |k: &Kind| std::mem::discriminant(k) == std::mem::discriminant(&like);
        space.iter().find(|p| same(&p.kind)).unwrap().name.clone()
    }

    #[test]
    fn both_ends_of_every_range_are_valid_settings_and_the_template_reads_back() {
        let space = default_space();
        for p in &space {
            for u in [0.0, 1.0] {
                let v = p.kind.at(u);
                apply(&Config::default(), std::slice::from_ref(p), &[v])
                    .unwrap_or_else(|e| panic!("{} = {}: {e}", p.name, v.toml()));
            }
        }
        assert_eq!(parse(&template(&space)).unwrap(), {
            let mut s = space.clone();
            s.sort_by(|a, b| a.name.cmp(&b.name));
            s
        });
        assert!(parse("[\"track.nonsense\"]\nkind = \"float\"").is_err());
        assert!(parse("[\"track.high_score\"]\nkind = \"float\"\nlo = 0.0\nhi = 2.0").is_err());
        let refused = |text: &str| parse(text).unwrap_err();
        let hs = "[\"track.high_score\"]\nkind = \"float\"\n";
        let e = refused(&format!("{hs}lo = 0.9\nhi = 0.2"));
        assert!(e.contains("lo 0.9 must not be above hi 0.2"), "{e}");
        let e = refused(&format!("{hs}lo = \"five\""));
        assert!(e.contains("lo = \"five\" is not a number"), "{e}");
        let e = refused(&format!("{hs}low = 0.3\nhigh = 0.5"));
        assert!(
            e.contains("unknown field `high`, expected one of `kind`, `lo`, `hi`"),
            "{e}"
        );
        let int = space_of(&default_space(), Kind::Int { lo: 0, hi: 0 });
        let e = refused(&format!("[\"{int}\"]\nkind = \"int\"\nlo = 10.7"));
        assert!(e.contains("lo = 10.7 is not a whole number"), "{e}");
        let e = refused(&format!("{hs}kind2 = 1"));
        assert!(e.contains("unknown field `kind2`"), "{e}");
        let values = values_of(&Config::default(), &space);
        let again = apply(&Config::default(), &space, &values).unwrap();
        assert_eq!(values_of(&again, &space), values);
    }
}
