//! Many realisations of one case as one scene (README "Ensembles and sweeps"): the particles of each after
//! those of the one before, one [`Body`] (or more) per realisation, pair lists offset so that they never
//! cross realisations.

use super::{Body, Pairs, Probes, Scene};

/// Initial stable step of a scene (`Scene::stable_dt` at its initial velocities, `J = 1`).
fn initial_dt(scene: &Scene) -> f64 {
    let v_max = scene.v0.iter().map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()).fold(0.0, f64::max);
    scene.stable_dt(v_max, 1.0)
}

/// Indices `v` shifted by `by`.
fn shift(v: &[u32], by: usize) -> impl Iterator<Item = u32> + '_ {
    v.iter().map(move |&i| i + by as u32)
}

impl Scene {
    /// The scenes side by side in one: particle arrays concatenated in order, body and pair indices offset,
    /// so that an engine stepping it steps each realisation as it would alone. The scenes must be the same
    /// case up to their initial damage (`damage.seed`): `Err` naming the first thing that differs (kind,
    /// numerics, initial dt, materials, model, damage parameters other than the seed, loading, end time).
    /// Loading is held once per scene, so every realisation runs the same circuit.
    pub fn batch(scenes: &[Scene]) -> Result<Scene, String> {
        let first = scenes.first().ok_or("a batch needs at least one scene")?;
        for (k, s) in scenes.iter().enumerate().skip(1) {
            let differs = |what: &str| Err(format!("batch: scene {k} ({}) differs from scene 0 ({}) in {what}", s.name, first.name));
            let mut damage = s.damage;
            damage.seed = first.damage.seed;
            if s.kind != first.kind {
                return differs(&format!("kind ({:?} vs {:?})", s.kind, first.kind));
            }
            if initial_dt(s) != initial_dt(first) {
                return differs(&format!("dt ({:e} s vs {:e} s)", initial_dt(s), initial_dt(first)));
            }
            if s.numerics != first.numerics {
                return differs("numerics");
            }
            if s.materials != first.materials {
                return differs("material");
            }
            if s.model != first.model {
                return differs("model");
            }
            if damage != first.damage {
                return differs("damage (other than damage.seed)");
            }
            if s.loading != first.loading {
                return differs("loading (a batch runs one circuit: voltage, circuit and coil must be equal)");
            }
            if s.end_time != first.end_time {
                return differs(&format!("end time ({:e} s vs {:e} s)", s.end_time, first.end_time));
            }
        }
        let mut out = Scene {
            x0: Vec::new(),
            mass: Vec::new(),
            volume: Vec::new(),
            body: Vec::new(),
            material: Vec::new(),
            v0: Vec::new(),
            prescribed: Vec::new(),
            d0: Vec::new(),
            pairs: Pairs::default(),
            probes: Probes::default(),
            bodies: Vec::new(),
            ..first.clone()
        };
        for s in scenes {
            let (n0, b0) = (out.len(), out.bodies.len());
            out.x0.extend_from_slice(&s.x0);
            out.mass.extend_from_slice(&s.mass);
            out.volume.extend_from_slice(&s.volume);
            out.body.extend(shift(&s.body, b0));
            out.material.extend_from_slice(&s.material);
            out.v0.extend_from_slice(&s.v0);
            out.prescribed.extend_from_slice(&s.prescribed);
            out.d0.extend_from_slice(&s.d0);
            out.pairs.append(&s.pairs);
            out.probes.neck.extend(shift(&s.probes.neck, n0));
            out.probes.outside.extend(shift(&s.probes.outside, n0));
            out.probes.moving_end.extend(shift(&s.probes.moving_end, n0));
            out.bodies.extend(s.bodies.iter().map(|b| Body { range: b.range.start + n0..b.range.end + n0, ..b.clone() }));
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    fn ring(sets: &[&str]) -> Scene {
        let mut all = vec!["ring.dx=\"0.5 mm\"".to_string()];
        all.extend(sets.iter().map(|s| s.to_string()));
        Config::shipped("5kv", &all).unwrap().build_scene()
    }

    #[test]
    fn batched_scene_keeps_each_realisation_and_its_pairs() {
        let (a, b) = (ring(&["damage.seed=1"]), ring(&["damage.seed=2"]));
        assert_ne!(a.d0, b.d0);
        let s = Scene::batch(&[a.clone(), b.clone()]).unwrap();
        let n = a.len();
        assert_eq!(s.len(), 2 * n);
        assert_eq!(s.bodies.len(), 2);
        assert_eq!(s.bodies[1].range, n..2 * n);
        assert_eq!(&s.d0[n..], &b.d0[..]);
        assert_eq!(&s.body[n..], &vec![1; n][..]);
        assert_eq!(s.pairs.len(), a.pairs.len() + b.pairs.len());
        for i in 0..n {
            let (ra, rb) = (s.pairs.range(i), s.pairs.range(n + i));
            let js = |p: &Pairs, i: usize, r| p.js(i, r).collect::<Vec<_>>();
            assert_eq!(js(&s.pairs, i, ra), js(&a.pairs, i, a.pairs.range(i)));
            let shifted: Vec<usize> = js(&b.pairs, i, b.pairs.range(i)).iter().map(|&j| j + n).collect();
            assert_eq!(js(&s.pairs, n + i, rb), shifted);
        }
    }

    #[test]
    fn scenes_that_differ_beyond_the_seed_are_refused() {
        let a = ring(&[]);
        let err = |b: Scene| Scene::batch(&[a.clone(), b]).unwrap_err();
        assert!(err(ring(&["loading.voltage=\"6 kV\""])).contains("loading"), "{}", err(ring(&["loading.voltage=\"6 kV\""])));
        assert!(err(ring(&["damage.S=\"0.1 MPa\""])).contains("damage"));
        assert!(err(ring(&["time.cfl=0.2"])).contains("dt"));
        assert!(err(Config::shipped("bar-5k", &[]).unwrap().build_scene()).contains("kind"));
        assert!(Scene::batch(&[]).unwrap_err().contains("at least one"));
    }
}
