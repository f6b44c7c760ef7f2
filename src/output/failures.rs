//! The failure log of a run (README "Outputs"): `failures.csv`, one row per failure check in which particles
//! failed, and `first_failure.csv`, the history of the first particle to fail at every output row up to its
//! failure. Which particle fails first is not known in advance, so until the first failure a compact f32
//! record of every particle is kept per output row (thinned to every other row if it outgrows
//! [`HISTORY_BYTES`]) and dropped once the first failed particle's rows are taken from it.

use std::fmt::Write as _;
use std::path::Path;

use super::write_atomic;
use crate::engine::State;
use crate::scene::Scene;

/// Most memory the per-particle history may hold; beyond it every other row is dropped.
pub const HISTORY_BYTES: usize = 256 << 20;

/// `(ep, epdot, p, s_eq, D)` of one particle, as kept in the history.
type Record = [f32; 5];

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

#[derive(Default, serde::Serialize, serde::Deserialize)]
pub struct FailureLog {
    /// `(t, step, new failures, failed in all)` of each check in which particles failed.
    checks: Vec<(f64, u64, u64, u64)>,
    /// Until the first failure: `(t, record of every particle)` per output row.
    history: Vec<(f64, Vec<Record>)>,
    first: Option<First>,
}

impl FailureLog {
    /// At an output row: keeps every particle's record while no particle has failed.
    pub fn output_row(&mut self, st: &State) {
        if self.first.is_some() {
            return;
        }
        self.history.push((st.time, (0..st.len()).map(|i| record(st, i).map(|x| x as f32)).collect()));
        let bytes = self.history.len() * st.len() * std::mem::size_of::<Record>();
        if bytes > HISTORY_BYTES && self.history.len() > 2 {
            // Keep the first, every other one, and the newest.
            let last = self.history.pop().unwrap();
            let mut k = 0;
            self.history.retain(|_| {
                k += 1;
                k % 2 == 1
            });
            self.history.push(last);
        }
    }

    /// After a check at `(t, step)` in which the failure count rose from `before` to `total`. At the first
    /// one, `observe` gives the state then: the first failed particle (the lowest index among those failed
    /// by then) takes its rows from the history, and the history is dropped.
    pub fn failed(&mut self, scene: &Scene, t: f64, step: u64, before: u64, total: u64, observe: impl FnOnce() -> State) {
        self.checks.push((t, step, total - before, total));
        if self.first.is_some() {
            return;
        }
        let st = observe();
        let Some(i) = st.failed.iter().position(|&f| f) else { return };
        let mut rows: Vec<[f64; 6]> = std::mem::take(&mut self.history)
            .into_iter()
            .map(|(t, recs)| {
                let r = recs[i];
                [t, r[0] as f64, r[1] as f64, r[2] as f64, r[3] as f64, r[4] as f64]
            })
            .collect();
        let r = record(&st, i);
        rows.push([t, r[0], r[1], r[2], r[3], r[4]]);
        self.first = Some(First { particle: i, material: scene.material[i], rows });
    }

    /// Writes `failures.csv` and `first_failure.csv` (headers only where nothing failed).
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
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
        write_atomic(dir, "first_failure.csv", text.as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
