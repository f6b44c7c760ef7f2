//! The config reader fed random and mutated cases (fixed seed, fixed count): the shipped cases with keys
//! deleted, renamed or given wrong values (wrong types, negative, NaN, huge, empty, wrong units), sections
//! replaced or duplicated, random TOML and random `--set` overrides. It never panics; every rejection is one
//! line naming the full dotted key the user wrote (`--set no.such.key=1` names `no.such.key`, not `no`);
//! mutations that only rewrite a value in another accepted form load as the same case.
//!
//! rand_chacha (already a dependency) rather than proptest: a fixed stream of cases, no shrinking needed,
//! since each failure prints the whole case.

mod common;

use std::panic::{catch_unwind, AssertUnwindSafe};

use rand::seq::IndexedRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use ringsph::config::{case_names, Config, ConfigError, SHIPPED};

/// Cases per mutation family.
const CASES: usize = 600;

/// Every leaf of a table as (dotted path, value).
fn leaves(t: &toml::Table, prefix: &str, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in t {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            toml::Value::Table(sub) => leaves(sub, &key, out),
            _ => out.push((key, v.clone())),
        }
    }
}

fn leaf_paths(t: &toml::Table) -> Vec<String> {
    let mut out = vec![];
    leaves(t, "", &mut out);
    out.into_iter().map(|(k, _)| k).collect()
}

/// The table holding dotted `key`, and its last part.
fn parent_of<'a>(root: &'a mut toml::Table, key: &str) -> (&'a mut toml::Table, String) {
    let parts: Vec<&str> = key.split('.').collect();
    let mut t = root;
    for p in &parts[..parts.len() - 1] {
        t = t.get_mut(*p).and_then(|v| v.as_table_mut()).expect("a table on the path");
    }
    (t, parts[parts.len() - 1].to_string())
}

/// Does `msg` name `key` as a whole dotted key (not as a prefix or a part of a longer one)?
fn names(msg: &str, key: &str) -> bool {
    let word = |c: char| c.is_alphanumeric() || c == '_';
    msg.match_indices(key).any(|(i, _)| {
        let before = !msg[..i].chars().next_back().is_some_and(|c| word(c) || c == '.');
        let mut rest = msg[i + key.len()..].chars();
        let after = match rest.next() {
            None => true,
            Some('.') => !rest.next().is_some_and(word),
            Some(c) => !word(c),
        };
        before && after
    })
}

/// A value that a case may or may not accept: wrong types, signs, non-finite, huge, tiny, empty, units.
fn odd_value(rng: &mut ChaCha8Rng) -> toml::Value {
    use toml::Value as V;
    let strings = [
        "", " ", "abc", "-1 mm", "3 us", "1e2147483647 GPa", "1e-2147483648 mm", "nan mm", "inf m", "1e400 m", "1 furlong",
        "0.5 %", "5 kV", "12 uF", "300 nH", "20 mOhm", "7", "-7", "1e-320", "corrected", "shepard", "paper", "stabilised",
        "model3", "model0", "bar", "ring", "circuit", "table", "none", "continuous", "recompute", "true", "0x10", "1_000",
        "µm", "15.5mm", "1..2 mm", "1e mm", "e5 mm", "--1 m", "1 mm mm",
    ];
    match rng.random_range(0..10) {
        0 => V::Float([f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -0.0, 1e308, -1e308, 5e-324, 1e-320][rng.random_range(0..8)]),
        1 => V::Integer([0, -1, 1, 2, 3, i64::MAX, i64::MIN, 1 << 40, 17][rng.random_range(0..9)]),
        2 => V::Float(rng.random_range(-2.0..2.0)),
        3 => V::Float(10f64.powi(rng.random_range(-30..30)) * if rng.random_bool(0.3) { -1.0 } else { 1.0 }),
        4 => V::Boolean(rng.random_bool(0.5)),
        5 => V::Array(vec![V::Integer(1), V::String("2 mm".into())]),
        6 => {
            let mut t = toml::Table::new();
            t.insert("x".into(), V::Integer(1));
            V::Table(t)
        }
        7 => V::Table(toml::Table::new()),
        _ => V::String(strings.choose(rng).unwrap().to_string()),
    }
}

/// A TOML literal for `--set` (sometimes not TOML at all: the reader takes it as a string).
fn odd_literal(rng: &mut ChaCha8Rng) -> String {
    if rng.random_bool(0.2) {
        return ["", "[", "{", "\"", "1\nx = 2", "a b", "=", "'1 mm'", "1 mm", "nan", "-inf", "1e999", "99999999999999999999"][rng.random_range(0..13)].into();
    }
    match odd_value(rng) {
        toml::Value::String(s) => format!("{s:?}"),
        v => {
            let mut t = toml::Table::new();
            t.insert("v".into(), v);
            toml::to_string(&t).map(|s| s.trim_start_matches("v = ").trim().to_string()).unwrap_or_else(|_| "1".into())
        }
    }
}

/// A key nobody reads, at some depth.
fn junk_key(rng: &mut ChaCha8Rng, known: &[String]) -> String {
    let words = ["zq", "lenght", "no", "such", "key", "bar", "ring", "loading", "coil", "x_y", "Dc", "time"];
    let base = match rng.random_range(0..3) {
        0 => String::new(),
        _ => {
            let k = known.choose(rng).unwrap();
            k.rsplit_once('.').map(|(p, _)| p.to_string()).unwrap_or_default()
        }
    };
    let extra: Vec<&str> = (0..rng.random_range(1..4)).map(|_| *words.choose(rng).unwrap()).collect();
    let tail = format!("zz{}", extra.join("."));
    let key = if base.is_empty() { tail } else { format!("{base}.{tail}") };
    if known.contains(&key) { format!("{key}_q") } else { key }
}

/// What a case loading gave: panics are failures of the test, rejections are checked by the caller.
fn guarded(what: &str, load: impl FnOnce() -> Result<Config, ConfigError>) -> Result<Config, String> {
    match catch_unwind(AssertUnwindSafe(load)) {
        Ok(Ok(c)) => {
            // What loads also resolves, and the resolved case reads back as itself.
            let back = Config::from_table(&toml::from_str(&c.to_toml()).unwrap(), "x");
            assert_eq!(back.as_ref(), Ok(&c), "{what}: the resolved config does not read back");
            Ok(c)
        }
        Ok(Err(e)) => {
            assert_eq!(e.0.trim().lines().count(), 1, "{what}: a rejection is one line: {:?}", e.0);
            assert!(!e.0.trim().is_empty(), "{what}: empty rejection");
            Err(e.0)
        }
        Err(_) => panic!("{what}: the config reader panicked"),
    }
}

#[derive(Default, Debug)]
struct Tally {
    accepted: usize,
    rejected: usize,
}

impl Tally {
    fn add<T>(&mut self, r: &Result<T, String>) {
        if r.is_ok() { self.accepted += 1 } else { self.rejected += 1 }
    }
}

/// One written value, key renamed, key deleted or section replaced per case, through `load_prepared` (the
/// path `--case NAME` takes).
#[test]
fn mutated_shipped_cases_never_panic_and_name_the_key() {
    let t0 = std::time::Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed);
    let mut tally = [Tally::default(), Tally::default(), Tally::default(), Tally::default()];
    for n in 0..4 * CASES {
        let (name, text) = SHIPPED[rng.random_range(0..SHIPPED.len())];
        let table: toml::Table = toml::from_str(text).unwrap();
        let paths = leaf_paths(&table);
        let key = paths.choose(&mut rng).unwrap().clone();
        let family = n % 4;
        let (written, what): (Option<String>, String);
        let mut mutated = table.clone();
        match family {
            // A written value.
            0 => {
                let v = odd_value(&mut rng);
                let (t, last) = parent_of(&mut mutated, &key);
                what = format!("{name}: {key} = {v:?}");
                t.insert(last, v);
                written = Some(key.clone());
            }
            // A key renamed (a typo): the new name is what the user wrote.
            1 => {
                let (t, last) = parent_of(&mut mutated, &key);
                let v = t.remove(&last).unwrap();
                let new = match rng.random_range(0..3) {
                    0 => format!("{last}x"),
                    1 => last.to_uppercase() + "_",
                    _ => format!("{}{}", &last[..last.len() - 1], "q"),
                };
                let new = if t.contains_key(&new) { format!("{new}_") } else { new };
                let full = key.rsplit_once('.').map(|(p, _)| format!("{p}.{new}")).unwrap_or(new.clone());
                t.insert(new, v);
                what = format!("{name}: {key} renamed {full}");
                written = Some(full);
            }
            // A key deleted: the case falls back to the default; a rejection names a key still written.
            2 => {
                let (t, last) = parent_of(&mut mutated, &key);
                t.remove(&last);
                what = format!("{name}: {key} deleted");
                written = None;
            }
            // A section replaced by a value, or a junk key inserted at some depth.
            _ => {
                let sections: Vec<&String> = table.iter().filter(|(_, v)| v.is_table()).map(|(k, _)| k).collect();
                if rng.random_bool(0.5) {
                    let s = sections.choose(&mut rng).unwrap().to_string();
                    let v = odd_value(&mut rng);
                    what = format!("{name}: [{s}] replaced by {v:?}");
                    mutated.insert(s.clone(), v);
                    written = Some(s);
                } else {
                    let junk = junk_key(&mut rng, &paths);
                    what = format!("{name}: junk key {junk}");
                    ringsph::config::apply_override(&mut mutated, &format!("{junk}=1")).unwrap();
                    written = Some(junk);
                }
            }
        }
        let replaced = mutated.clone();
        let r = guarded(&what, || Config::load_prepared(None, name, &[], |t| *t = replaced));
        if let Err(msg) = &r {
            match &written {
                // A written value that is a table can be rejected for a key inside it.
                // A written value that is a table can be rejected for a key inside it; a typo'd key can be
                // rejected for the default that the key it meant then takes (naming that key).
                Some(k) => assert!(
                    names(msg, k)
                        || leaf_paths(&mutated).iter().any(|p| p.starts_with(&format!("{k}.")) && names(msg, p))
                        || (family == 1 && (names(msg, &key) || leaf_paths(&mutated).iter().any(|p| names(msg, p)))),
                    "{what}: {msg:?} does not name {k}"
                ),
                None => assert!(leaf_paths(&mutated).iter().any(|p| names(msg, p)), "{what}: {msg:?} names no key of the case"),
            }
        }
        tally[family].add(&r);
    }
    println!("families (value, rename, delete, section/junk): {tally:?} in {:.2} s", t0.elapsed().as_secs_f64());
    // Renames and junk keys are always unknown keys; wrong values are mostly refused, some loaded.
    assert_eq!(tally[1].accepted, 0, "a renamed key must be refused as unknown");
    assert!(tally[0].rejected > CASES / 2 && tally[0].accepted > 0, "{:?}", tally[0]);
    assert!(tally[2].accepted > CASES / 2, "most deletions fall back to a default: {:?}", tally[2]);
}

/// Random `--set` overrides (1 to 3) on a shipped case: known keys with odd values, junk keys, bad syntax.
/// A rejection names one of the keys set (or quotes the whole assignment).
#[test]
fn random_overrides_never_panic_and_name_the_key() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x0fe7);
    let mut known: Vec<String> = vec![];
    for name in case_names() {
        let resolved: toml::Table = toml::from_str(&Config::shipped(&name, &[]).unwrap().to_toml()).unwrap();
        known.extend(leaf_paths(&resolved));
    }
    known.sort();
    known.dedup();
    let mut tally = Tally::default();
    for _ in 0..CASES {
        let name = case_names().choose(&mut rng).unwrap().clone();
        let sets: Vec<String> = (0..rng.random_range(1..4))
            .map(|_| {
                let key = match rng.random_range(0..6) {
                    0 => junk_key(&mut rng, &known),
                    1 => ["", ".", "a..b", "bar.", ".bar", " = "][rng.random_range(0..6)].to_string(),
                    _ => known.choose(&mut rng).unwrap().clone(),
                };
                if rng.random_bool(0.05) { key } else { format!("{key}={}", odd_literal(&mut rng)) }
            })
            .collect();
        let what = format!("--case {name} {}", sets.iter().map(|s| format!("--set {s:?}")).collect::<Vec<_>>().join(" "));
        let r = guarded(&what, || Config::shipped(&name, &sets));
        if let Err(msg) = &r {
            let ok = sets.iter().any(|s| {
                let key = s.split_once('=').map(|(k, _)| k.trim()).unwrap_or(s);
                msg.contains(&ConfigError(format!("--set {s}")).one_line().0) || (!key.is_empty() && names(msg, key))
                    || known.iter().any(|k| k.starts_with(&format!("{key}.")) && names(msg, k))
            });
            assert!(ok, "{what}: {msg:?} names none of the keys set");
        }
        tally.add(&r);
    }
    println!("random overrides: {tally:?}");
    assert!(tally.rejected > CASES / 2 && tally.accepted > 0, "{tally:?}");
}

/// `--set no.such.key=1` names `no.such.key`; a key under a value names the assignment.
#[test]
fn unknown_nested_keys_are_named_in_full() {
    let e = Config::shipped("bar-5k", &["no.such.key=1".into()]).unwrap_err().0;
    assert_eq!(e, "no.such.key: unknown key (no: no such table)");
    let e = Config::shipped("bar-5k", &["bar.zz.deep=1".into()]).unwrap_err().0;
    assert_eq!(e, "bar.zz.deep: unknown key (bar.zz: no such table)");
    let e = Config::shipped("7kv", &["bar.length=1".into()]).unwrap_err().0;
    assert!(e.starts_with("bar.length: a table for a bar in a ring case"), "{e}");
    let e = Config::shipped("bar-5k", &["bar.length.x=1".into()]).unwrap_err().0;
    assert!(e.contains("bar.length.x=1") && e.contains("bar.length is not a table"), "{e}");
    // A value with a newline is one value (read as a string), not a second key slipped in.
    let e = Config::shipped("bar-5k", &["time.end=1\nx = 2".into()]).unwrap_err().0;
    assert!(e.starts_with("time.end = \"1\\nx = 2\""), "{e}");
    let e = Config::shipped("bar-5k", &["case=../x".into()]).unwrap_err().0;
    assert_eq!(e, "case = \"../x\": must be a non-empty name without path separators");
    let e = Config::shipped("bar-5k", &["material.Tr=2000".into()]).unwrap_err().0;
    assert!(e.contains("material.Tm") && e.contains("material.Tr"), "{e}");
}

/// Whole texts: duplicated sections and keys, and random TOML-ish text, through `Config::load` (a file).
#[test]
fn random_and_duplicated_texts_never_panic() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x7e47);
    let dir = common::scratch("config-fuzz");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("case.toml");
    let tokens = ["[bar]", "[ring]", "[loading.coil]", "[[bar]]", "\n", "=", " = ", "length", "dx", "scene", "\"ring\"", "\"3 mm\"", "1", "-1e9", "nan", "inf", "true", "[", "]", "{", "}", ",", ".", "#", "\"", "'", "x", "model", "\"model9\"", "[material]", "Tm", "0"];
    let (mut parsed, mut loaded) = (0, 0);
    for n in 0..CASES {
        let (name, text) = SHIPPED[rng.random_range(0..SHIPPED.len())];
        let text = if n % 2 == 0 {
            // Duplicate a section header (with one line of it) or a key line.
            let lines: Vec<&str> = text.lines().collect();
            let k = rng.random_range(0..lines.len());
            let pick = lines.iter().skip(k).find(|l| l.starts_with('[') || l.contains(" = ")).unwrap_or(&lines[0]);
            format!("{text}\n{pick}\n{}\n", lines.iter().skip(k + 1).find(|l| l.contains(" = ")).unwrap_or(&""))
        } else {
            (0..rng.random_range(1..40)).map(|_| *tokens.choose(&mut rng).unwrap()).collect::<Vec<_>>().join(if rng.random_bool(0.5) { " " } else { "" })
        };
        std::fs::write(&path, &text).unwrap();
        let what = format!("{name}: text {text:?}");
        let r = guarded(&what, || Config::load(&path, &[]));
        let table = toml::from_str::<toml::Table>(&text);
        match (&r, &table) {
            (Err(msg), Err(_)) => assert!(msg.starts_with(&path.display().to_string()), "{what}: a TOML error names the file: {msg:?}"),
            (Err(msg), Ok(t)) => assert!(leaf_paths(t).iter().any(|p| names(msg, p)) || t.keys().any(|k| names(msg, k)), "{what}: {msg:?} names no key"),
            (Ok(_), Err(e)) => panic!("{what}: loaded text that is not TOML ({e})"),
            (Ok(_), Ok(_)) => loaded += 1,
        }
        parsed += table.is_ok() as usize;
    }
    let _ = std::fs::remove_dir_all(&dir);
    println!("texts: {parsed} of {CASES} TOML, {loaded} loaded");
    assert!(parsed > CASES / 10 && loaded > 0, "the generator should make TOML that reaches the reader");
}

/// Valid rewrites load as the same case: a value in another accepted unit or spelling, and every key of
/// the resolved config set to its own value with `--set`.
#[test]
fn valid_rewrites_load_as_the_same_case() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x600d);
    // (unit, another unit, decimal exponent from the first to the second)
    let swaps = [("mm", "um", 3), ("mm", "m", -3), ("mm", "cm", -1), ("us", "ns", 3), ("us", "s", -6), ("us", "ms", -3), ("m/s", "km/s", -3), ("kV", "V", 3)];
    let mut checked = 0;
    for (name, text) in SHIPPED {
        let want = Config::shipped(name, &[]).unwrap();
        let table: toml::Table = toml::from_str(text).unwrap();
        let mut all = vec![];
        leaves(&table, "", &mut all);
        for (key, v) in &all {
            let Some(s) = v.as_str() else { continue };
            let Some((num, unit)) = s.split_once(' ') else { continue };
            let mut forms = vec![format!("  {num}   {unit} ")];
            if !num.contains('e') {
                forms.push(format!("{num}e0 {unit}"));
            }
            if !unit.starts_with(|c: char| c.is_ascii_digit()) {
                forms.push(format!("{num}{unit}"));
            }
            forms.extend(swaps.iter().filter(|w| w.0 == unit && !num.contains('e')).map(|w| format!("{num}e{} {}", w.2, w.1)));
            let form = forms.choose(&mut rng).unwrap();
            let got = Config::shipped(name, &[format!("{key}={form:?}")]).unwrap_or_else(|e| panic!("{name}: {key} = {form:?}: {e}"));
            assert_eq!(got, want, "{name}: {key} = {form:?}");
            checked += 1;
        }
        let resolved: toml::Table = toml::from_str(&want.to_toml()).unwrap();
        let mut all = vec![];
        leaves(&resolved, "", &mut all);
        // (`model.*`: a shipped case writes `model = "modelN"`, which takes no sub-keys.)
        for (key, v) in all.into_iter().filter(|(k, _)| !k.starts_with("model.")) {
            let mut t = toml::Table::new();
            t.insert("v".into(), v);
            let literal = toml::to_string(&t).unwrap().trim().trim_start_matches("v = ").to_string();
            let got = Config::shipped(name, &[format!("{key}={literal}")]).unwrap_or_else(|e| panic!("{name}: --set {key}={literal}: {e}"));
            assert_eq!(got, want, "{name}: --set {key}={literal}");
            checked += 1;
        }
    }
    println!("{checked} valid rewrites loaded as the same case");
    assert!(checked > 200);
}

/// `--case NAME` works from any current directory (the cases are embedded): one step of each shipped
/// ring and bar case, cwd = an empty temporary directory.
#[test]
fn shipped_cases_run_from_an_empty_directory() {
    let cwd = common::scratch("empty-cwd");
    std::fs::create_dir_all(&cwd).unwrap();
    for (case, sets) in [("bar-5k", &["bar.length=\"3 mm\""][..]), ("ring-elastic", &["ring.dx=\"0.25 mm\"", "ring.height=\"0.5 mm\""][..])] {
        let out = cwd.join(format!("out-{case}"));
        let mut cmd = common::cli();
        cmd.current_dir(&cwd).args(["--case", case, "--engine", "cpu", "--quiet", "--steps", "1", "--out"]).arg(&out);
        for s in sets {
            cmd.args(["--set", s]);
        }
        let o = cmd.output().unwrap();
        assert!(o.status.success(), "{case}: {}", String::from_utf8_lossy(&o.stderr));
        let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
        assert_eq!((summary["case"].as_str(), summary["steps"].as_u64()), (Some(case), Some(1)));
    }
    assert!(!cwd.join("configs").exists());
    let _ = std::fs::remove_dir_all(&cwd);
}
