//! The zero-energy (hourglass) content of a state: how far the particles' positions are from the linear
//! fields their own deformation gradients describe (SPEC §12). A diagnostic, not a force: it is what the
//! hourglass penalty acts on, measured whether the penalty is on or not.

use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use crate::engine::State;
use crate::scene::Scene;

/// Per pair `(i, j)` the deviation `|x_j - x_i - (F_i + F_j)/2 (X_j - X_i)| / |X_j - X_i|` (dimensionless:
/// a strain-like error of the pair's separation). Per particle the root mean square over its active pairs.
/// Failed particles (no pairs) count zero. Particles in parallel (each its own sum, in its row's order: the
/// result does not depend on the thread count): a series row takes this over every pair, ~9 ms on one core
/// for the 7kv ring's 1.2M pairs.
pub fn pair_deviation(scene: &Scene, st: &State) -> Vec<f64> {
    let v = |a: &[f64; 3]| Vector3::new(a[0], a[1], a[2]);
    (0..scene.len())
        .into_par_iter()
        .with_min_len(256)
        .map(|i| {
            let fi = Matrix3::from_row_slice(&st.f[i]);
            let (mut sum, mut count) = (0.0, 0usize);
            for (k, j) in scene.pairs.row(i) {
                if !st.pair_active(k) {
                    continue;
                }
                let dx0 = v(&scene.x0[j]) - v(&scene.x0[i]);
                let dx = dx0 + v(&st.u[j]) - v(&st.u[i]);
                let fbar = (fi + Matrix3::from_row_slice(&st.f[j])) * 0.5;
                sum += (dx - fbar * dx0).norm_squared() / dx0.norm_squared();
                count += 1;
            }
            if count == 0 { 0.0 } else { (sum / count as f64).sqrt() }
        })
        .collect()
}

/// `(mean, max)` of [`pair_deviation`] over the particles `idx` (all particles when empty).
pub fn deviation_stats(dev: &[f64], idx: &[u32]) -> (f64, f64) {
    let pick: Vec<f64> = if idx.is_empty() { dev.to_vec() } else { idx.iter().map(|&i| dev[i as usize]).collect() };
    if pick.is_empty() {
        return (0.0, 0.0);
    }
    let mean = pick.iter().sum::<f64>() / pick.len() as f64;
    (mean, pick.iter().copied().fold(0.0, f64::max))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    #[test]
    fn linear_field_has_no_deviation_and_a_checkerboard_has() {
        let text = "case = \"t\"\n[bar]\nlength = \"2 mm\"\ndx = \"0.25 mm\"\ngrip = \"0.25 mm\"\n";
        let cfg = Config::from_table(&toml::from_str(text).unwrap(), "t").unwrap();
        let scene = cfg.build_scene();
        let mut st = State::initial(&scene);
        let h = Matrix3::new(0.02, 0.001, 0.0, 0.0, -0.01, 0.003, 0.0, 0.0, 0.005);
        for i in 0..scene.len() {
            let x = Vector3::new(scene.x0[i][0], scene.x0[i][1], scene.x0[i][2]);
            let u = h * x;
            st.u[i] = [u.x, u.y, u.z];
            let f = Matrix3::identity() + h;
            st.f[i] = std::array::from_fn(|q| f[(q / 3, q % 3)]);
        }
        let dev = pair_deviation(&scene, &st);
        assert!(dev.iter().all(|&d| d < 1e-12), "{:?}", dev.iter().copied().fold(0.0, f64::max));
        // An alternating displacement of amplitude a = 1e-3 dx along x (the classic zero-energy mode): the
        // deviation of nearest neighbours along x is 2a/dx = 2e-3, so the rms is of that order.
        let dx = 0.25e-3;
        for i in 0..scene.len() {
            let k = (scene.x0[i][0] / dx).round() as i64;
            st.u[i] = [if k % 2 == 0 { 1e-3 * dx } else { -1e-3 * dx }, 0.0, 0.0];
            st.f[i] = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        }
        let (mean, max) = deviation_stats(&pair_deviation(&scene, &st), &[]);
        assert!(mean > 2e-4 && max <= 2e-3 + 1e-12, "{mean} {max}");
    }
}
