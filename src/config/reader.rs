//! A TOML table read key by key, with the dotted path of every key kept for error messages and every key
//! that was not read reported as unknown.

use std::cell::RefCell;
use std::collections::BTreeSet;

use super::units::Dim;

/// A config error: a one-line message naming the key and the value. Exit code 2.
#[derive(Clone, Debug, PartialEq)]
pub struct ConfigError(pub String);

impl std::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ConfigError {}

impl ConfigError {
    /// The message on one line: control characters (a newline in a `--set` value or key) shown escaped.
    pub fn one_line(self) -> ConfigError {
        ConfigError(self.0.chars().map(|c| if c.is_control() { c.escape_debug().to_string() } else { c.to_string() }).collect())
    }
}

pub type Result<T> = std::result::Result<T, ConfigError>;

pub struct Section<'a> {
    path: String,
    table: &'a toml::Table,
    used: RefCell<BTreeSet<String>>,
}

/// How a value is shown in an error: as it was written.
fn shown(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => format!("{s:?}"),
        other => other.to_string(),
    }
}

impl<'a> Section<'a> {
    pub fn new(path: &str, table: &'a toml::Table) -> Self {
        Section { path: path.to_string(), table, used: RefCell::new(BTreeSet::new()) }
    }

    pub fn key(&self, k: &str) -> String {
        if self.path.is_empty() { k.to_string() } else { format!("{}.{k}", self.path) }
    }

    fn get(&self, k: &str) -> Option<&'a toml::Value> {
        self.used.borrow_mut().insert(k.to_string());
        self.table.get(k)
    }

    pub fn error(&self, k: &str, v: &toml::Value, why: &str) -> ConfigError {
        ConfigError(format!("{} = {}: {why}", self.key(k), shown(v)))
    }

    /// An error about key `k` whose value was read as `x`, showing the value as written where it was.
    pub fn error_at(&self, k: &str, x: f64, why: &str) -> ConfigError {
        let v = self.table.get(k).cloned().unwrap_or(toml::Value::Float(x));
        self.error(k, &v, why)
    }

    /// A physical quantity: a number (SI) or a string with a unit of `dim`.
    pub fn quantity(&self, k: &str, dim: Dim, default: f64) -> Result<f64> {
        let Some(v) = self.get(k) else { return Ok(default) };
        let x = match v {
            toml::Value::Float(x) => *x,
            toml::Value::Integer(i) => *i as f64,
            toml::Value::String(s) => dim.parse(s).map_err(|e| self.error(k, v, &e))?,
            _ => return Err(self.error(k, v, "expected a number or a \"number unit\" string")),
        };
        if !x.is_finite() {
            return Err(self.error(k, v, "must be finite"));
        }
        Ok(x)
    }

    /// A quantity that must satisfy `ok`, described by `rule` in the error ("must be positive").
    pub fn checked(&self, k: &str, dim: Dim, default: f64, ok: impl Fn(f64) -> bool, rule: &str) -> Result<f64> {
        let x = self.quantity(k, dim, default)?;
        if !ok(x) {
            let v = self.table.get(k).cloned().unwrap_or(toml::Value::Float(x));
            return Err(self.error(k, &v, rule));
        }
        Ok(x)
    }

    pub fn positive(&self, k: &str, dim: Dim, default: f64) -> Result<f64> {
        self.checked(k, dim, default, |x| x > 0.0, "must be positive")
    }

    pub fn non_negative(&self, k: &str, dim: Dim, default: f64) -> Result<f64> {
        self.checked(k, dim, default, |x| x >= 0.0, "must not be negative")
    }

    pub fn boolean(&self, k: &str, default: bool) -> Result<bool> {
        match self.get(k) {
            None => Ok(default),
            Some(toml::Value::Boolean(b)) => Ok(*b),
            Some(v) => Err(self.error(k, v, "expected true or false")),
        }
    }

    pub fn integer(&self, k: &str, default: u64) -> Result<u64> {
        match self.get(k) {
            None => Ok(default),
            Some(toml::Value::Integer(i)) if *i >= 0 => Ok(*i as u64),
            Some(v) => Err(self.error(k, v, "expected a non-negative integer")),
        }
    }

    pub fn string(&self, k: &str) -> Result<Option<String>> {
        match self.get(k) {
            None => Ok(None),
            Some(toml::Value::String(s)) => Ok(Some(s.clone())),
            Some(v) => Err(self.error(k, v, "expected a string")),
        }
    }

    /// A string that must be one of `choices`.
    pub fn choice(&self, k: &str, choices: &[&str], default: &str) -> Result<String> {
        let s = self.string(k)?.unwrap_or_else(|| default.to_string());
        if choices.contains(&s.as_str()) {
            Ok(s)
        } else {
            Err(self.error(k, &toml::Value::String(s), &format!("expected one of {}", choices.join(", "))))
        }
    }

    /// The raw value of a key (marks it read).
    pub fn raw(&self, k: &str) -> Option<&'a toml::Value> {
        self.get(k)
    }

    /// A sub-table; an absent one reads as empty.
    pub fn section(&self, k: &str, empty: &'a toml::Table) -> Result<Section<'a>> {
        match self.get(k) {
            None => Ok(Section::new(&self.key(k), empty)),
            Some(toml::Value::Table(t)) => Ok(Section::new(&self.key(k), t)),
            Some(v) => Err(self.error(k, v, "expected a table")),
        }
    }

    /// Whether the table has the key (does not mark it read).
    pub fn has(&self, k: &str) -> bool {
        self.table.contains_key(k)
    }

    /// The full dotted key of the first value under key `k` (`k` itself where it holds no table), as the
    /// user wrote it: `--set no.such.key=1` is named `no.such.key`, not `no`.
    pub fn leaf_key(&self, k: &str) -> String {
        let mut key = self.key(k);
        let mut v = self.table.get(k);
        while let Some(toml::Value::Table(t)) = v {
            let Some((sub, next)) = t.iter().next() else { break };
            key = format!("{key}.{sub}");
            v = Some(next);
        }
        key
    }

    /// Fails on the first key that was never read, naming its full dotted key.
    pub fn finish(&self) -> Result<()> {
        let used = self.used.borrow();
        match self.table.keys().find(|k| !used.contains(*k)) {
            Some(k) if self.leaf_key(k) != self.key(k) => {
                Err(ConfigError(format!("{}: unknown key ({}: no such table)", self.leaf_key(k), self.key(k))))
            }
            Some(k) => Err(ConfigError(format!("{}: unknown key", self.key(k)))),
            None => Ok(()),
        }
    }
}
