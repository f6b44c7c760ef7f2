//! The failure log of a run (README "Outputs"): `failures.csv`, one row per failure check in which particles
//! failed, and `first_failure.csv`, the history of the first particle to fail at every output row up to its
//! failure. Which particle fails first is not known in advance, so until the first failure a compact f32
//! record of every particle is kept per output row (thinned to every other row if it outgrows
//! [`HISTORY_BYTES`]) and dropped once the first failed particle's rows are taken from it. The records are
//! spooled to [`SPOOL`] in the run directory, not held in memory (the 366k bar's are 7.3 MB a row); a
//! checkpoint carries a copy of them, so the spool is scratch: removed at the first failure and at the end.

use std::fmt::Write as _;
use std::fs::{File, OpenOptions};
use std::io::{BufReader, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use serde::ser::SerializeSeq;

use super::write_atomic;
use crate::engine::State;
use crate::scene::Scene;

/// Most the per-particle history may hold; beyond it every other row is dropped.
pub const HISTORY_BYTES: usize = 256 << 20;

/// The history's spool in the run directory while a run goes on.
pub const SPOOL: &str = "first_failure.spool";

/// `(ep, epdot, p, s_eq, D)` of one particle, as kept in the history.
type Record = [f32; 5];
const RECORD_BYTES: usize = std::mem::size_of::<Record>();

/// The von Mises equivalent of a deviatoric stress in `State::s` order (xx, yy, zz, xy, yz, xz):
/// `sqrt(1.5 s:s)`.
pub fn s_eq(s: &[f64; 6]) -> f64 {
    let ss = s[0] * s[0] + s[1] * s[1] + s[2] * s[2] + 2.0 * (s[3] * s[3] + s[4] * s[4] + s[5] * s[5]);
    (1.5 * ss).sqrt()
}

fn record(st: &State, i: usize) -> [f64; 5] {
    [st.ep[i], st.epdot[i], st.p[i], s_eq(&st.s[i]), st.d[i]]
}

/// The first failed particle: index, material, and its rows `(t, ep, epdot, p, s_eq, D)`.
#[derive(serde::Serialize, serde::Deserialize)]
struct First {
    particle: usize,
    material: u32,
    rows: Vec<[f64; 6]>,
}

#[derive(serde::Serialize, serde::Deserialize)]
pub struct FailureLog {
    /// `(t, step, new failures, failed in all)` of each check in which particles failed.
    checks: Vec<(f64, u64, u64, u64)>,
    /// Until the first failure: `(t, record of every particle)` per output row.
    history: History,
    first: Option<First>,
}

/// The rows of the history, spooled to `dir/SPOOL`: row `k` (time `times[k]`) is `particles` records at
/// byte `k * particles * RECORD_BYTES`. Serialised (into a checkpoint) as the sequence of `(t, records)`,
/// read from the spool a row at a time; deserialised into `pending`, which [`FailureLog::attach`] spools.
struct History {
    dir: Option<PathBuf>,
    /// [`HISTORY_BYTES`] (smaller in the tests).
    cap: usize,
    times: Vec<f64>,
    particles: usize,
    pending: Vec<(f64, Vec<Record>)>,
}

/// A record from its little-endian bytes.
fn decode(raw: &[u8]) -> Record {
    std::array::from_fn(|q| f32::from_le_bytes(raw[4 * q..4 * q + 4].try_into().unwrap()))
}

impl History {
    fn path(&self) -> PathBuf {
        self.dir.as_deref().expect("failure log without a run directory").join(SPOOL)
    }

    fn row_bytes(&self) -> usize {
        self.particles * RECORD_BYTES
    }

    /// Row `k` of the spool.
    fn row(&self, file: &mut BufReader<File>, k: usize) -> std::io::Result<Vec<Record>> {
        let mut raw = vec![0u8; self.row_bytes()];
        file.seek(SeekFrom::Start((k * self.row_bytes()) as u64))?;
        file.read_exact(&mut raw)?;
        Ok(raw.chunks_exact(RECORD_BYTES).map(decode).collect())
    }

    /// Particle `i`'s record in row `k` of the spool.
    fn record(&self, file: &mut BufReader<File>, k: usize, i: usize) -> std::io::Result<Record> {
        let mut raw = [0u8; RECORD_BYTES];
        file.seek(SeekFrom::Start((k * self.row_bytes() + i * RECORD_BYTES) as u64))?;
        file.read_exact(&mut raw)?;
        Ok(decode(&raw))
    }

    fn append(&mut self, t: f64, recs: &[Record]) -> std::io::Result<()> {
        let mut file = BufWriter::new(OpenOptions::new().create(true).append(true).open(self.path())?);
        for r in recs {
            for x in r {
                file.write_all(&x.to_le_bytes())?;
            }
        }
        file.flush()?;
        self.particles = recs.len();
        self.times.push(t);
        Ok(())
    }

    /// Keeps the first row, every other one and the newest (as the rows go: 0, 2, 4, ..., newest).
    fn thin(&mut self) -> std::io::Result<()> {
        let n = self.times.len();
        let keep: Vec<usize> = (0..n - 1).step_by(2).chain([n - 1]).collect();
        let (from, to) = (self.path(), self.path().with_extension("spool.tmp"));
        {
            let mut src = BufReader::new(File::open(&from)?);
            let mut dst = BufWriter::new(File::create(&to)?);
            let mut raw = vec![0u8; self.row_bytes()];
            for &k in &keep {
                src.seek(SeekFrom::Start((k * self.row_bytes()) as u64))?;
                src.read_exact(&mut raw)?;
                dst.write_all(&raw)?;
            }
            dst.flush()?;
        }
        std::fs::rename(&to, &from)?;
        self.times = keep.iter().map(|&k| self.times[k]).collect();
        Ok(())
    }

    /// Empties the history and removes its spool.
    fn clear(&mut self) -> std::io::Result<()> {
        self.times.clear();
        self.pending.clear();
        match &self.dir {
            Some(dir) => match std::fs::remove_file(dir.join(SPOOL)) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(e),
                _ => Ok(()),
            },
            None => Ok(()),
        }
    }
}

impl Default for History {
    fn default() -> Self {
        History { dir: None, cap: HISTORY_BYTES, times: Vec::new(), particles: 0, pending: Vec::new() }
    }
}

impl serde::Serialize for History {
    fn serialize<S: serde::Serializer>(&self, ser: S) -> Result<S::Ok, S::Error> {
        let mut seq = ser.serialize_seq(Some(self.times.len()))?;
        if !self.times.is_empty() {
            let mut file = BufReader::new(File::open(self.path()).map_err(serde::ser::Error::custom)?);
            for (k, t) in self.times.iter().enumerate() {
                seq.serialize_element(&(t, self.row(&mut file, k).map_err(serde::ser::Error::custom)?))?;
            }
        }
        seq.end()
    }
}

impl<'de> serde::Deserialize<'de> for History {
    fn deserialize<D: serde::Deserializer<'de>>(de: D) -> Result<Self, D::Error> {
        Ok(History { pending: Vec::deserialize(de)?, ..Default::default() })
    }
}

impl FailureLog {
    /// The failure log of a run writing to `dir` (any spool left there by an earlier run is removed).
    pub fn new(dir: &Path) -> std::io::Result<Self> {
        let mut history = History { dir: Some(dir.to_path_buf()), ..Default::default() };
        history.clear()?;
        Ok(FailureLog { checks: Vec::new(), history, first: None })
    }

    /// A log read from a checkpoint goes on in `dir`: its history is spooled there again.
    pub fn attach(&mut self, dir: &Path) -> std::io::Result<()> {
        let pending = std::mem::take(&mut self.history.pending);
        self.history.dir = Some(dir.to_path_buf());
        self.history.clear()?;
        for (t, recs) in pending {
            self.history.append(t, &recs)?;
        }
        Ok(())
    }

    /// At an output row: keeps every particle's record while no particle has failed.
    pub fn output_row(&mut self, st: &State) -> std::io::Result<()> {
        if self.first.is_some() {
            return Ok(());
        }
        let recs: Vec<Record> = (0..st.len()).map(|i| record(st, i).map(|x| x as f32)).collect();
        self.history.append(st.time, &recs)?;
        if self.history.times.len() * self.history.row_bytes() > self.history.cap && self.history.times.len() > 2 {
            self.history.thin()?;
        }
        Ok(())
    }

    /// After a check at `(t, step)` in which the failure count rose from `before` to `total`. At the first
    /// one, `observe` gives the state then: the first failed particle (the lowest index among those failed
    /// by then) takes its rows from the history, and the history is dropped.
    pub fn failed(&mut self, scene: &Scene, t: f64, step: u64, before: u64, total: u64, observe: impl FnOnce() -> State) -> std::io::Result<()> {
        self.checks.push((t, step, total - before, total));
        if self.first.is_some() {
            return Ok(());
        }
        let st = observe();
        let Some(i) = st.failed.iter().position(|&f| f) else { return Ok(()) };
        let mut rows: Vec<[f64; 6]> = Vec::with_capacity(self.history.times.len() + 1);
        if !self.history.times.is_empty() {
            let mut file = BufReader::new(File::open(self.history.path())?);
            for (k, &t) in self.history.times.iter().enumerate() {
                let r = self.history.record(&mut file, k, i)?;
                rows.push([t, r[0] as f64, r[1] as f64, r[2] as f64, r[3] as f64, r[4] as f64]);
            }
        }
        self.history.clear()?;
        let r = record(&st, i);
        rows.push([t, r[0], r[1], r[2], r[3], r[4]]);
        self.first = Some(First { particle: i, material: scene.material[i], rows });
        Ok(())
    }

    /// Writes `failures.csv` and `first_failure.csv` (headers only where nothing failed), and removes the
    /// spool.
    pub fn write(&mut self, dir: &Path) -> std::io::Result<()> {
        let mut text = String::from("t_s,step,new_failures,failed_total\n");
        for (t, step, new, total) in &self.checks {
            let _ = writeln!(text, "{t:e},{step},{new},{total}");
        }
        write_atomic(dir, "failures.csv", text.as_bytes())?;
        let mut text = String::from("t_s,particle,material,ep,epdot,p_Pa,s_eq_Pa,D\n");
        if let Some(f) = &self.first {
            for r in &f.rows {
                let _ = writeln!(text, "{:e},{},{},{:.7e},{:.7e},{:.7e},{:.7e},{:.7e}", r[0], f.particle, f.material, r[1], r[2], r[3], r[4], r[5]);
            }
        }
        write_atomic(dir, "first_failure.csv", text.as_bytes())?;
        self.history.clear()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A state of `n` particles at time `t` whose records are `(t, i, 0, 0, 0)` (ep = t, epdot = i).
    fn state(n: usize, t: f64) -> State {
        State { time: t, u: vec![[0.0; 3]; n], ep: vec![t; n], epdot: (0..n).map(|i| i as f64).collect(), p: vec![0.0; n], s: vec![[0.0; 6]; n], d: vec![0.0; n], failed: vec![false; n], ..Default::default() }
    }

    #[test]
    fn history_spools_thins_and_survives_a_checkpoint() {
        let dir = std::env::temp_dir().join(format!("ringsph-history-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let n = 3;
        let mut log = FailureLog::new(&dir).unwrap();
        log.history.cap = 3 * n * RECORD_BYTES; // thinned beyond 3 rows
        for k in 0..6 {
            log.output_row(&state(n, k as f64)).unwrap();
        }
        // 0,1,2,3 -> 0,2,3; 4 -> 0,2,3,4 -> 0,3,4; 5 -> 0,3,4,5 -> 0,4,5.
        assert_eq!(log.history.times, [0.0, 4.0, 5.0]);
        assert_eq!(std::fs::metadata(dir.join(SPOOL)).unwrap().len() as usize, 3 * n * RECORD_BYTES);
        // Through a checkpoint (postcard, as run/checkpoint.rs) into another directory.
        let bytes = postcard::to_allocvec(&log).unwrap();
        let other = dir.join("resumed");
        std::fs::create_dir_all(&other).unwrap();
        let mut back: FailureLog = postcard::from_bytes(&bytes).unwrap();
        back.attach(&other).unwrap();
        assert_eq!(back.history.times, log.history.times);
        assert_eq!(std::fs::read(other.join(SPOOL)).unwrap(), std::fs::read(dir.join(SPOOL)).unwrap());
        // The first failure takes particle 1's rows (ep = t, epdot = 1) and drops the spool.
        let scene = crate::config::Config::shipped("bar-5k", &["bar.length=\"2 mm\"".to_string()]).unwrap().build_scene();
        let mut last = state(n, 6.0);
        last.failed[1] = true;
        back.failed(&scene, 6.0, 60, 0, 1, || last.clone()).unwrap();
        let rows = &back.first.as_ref().unwrap().rows;
        assert_eq!(rows.iter().map(|r| (r[0], r[1], r[2])).collect::<Vec<_>>(), [(0.0, 0.0, 1.0), (4.0, 4.0, 1.0), (5.0, 5.0, 1.0), (6.0, 6.0, 1.0)]);
        assert!(!other.join(SPOOL).exists());
        log.write(&dir).unwrap();
        assert!(!dir.join(SPOOL).exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn s_eq_of_uniaxial_and_shear() {
        // Uniaxial sigma: s = sigma (2/3, -1/3, -1/3) gives s_eq = sigma.
        let s = [2.0 / 3.0, -1.0 / 3.0, -1.0 / 3.0, 0.0, 0.0, 0.0];
        assert!((s_eq(&s) - 1.0).abs() < 1e-12);
        // Pure shear tau (any off-diagonal slot): s_eq = sqrt(3) tau.
        for k in 3..6 {
            let mut s = [0.0; 6];
            s[k] = 1.0;
            assert!((s_eq(&s) - 3f64.sqrt()).abs() < 1e-12);
        }
    }
}
