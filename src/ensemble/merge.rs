//! The pieces of an ensemble or sweep: finished run directories (config.toml + summary.json), found by
//! walking directories, checked to belong together, and grouped by case and swept key.

use std::path::{Path, PathBuf};

use super::Error;

/// One finished run: its directory, its resolved case (config.toml) and its summary.json.
#[derive(Clone, Debug)]
pub struct Member {
    pub dir: PathBuf,
    pub config: toml::Table,
    pub summary: serde_json::Value,
    /// `damage.seed` of its config.
    pub seed: u64,
}

impl Member {
    /// Reads the run directory `dir`.
    pub fn read(dir: &Path) -> Result<Member, Error> {
        let read = |name: &str| std::fs::read_to_string(dir.join(name)).map_err(|e| Error::Io(format!("{}: {e}", dir.join(name).display())));
        let bad = |name: &str, why: String| Error::Refused(format!("{}: {why}", dir.join(name).display()));
        let config: toml::Table = toml::from_str(&read("config.toml")?).map_err(|e| bad("config.toml", e.message().to_string()))?;
        let summary: serde_json::Value = serde_json::from_str(&read("summary.json")?).map_err(|e| bad("summary.json", e.to_string()))?;
        let seed = match value_at(&config, "damage.seed") {
            Some(toml::Value::Integer(s)) if s >= 0 => s as u64,
            _ => return Err(bad("config.toml", "no damage.seed".into())),
        };
        Ok(Member { dir: dir.to_path_buf(), config, summary, seed })
    }

    /// The summary's string field `key` (`version`, `engine`, `case`).
    pub fn text(&self, key: &str) -> Result<&str, Error> {
        self.summary.get(key).and_then(|v| v.as_str()).ok_or_else(|| {
            let why = if key == "version" { " (written by a ringsph before 0.1.0's ensembles)" } else { "" };
            Error::Refused(format!("{}: no {key}{why}", self.dir.join("summary.json").display()))
        })
    }
}

/// The value at a dotted key of a TOML table.
pub fn value_at(t: &toml::Table, key: &str) -> Option<toml::Value> {
    let mut parts = key.split('.');
    let mut v = t.get(parts.next()?)?;
    for p in parts {
        v = v.as_table()?.get(p)?;
    }
    Some(v.clone())
}

fn remove_at(t: &mut toml::Table, key: &str) {
    match key.split_once('.') {
        None => {
            t.remove(key);
        }
        Some((head, rest)) => {
            if let Some(toml::Value::Table(sub)) = t.get_mut(head) {
                remove_at(sub, rest);
            }
        }
    }
}

/// The first dotted key at which two tables differ, with the two values (`None`: absent).
fn first_difference(a: &toml::Table, b: &toml::Table, prefix: &str) -> Option<(String, Option<toml::Value>, Option<toml::Value>)> {
    let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
    keys.sort();
    keys.dedup();
    for k in keys {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match (a.get(k), b.get(k)) {
            (Some(toml::Value::Table(x)), Some(toml::Value::Table(y))) => {
                if let Some(d) = first_difference(x, y, &key) {
                    return Some(d);
                }
            }
            (x, y) if x != y => return Some((key, x.cloned(), y.cloned())),
            _ => {}
        }
    }
    None
}

/// The run directories under `dirs`: each directory holding config.toml and summary.json is one (not
/// searched further); others are searched, in name order.
pub fn collect(dirs: &[PathBuf]) -> Result<Vec<Member>, Error> {
    fn walk(dir: &Path, found: &mut Vec<Member>) -> Result<(), Error> {
        if dir.join("config.toml").is_file() && dir.join("summary.json").is_file() {
            found.push(Member::read(dir)?);
            return Ok(());
        }
        let entries = std::fs::read_dir(dir).map_err(|e| Error::Io(format!("{}: {e}", dir.display())))?;
        let mut subs: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_dir()).collect();
        subs.sort();
        for s in subs {
            walk(&s, found)?;
        }
        Ok(())
    }
    let mut found = Vec::new();
    for d in dirs {
        if !d.is_dir() {
            return Err(Error::Refused(format!("merge: {}: no such directory", d.display())));
        }
        walk(d, &mut found)?;
    }
    if found.is_empty() {
        let names: Vec<String> = dirs.iter().map(|d| d.display().to_string()).collect();
        return Err(Error::Refused(format!("merge: no run directories (config.toml with summary.json) under {}", names.join(", "))));
    }
    Ok(found)
}

/// The runs of one ensemble: one value of each grouping key, seeds ascending.
#[derive(Clone, Debug)]
pub struct Group {
    /// `(key, value)` for each grouping key (`case`, a swept key), as config.toml has it.
    pub keys: Vec<(String, toml::Value)>,
    pub members: Vec<Member>,
}

impl Group {
    /// The directory of this group under a sweep's output (`<case>/<key>=<value>`; the ensemble's own
    /// directory without grouping keys).
    pub fn dir(&self, out: &Path) -> PathBuf {
        super::sweep::group_dir(out, &self.keys)
    }
}

/// A sort key of a config value: numbers by value, then everything else by its text.
fn order(v: &toml::Value) -> (u8, f64, String) {
    match v {
        toml::Value::Integer(i) => (0, *i as f64, String::new()),
        toml::Value::Float(x) => (0, *x, String::new()),
        toml::Value::String(s) => (1, 0.0, s.clone()),
        other => (2, 0.0, other.to_string()),
    }
}

/// Checks that `members` belong together and groups them by the values of `by` (config keys; `case` for
/// a sweep over cases). Runs of one group may differ only in `damage.seed`; runs of one case only in it
/// and the keys of `by`; every run must be of one crate version and one engine. Groups come sorted by
/// their values, members by seed.
pub fn group(mut members: Vec<Member>, by: &[String]) -> Result<Vec<Group>, Error> {
    let refuse = |s: String| Err(Error::Refused(format!("merge: {s}")));
    if let Some(k) = by.iter().find(|k| k.as_str() == "damage.seed") {
        return refuse(format!("--by {k}: the seed is what an ensemble varies, not a sweep key"));
    }
    let first = members[0].clone();
    let (version, engine) = (first.text("version")?.to_string(), first.text("engine")?.to_string());
    let by_case = by.iter().any(|k| k == "case");
    let base = |m: &Member| {
        let mut t = m.config.clone();
        remove_at(&mut t, "damage.seed");
        for k in by.iter().filter(|k| k.as_str() != "case") {
            remove_at(&mut t, k);
        }
        t
    };
    let mut bases: Vec<(String, toml::Table, PathBuf)> = Vec::new();
    for m in &members {
        let (d, d0) = (m.dir.display(), first.dir.display());
        if m.text("version")? != version {
            return refuse(format!("runs of different versions: {} in {d} and {version} in {d0}", m.text("version")?));
        }
        if m.text("engine")? != engine {
            return refuse(format!("runs of different engines: {} in {d} and {engine} in {d0}", m.text("engine")?));
        }
        for k in by {
            if value_at(&m.config, k).is_none() {
                return refuse(format!("--by {k}: no such key in {}", m.dir.join("config.toml").display()));
            }
        }
        let case = m.config.get("case").and_then(|c| c.as_str()).unwrap_or_default().to_string();
        let b = base(m);
        let same = bases.iter().find(|(c, _, _)| !by_case || *c == case);
        if let Some((c, b0, dir0)) = same {
            if let Some((key, x, y)) = first_difference(&b, b0, "") {
                let dir0 = dir0.display();
                if key == "case" {
                    return refuse(format!("runs of different cases: {case} in {d} and {c} in {dir0} (a sweep over cases: merge --by case)"));
                }
                let shown = |v: Option<toml::Value>| v.map_or("absent".to_string(), |v| v.to_string());
                let allowed = if by.is_empty() { "damage.seed".to_string() } else { format!("damage.seed and {}", by.join(", ")) };
                return refuse(format!(
                    "runs that differ in {key}: {} in {d} and {} in {dir0}; only {allowed} may differ (a sweep of it: merge --by {key})",
                    shown(x),
                    shown(y)
                ));
            }
        } else {
            bases.push((case, b, m.dir.clone()));
        }
    }
    members.sort_by(|a, b| a.seed.cmp(&b.seed).then_with(|| a.dir.cmp(&b.dir)));
    let mut groups: Vec<Group> = Vec::new();
    for m in members {
        let keys: Vec<(String, toml::Value)> = by.iter().map(|k| (k.clone(), value_at(&m.config, k).expect("checked"))).collect();
        match groups.iter_mut().find(|g| g.keys == keys) {
            Some(g) => {
                if let Some(other) = g.members.iter().find(|o| o.seed == m.seed) {
                    return refuse(format!("seed {} twice: in {} and {}", m.seed, other.dir.display(), m.dir.display()));
                }
                g.members.push(m);
            }
            None => groups.push(Group { keys, members: vec![m] }),
        }
    }
    groups.sort_by(|a, b| {
        let ka = a.keys.iter().map(|(_, v)| order(v));
        let kb = b.keys.iter().map(|(_, v)| order(v));
        ka.zip(kb).map(|(x, y)| x.0.cmp(&y.0).then(x.1.total_cmp(&y.1)).then_with(|| x.2.cmp(&y.2))).find(|o| o.is_ne()).unwrap_or(std::cmp::Ordering::Equal)
    });
    Ok(groups)
}
