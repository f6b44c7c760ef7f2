//! `--sweep key=v1,v2,...`: the swept key and its values, the names of the groups' directories, and
//! sweep.png (fragments and necks against the radial velocity at 40 us, the seeds' spread as error bars).

use std::path::{Path, PathBuf};

use super::report::GroupStats;
use crate::output::plot::{write_png, Panel};

/// A parsed `--sweep key=v1,v2,...`.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    pub key: String,
    /// The values as written (each goes through the config reader as `--set key=value`).
    pub values: Vec<String>,
}

impl Sweep {
    /// Parses `key=v1,v2,...` (the key is checked against a case later, by the config reader).
    pub fn parse(spec: &str) -> Result<Sweep, String> {
        let err = |why: &str| format!("--sweep {spec:?}: {why}");
        let Some((key, values)) = spec.split_once('=') else { return Err(err("expected key=v1,v2,...")) };
        let key = key.trim();
        if key.is_empty() {
            return Err(err("no key before '='"));
        }
        if key == "damage.seed" {
            return Err(err("the seed is swept with --seeds"));
        }
        let values: Vec<String> = values.split(',').map(|v| v.trim().to_string()).collect();
        if values.iter().any(|v| v.is_empty()) {
            return Err(err("an empty value (expected key=v1,v2,...)"));
        }
        if let Some(v) = values.iter().enumerate().find(|(i, v)| values[..*i].contains(v)).map(|(_, v)| v) {
            return Err(err(&format!("the value {v} is listed twice")));
        }
        Ok(Sweep { key: key.to_string(), values })
    }
}

/// A config value as a label (strings as they are, numbers as numbers, anything else as TOML).
pub fn label(v: &serde_json::Value) -> String {
    let text = match v {
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    };
    if text.contains([',', '"', '\n']) { format!("\"{}\"", text.replace('"', "\"\"")) } else { text }
}

/// A config value as a label (see [`label`]).
pub fn toml_label(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// The directory of a group under `out`: one component per grouping key, `<case>` for the case and
/// `<key>=<value>` for a swept key (characters other than letters, digits and `._+=-` as `_`).
pub fn group_dir(out: &Path, keys: &[(String, toml::Value)]) -> PathBuf {
    let clean = |s: String| s.chars().map(|c| if c.is_ascii_alphanumeric() || "._+=-".contains(c) { c } else { '_' }).collect::<String>();
    let mut dir = out.to_path_buf();
    for (k, v) in keys {
        dir.push(clean(if k == "case" { toml_label(v) } else { format!("{k}={}", toml_label(v)) }));
    }
    dir
}

/// `dir/sweep.png`: fragments and necks (mean, the seeds' sample sd as error bars) against the mean radial
/// velocity at 40 us, one curve per value of the keys other than `case` (cases are the points along it).
/// Groups without a velocity (runs that ended before 40 us) are left out, and counted in the title.
pub fn figure(dir: &Path, by: &[String], groups: &[GroupStats]) -> Result<(), String> {
    let series_key = |g: &GroupStats| by.iter().filter(|k| k.as_str() != "case").map(|k| format!("{k} = {}", label(&g.group[k]))).collect::<Vec<_>>().join(", ");
    let mut names: Vec<String> = Vec::new();
    for g in groups {
        let n = series_key(g);
        if !names.contains(&n) {
            names.push(n);
        }
    }
    let left_out = groups.iter().filter(|g| g.distributions["radial_velocity_40us_m_s"].stats.mean.is_none()).count();
    let note = if left_out > 0 { format!(" ({left_out} without a velocity at 40 us left out)") } else { String::new() };
    let panel = |what: &'static str| {
        let mut p = Panel::new(&format!("{what} against expansion speed{note}"), "mean radial velocity at 40 us [m/s]", &format!("{what} (mean, sd over seeds)"));
        for (c, name) in names.iter().enumerate() {
            let (mut pts, mut err) = (Vec::new(), Vec::new());
            for g in groups.iter().filter(|g| &series_key(g) == name) {
                if let (Some(x), Some(y)) = (g.distributions["radial_velocity_40us_m_s"].stats.mean, g.stats[what].mean) {
                    pts.push((x, y));
                    err.push(g.stats[what].sd.unwrap_or(0.0));
                }
            }
            p = p.error_bars(if name.is_empty() { what } else { name }, pts, err, c);
        }
        p
    };
    write_png(dir, "sweep.png", &[panel("fragments"), panel("necks")], 2, (640, 480))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweeps_parse_and_name_their_directories() {
        let s = Sweep::parse("damage.S=300 MPa, 400 MPa").unwrap();
        assert_eq!((s.key.as_str(), s.values.clone()), ("damage.S", vec!["300 MPa".to_string(), "400 MPa".to_string()]));
        assert!(Sweep::parse("damage.S").unwrap_err().contains("expected key=v1,v2"));
        assert!(Sweep::parse("damage.S=1,,2").unwrap_err().contains("empty value"));
        assert!(Sweep::parse("damage.S=1,1").unwrap_err().contains("listed twice"));
        assert!(Sweep::parse("damage.seed=1,2").unwrap_err().contains("--seeds"));
        let keys = [("case".to_string(), toml::Value::from("7kv")), ("kernel.mode".to_string(), toml::Value::from("corrected"))];
        assert_eq!(group_dir(Path::new("o"), &keys), Path::new("o/7kv/kernel.mode=corrected"));
        assert_eq!(group_dir(Path::new("o"), &[("damage.S".into(), toml::Value::Float(3e8))]), Path::new("o/damage.S=300000000.0"));
    }
}
