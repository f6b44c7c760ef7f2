//! When a run has diverged (issue 7): every criterion names the step, a particle and the quantity, so that
//! a failing integrator is reported, never silently wrong. Read-only on scene and state.
//!
//! Checked at every stop of the run loop (each output row, and the ring's measurement stops), in this order:
//! 1. a non-finite state quantity (`first_non_finite`; quantity: `displacement`, `velocity`, ...);
//! 2. `J`: `det F <= 0` on a particle that has not failed (an inverted particle; a failing integrator shows
//!    this before it reaches NaN);
//! 3. `cfl`: the step in use exceeds [`CFL_MARGIN`] times the stable step of the current state;
//! 4. `energy_residual`: the row's energy residual exceeds `numerics.max_energy_residual`.

use crate::engine::State;
use crate::scene::Scene;

use super::first_non_finite;

/// The CFL criterion's margin: diverged when `dt > CFL_MARGIN * scene.stable_dt(v_max, j_max)` of the state.
/// The step is set from the initial state (`v_max` includes the end speed) and, with `time.dt_update_every
/// = 0`, never again, so the ratio measures how far the signal speed `c(J) + |v|` has risen since. Physical
/// changes stay well below 1.5: `J` up to 1.3 raises `c` by `sqrt(1.3)` = 14%, and a particle 1000 m/s
/// faster than the initial ones adds 12% (`paper` preset, `c` = 8.1 km/s at `rho0`) to 16% (`al6061-o`,
/// 6.3 km/s); a 50% rise needs a particle 3-4 km/s faster than anything the loading gives, which only an
/// unstable integrator produces. With the step re-evaluated (`dt_update_every > 0`) the check holds between updates.
pub const CFL_MARGIN: f64 = 1.5;

/// Why, where and when a run diverged.
#[derive(Clone, Debug, PartialEq)]
pub struct Divergence {
    pub step: u64,
    pub particle: usize,
    /// `displacement`, `velocity`, ... (non-finite), `J`, `cfl` or `energy_residual`.
    pub quantity: String,
    /// The figures behind it, for the message.
    pub detail: String,
}

impl Divergence {
    /// The run's message: `"<detail> at particle <i>, detected at step <n>"`.
    pub fn message(&self) -> String {
        format!("{} at particle {}, detected at step {}", self.detail, self.particle, self.step)
    }
}

fn speed(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn det(f: &[f64; 9]) -> f64 {
    nalgebra::Matrix3::from_row_slice(f).determinant()
}

/// The particle with the largest speed among those whose velocity is not prescribed (the grips' is the end
/// speed, which says nothing; all particles if every one is prescribed), and that speed.
pub fn fastest(scene: &Scene, st: &State) -> (usize, f64) {
    let free = scene.prescribed.iter().any(|p| p.is_none());
    let candidates = (0..st.v.len()).filter(|&i| !free || scene.prescribed[i].is_none());
    candidates.map(|i| (i, speed(&st.v[i]))).fold((0, -1.0), |a, b| if b.1 > a.1 { b } else { a })
}

/// Criteria 1-3 on a state advanced with step `dt`.
pub fn check_state(scene: &Scene, st: &State, dt: f64) -> Option<Divergence> {
    let at = |particle, quantity: &str, detail: String| Some(Divergence { step: st.step, particle, quantity: quantity.into(), detail });
    if let Some((what, i)) = first_non_finite(st) {
        return at(i, what, format!("non-finite {what}"));
    }
    // J of the particles that carry stress (a failed particle's F no longer enters any force).
    let j: Vec<f64> = st.f.iter().zip(&st.failed).map(|(f, &failed)| if failed { 1.0 } else { det(f) }).collect();
    if let Some(i) = j.iter().position(|&j| j <= 0.0) {
        return at(i, "J", format!("J = {:.3e} <= 0 (an inverted particle)", j[i]));
    }
    // Signal speed of each particle, c at its density rho0 / J plus its speed; the step is the scene's own
    // rule on the state's largest speed and J.
    let signal = |i: usize| {
        let m = scene.mat(i);
        m.longitudinal_wave_speed(m.density / j[i].max(1.0)) + speed(&st.v[i])
    };
    let v_max = st.v.iter().map(speed).fold(0.0, f64::max);
    let j_max = j.iter().copied().fold(1.0, f64::max);
    let stable = scene.stable_dt(v_max, j_max);
    if dt > CFL_MARGIN * stable {
        let i = (0..scene.len()).max_by(|&a, &b| signal(a).total_cmp(&signal(b))).unwrap_or(0);
        let detail = format!(
            "cfl: dt = {dt:.3e} s > {CFL_MARGIN} x the stable step {stable:.3e} s of the state (the particle of largest signal speed c(J) + |v| = {:.4e} m/s, J = {:.4}, |v| = {:.4e} m/s)",
            signal(i),
            j[i],
            speed(&st.v[i])
        );
        return at(i, "cfl", detail);
    }
    None
}

/// Criterion 4: an energy residual over `limit`, naming the fastest particle of [`fastest`] (largest speed,
/// prescribed particles aside).
pub fn check_energy(scene: &Scene, st: &State, residual: f64, limit: f64) -> Option<Divergence> {
    if residual.is_nan() || residual > limit {
        let (i, s) = fastest(scene, st);
        let detail = format!(
            "energy_residual {residual:.3e} > numerics.max_energy_residual {limit} (particle: the fastest free one, |v| = {s:.4e} m/s)"
        );
        return Some(Divergence { step: st.step, particle: i, quantity: "energy_residual".into(), detail });
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::cpu::CpuEngine;
    use crate::engine::Engine;
    use std::sync::Arc;

    /// A 3 mm bar with grips (its initial state, before any step) and its initial step.
    fn bar() -> (Arc<Scene>, State, f64) {
        let t: toml::Table = toml::from_str("model = \"model1\"\n[bar]\nlength = \"3 mm\"\ndx = \"0.25 mm\"\n").unwrap();
        let scene = Arc::new(crate::config::Config::from_table(&t, "t").unwrap().build_scene());
        let st = CpuEngine::new(scene.clone()).observe();
        let dt = scene.stable_dt(220.0, 1.0);
        (scene, st, dt)
    }

    #[test]
    fn a_sound_state_passes_and_each_criterion_names_its_particle() {
        let (scene, st, dt) = bar();
        assert_eq!(check_state(&scene, &st, dt), None);
        assert_eq!(check_energy(&scene, &st, 0.049, 0.05), None);
        let k = scene.len() / 2;

        let mut s = st.clone();
        s.v[k][1] = f64::NAN;
        let d = check_state(&scene, &s, dt).unwrap();
        assert_eq!((d.quantity.as_str(), d.particle), ("velocity", k));
        assert_eq!(d.message(), format!("non-finite velocity at particle {k}, detected at step 0"));

        let mut s = st.clone();
        s.f[k] = [-1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let d = check_state(&scene, &s, dt).unwrap();
        assert_eq!((d.quantity.as_str(), d.particle), ("J", k));
        s.failed[k] = true; // a failed particle's F enters no force
        assert_eq!(check_state(&scene, &s, dt), None);

        // The step in use against the state's: c + |v| must rise by more than half.
        let c = scene.mat(k).longitudinal_wave_speed(scene.mat(k).density);
        let mut s = st.clone();
        s.v[k] = [0.0, 0.0, 0.4 * c + 220.0];
        assert_eq!(check_state(&scene, &s, dt), None, "a 40% rise passes");
        s.v[k] = [0.0, 0.0, 0.6 * c + 220.0];
        let d = check_state(&scene, &s, dt).unwrap();
        assert_eq!((d.quantity.as_str(), d.particle), ("cfl", k));

        // Energy: the fastest particle whose velocity is not prescribed (the grips move at 220 m/s).
        let free = (0..scene.len()).find(|&i| scene.prescribed[i].is_none()).unwrap();
        let mut s = st.clone();
        s.v[free] = [0.0, 0.0, 300.0];
        let d = check_energy(&scene, &s, 0.051, 0.05).unwrap();
        assert_eq!((d.quantity.as_str(), d.particle), ("energy_residual", free));
        assert!(check_energy(&scene, &s, f64::NAN, 0.05).is_some());
    }
}
