//! Measurements of a state (SPEC §11): energies, probes, forces. Read-only on scene and state.

pub mod divergence;
pub mod fracture;
pub mod modes;
pub mod necks;
pub mod waves;

use crate::engine::State;
use crate::loading::{body_means, BodyMeans};
use crate::scene::{Scene, SceneKind};

/// A ring's loading columns of a series row (SPEC §8, §11).
#[derive(Clone, Debug, PartialEq)]
pub struct RingRow {
    /// Mass-weighted mean radius, radial velocity (full step) and temperature of the ring.
    pub means: BodyMeans,
    pub i1: f64,
    pub i2: f64,
    /// Work of the body force [J].
    pub body_force_work: f64,
}

/// One row of series.csv.
#[derive(Clone, Debug, PartialEq)]
pub struct SeriesRow {
    pub t: f64,
    pub step: u64,
    /// `sum m |v^n|^2 / 2` [J], at the state's full step: `v^n = v^{n+1/2} - dt a^n / 2` (prescribed
    /// particles: their velocity), so that it sits at the time level of the internal energy.
    pub kinetic: f64,
    /// `sum m e` [J].
    pub internal: f64,
    /// `sum m wp` [J].
    pub plastic_work: f64,
    /// Work of prescribed velocities and body forces [J].
    pub external_work: f64,
    /// Work of the stabilisation pair forces (hourglass, artificial viscosity; SPEC §12) [J], usually <= 0.
    pub stabilisation_work: f64,
    /// Bar: mean effective plastic strain of the mid-defect cross-section.
    pub neck_ep: f64,
    /// Bar: mean effective plastic strain of the cross-section at a quarter of the length.
    pub outside_ep: f64,
    /// Bar: tensile force transmitted to the moving grip [N].
    pub end_force: f64,
    /// Mean and largest per-particle deviation of the pairs from the particles' linear fields (the
    /// zero-energy content, [`modes::pair_deviation`]).
    pub zero_energy_mean: f64,
    pub zero_energy_max: f64,
    pub failed_particles: usize,
    /// Pieces holding at least 1% of the mass (SPEC §11).
    pub fragments: usize,
    /// Rings: the loading columns.
    pub ring: Option<RingRow>,
}

impl SeriesRow {
    /// Column names, in the order of [`SeriesRow::values`].
    pub fn header(scene: &Scene) -> Vec<&'static str> {
        let mut h = vec!["t_s", "step", "kinetic_J", "internal_J", "plastic_work_J", "external_work_J", "stabilisation_work_J", "energy_residual", "failed_particles", "fragments", "zero_energy_mean", "zero_energy_max"];
        match scene.kind {
            SceneKind::Bar { .. } => h.extend(["neck_ep", "outside_ep", "end_force_N"]),
            SceneKind::Ring { .. } => h.extend(["mean_radius_m", "radial_velocity_m_s", "I1_A", "I2_A", "mean_temperature_K", "body_force_work_J"]),
        }
        h
    }

    /// `residual` is the energy residual of this row relative to the run's start (see [`EnergyLedger`]).
    pub fn values(&self, scene: &Scene, residual: f64) -> Vec<f64> {
        let mut v = vec![
            self.t,
            self.step as f64,
            self.kinetic,
            self.internal,
            self.plastic_work,
            self.external_work,
            self.stabilisation_work,
            residual,
            self.failed_particles as f64,
            self.fragments as f64,
            self.zero_energy_mean,
            self.zero_energy_max,
        ];
        match (&scene.kind, &self.ring) {
            (SceneKind::Bar { .. }, _) => v.extend([self.neck_ep, self.outside_ep, self.end_force]),
            (SceneKind::Ring { .. }, Some(r)) => v.extend([r.means.radius, r.means.radial_velocity, r.i1, r.i2, r.means.temperature, r.body_force_work]),
            (SceneKind::Ring { .. }, None) => unreachable!("ring rows carry their ring columns"),
        }
        v
    }
}

fn mean_of(idx: &[u32], f: &[f64]) -> f64 {
    if idx.is_empty() {
        return 0.0;
    }
    idx.iter().map(|&i| f[i as usize]).sum::<f64>() / idx.len() as f64
}

/// The series row of a state. Sums run in f64 on the host whatever the engine. `intact_fragments` is the
/// fragment count of the uncut scene, used while no particle has failed (no pair can have gone).
pub fn series_row(scene: &Scene, st: &State, intact_fragments: usize) -> SeriesRow {
    let mut row = series_row_of(scene, st, intact_fragments, energy_terms(scene, st));
    (row.zero_energy_mean, row.zero_energy_max) = zero_energy(scene, st);
    row
}

/// The zero-energy columns of a state's series row, `(mean, max)` of the pair deviation: the one part of the
/// row that visits every pair (~5-8 ms for 7kv's 1.2M pairs on two cores).
pub fn zero_energy(scene: &Scene, st: &State) -> (f64, f64) {
    modes::deviation_stats(&modes::pair_deviation(scene, st), &[])
}

/// The energies and works of a state's series row: all that its energy residual ([`EnergyLedger`]), and so
/// the divergence check, needs.
#[derive(Clone, Copy, Debug)]
pub struct EnergyTerms {
    pub kinetic: f64,
    pub internal: f64,
    pub plastic_work: f64,
    pub external_work: f64,
    pub stabilisation_work: f64,
    /// The body force's part of `external_work` ([`body_force_work`]).
    pub body_force_work: f64,
}

/// The [`EnergyTerms`] of a state (the columns of [`SeriesRow`] of the same names).
pub fn energy_terms(scene: &Scene, st: &State) -> EnergyTerms {
    let n = scene.len();
    let kinetic = (0..n)
        .map(|i| {
            let half = if scene.prescribed[i].is_some() || st.step == 0 { 0.0 } else { 0.5 * st.dt };
            0.5 * scene.mass[i] * (0..3).map(|a| (st.v[i][a] - half * st.acc[i][a]).powi(2)).sum::<f64>()
        })
        .sum();
    let internal = (0..n).map(|i| scene.mass[i] * st.e[i]).sum();
    let plastic_work = (0..n).map(|i| scene.mass[i] * st.wp[i]).sum();
    let body_force_work = body_force_work(scene, st);
    let external_work = st.wext.iter().sum::<f64>() + body_force_work;
    let stabilisation_work = st.wstab.iter().sum::<f64>();
    EnergyTerms { kinetic, internal, plastic_work, external_work, stabilisation_work, body_force_work }
}

/// [`series_row`] from the state's [`energy_terms`], without its zero-energy columns (NaN; [`zero_energy`]
/// gives them).
pub fn series_row_of(scene: &Scene, st: &State, intact_fragments: usize, energy: EnergyTerms) -> SeriesRow {
    let failed_particles = st.failed.iter().filter(|&&f| f).count();
    let fragments = if failed_particles == 0 { intact_fragments } else { fracture::fragments(scene, &st.active, 0.01) };
    let EnergyTerms { kinetic, internal, plastic_work, external_work, stabilisation_work, body_force_work } = energy;
    let ring = match scene.kind {
        SceneKind::Ring { .. } => {
            let (i1, i2) = st.loading.first().map_or((0.0, 0.0), |l| (l.i1, l.i2));
            Some(RingRow { means: ring_means(scene, st, 0), i1, i2, body_force_work })
        }
        SceneKind::Bar { .. } => None,
    };
    let (zero_energy_mean, zero_energy_max) = (f64::NAN, f64::NAN);
    let end_force = -scene.probes.moving_end.iter().map(|&i| scene.mass[i as usize] * st.acc[i as usize][0]).sum::<f64>();
    SeriesRow {
        t: st.time,
        step: st.step,
        kinetic,
        internal,
        plastic_work,
        external_work,
        stabilisation_work,
        neck_ep: mean_of(&scene.probes.neck, &st.ep),
        outside_ep: mean_of(&scene.probes.outside, &st.ep),
        end_force,
        zero_energy_mean,
        zero_energy_max,
        failed_particles,
        fragments,
        ring,
    }
}

/// Work of the body force up to the state's full step `t^n` [J]. The force passes accumulate the work of
/// each step's impulse over `[t^{n-1/2}, t^{n+1/2}]`, `m b^n . (v^{n-1/2} + v^{n+1/2}) dt / 2`; the half after
/// `t^n`, `m b^n . (v^n + v^{n+1/2}) dt / 4`, is taken off so that the work sits at the time level of the
/// kinetic and internal energies (otherwise the energy residual carries `P dt / 2`, 3% of the work in the
/// first microsecond of a driven ring). `b^n` is taken along the state's current radial directions.
pub fn body_force_work(scene: &Scene, st: &State) -> f64 {
    let total: f64 = st.wbody.iter().sum();
    if st.step == 0 || st.loading.is_empty() {
        return total;
    }
    let mut late = 0.0;
    for (b, body) in scene.bodies.iter().enumerate() {
        let l = &st.loading[b];
        let b_r = l.force / body.ring.mass;
        for i in body.range.clone() {
            let (x, y) = (scene.x0[i][0] + st.u[i][0] - body.axis[0], scene.x0[i][1] + st.u[i][1] - body.axis[1]);
            let r = (x * x + y * y).sqrt();
            if r == 0.0 {
                continue;
            }
            let e = [x / r - l.mean_er[0], y / r - l.mean_er[1]];
            let v = |a: usize| st.v[i][a] - 0.25 * st.dt * st.acc[i][a]; // (v^n + v^{n+1/2}) / 2
            late += scene.mass[i] * b_r * (e[0] * v(0) + e[1] * v(1)) * 0.5 * st.dt;
        }
    }
    total - late
}

/// Mean radius, radial velocity and temperature of body `b` of a state (SPEC §8), with the velocity taken at
/// the state's full step (`v^n = v^{n+1/2} - dt a^n / 2`, as the kinetic energy).
pub fn ring_means(scene: &Scene, st: &State, b: usize) -> BodyMeans {
    let body = &scene.bodies[b];
    let half = if st.step == 0 { 0.0 } else { 0.5 * st.dt };
    body_means(body.range.clone(), |i| {
        let x = [scene.x0[i][0] + st.u[i][0] - body.axis[0], scene.x0[i][1] + st.u[i][1] - body.axis[1]];
        let v = [st.v[i][0] - half * st.acc[i][0], st.v[i][1] - half * st.acc[i][1]];
        (x, v, scene.mass[i], st.temp[i])
    })
}

/// Energy balance over a run: residual `|K + U - K0 - U0 - W_ext - W_stab| / scale`, with `scale` the
/// largest of `K0 + U0`, `K`, `U` and `|W_ext|` seen so far (SPEC §11, §12: a health figure; the work of the
/// stabilisation forces is counted, so the residual stays one with them on).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct EnergyLedger {
    start: Option<f64>,
    scale: f64,
    pub max_residual: f64,
}

impl EnergyLedger {
    /// Adds a row's energy terms ([`energy_terms`]); returns its residual.
    pub fn add(&mut self, r: &EnergyTerms) -> f64 {
        let total = r.kinetic + r.internal;
        let work = r.external_work + r.stabilisation_work;
        let e0 = *self.start.get_or_insert(total - work);
        self.scale = self.scale.max(e0.abs()).max(r.kinetic).max(r.internal.abs()).max(r.external_work.abs());
        let res = if self.scale > 0.0 { (total - work - e0).abs() / self.scale } else { 0.0 };
        self.max_residual = self.max_residual.max(res);
        res
    }
}

/// The first non-finite quantity of a state, as `(quantity, particle)`.
pub fn first_non_finite(st: &State) -> Option<(&'static str, usize)> {
    let bad3 = |v: &[[f64; 3]]| v.iter().position(|x| x.iter().any(|c| !c.is_finite()));
    let bad6 = |v: &[[f64; 6]]| v.iter().position(|x| x.iter().any(|c| !c.is_finite()));
    let bad1 = |v: &[f64]| v.iter().position(|c| !c.is_finite());
    if let Some(i) = bad3(&st.u) { return Some(("displacement", i)) }
    if let Some(i) = bad3(&st.v) { return Some(("velocity", i)) }
    if let Some(i) = bad6(&st.s) { return Some(("deviatoric stress", i)) }
    if let Some(i) = bad1(&st.p) { return Some(("pressure", i)) }
    if let Some(i) = bad1(&st.ep) { return Some(("plastic strain", i)) }
    if let Some(i) = bad1(&st.temp) { return Some(("temperature", i)) }
    if let Some(i) = bad1(&st.e) { return Some(("internal energy", i)) }
    for (b, l) in st.loading.iter().enumerate() {
        if ![l.q, l.i1, l.i2, l.force].iter().all(|x| x.is_finite()) {
            return Some(("loading (charge, currents or force)", b));
        }
    }
    None
}
