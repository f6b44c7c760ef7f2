//! The cpu engine's own particle order for rings. A ring scene is stored by plane, circle and angle: a
//! particle's neighbours lie up to two planes (~6,000 indices in 7kv) away, out of cache in the neighbour
//! loops. Sorted by angle about its body's axis they lie within a few hundred. The gpu engine keeps the
//! scene's order, in which a workgroup runs along one circle with equal neighbour counts (stored by angle,
//! lavapipe was 15% slower; README "Speed"), so the order lives here: the engine runs on a permuted copy of
//! the scene and maps states at `load` and `snapshot` (and the pair bits at `active_pairs`). Outside the
//! engine every index is the scene's.

use crate::engine::State;
use crate::scene::{Pairs, Probes, Scene, SceneKind};

/// A permutation of a scene's particles and of its pairs.
pub(super) struct Order {
    /// Per engine particle, its scene index.
    to_scene: Vec<u32>,
    /// Per scene particle, its engine index.
    to_engine: Vec<u32>,
    /// Per scene CSR pair, the engine CSR pair of the same two particles.
    pair_to_engine: Vec<u32>,
}

/// `v` in the order `idx` (`out[k] = v[idx[k]]`).
fn permute<T: Clone>(v: &[T], idx: &[u32]) -> Vec<T> {
    idx.iter().map(|&i| v[i as usize].clone()).collect()
}

/// [`permute`] of an array that a state may leave empty (`fdot`, `f_offset`, `kernel`): empty stays empty.
fn permute_held<T: Clone>(v: &[T], idx: &[u32]) -> Vec<T> {
    if v.len() == idx.len() {
        permute(v, idx)
    } else {
        v.to_vec()
    }
}

impl Order {
    /// For a ring scene: each body's particles sorted by angle about the body's axis (ties in scene order),
    /// with the scene so permuted. `None` for other scenes (already in a local order: bars run along their
    /// length).
    pub(super) fn of(scene: &Scene) -> Option<(Order, Scene)> {
        if !matches!(scene.kind, SceneKind::Ring { .. }) {
            return None;
        }
        let n = scene.len();
        let mut to_scene: Vec<u32> = Vec::with_capacity(n);
        for body in &scene.bodies {
            let angle = |i: u32| {
                let x = scene.x0[i as usize];
                (x[1] - body.axis[1]).atan2(x[0] - body.axis[0])
            };
            let mut idx: Vec<u32> = body.range.clone().map(|i| i as u32).collect();
            idx.sort_by(|&a, &b| angle(a).total_cmp(&angle(b)).then(a.cmp(&b)));
            to_scene.extend(idx);
        }
        let mut to_engine = vec![0u32; n];
        for (k, &s) in to_scene.iter().enumerate() {
            to_engine[s as usize] = k as u32;
        }
        // The same pairs, rows in engine order, each row sorted (as the scene's CSR rows are).
        let mut pairs = Pairs::with_capacity(n, scene.pairs.len());
        let mut row = Vec::new();
        for &s in &to_scene {
            row.clear();
            row.extend(scene.pairs.js(s as usize, scene.pairs.range(s as usize)).map(|j| to_engine[j]));
            row.sort_unstable();
            pairs.push_row(&row);
        }
        let mut pair_to_engine = vec![0u32; scene.pairs.len()];
        for i in 0..n {
            for (k, j) in scene.pairs.row(i) {
                let at = pairs.find(to_engine[i] as usize, to_engine[j] as usize).expect("the same pairs in both orders");
                pair_to_engine[k] = at as u32;
            }
        }
        let map = |v: &[u32]| v.iter().map(|&i| to_engine[i as usize]).collect();
        let permuted = Scene {
            name: scene.name.clone(),
            kind: scene.kind.clone(),
            numerics: scene.numerics,
            x0: permute(&scene.x0, &to_scene),
            mass: permute(&scene.mass, &to_scene),
            volume: permute(&scene.volume, &to_scene),
            body: permute(&scene.body, &to_scene),
            material: permute(&scene.material, &to_scene),
            materials: scene.materials.clone(),
            v0: permute(&scene.v0, &to_scene),
            prescribed: permute(&scene.prescribed, &to_scene),
            d0: permute(&scene.d0, &to_scene),
            model: scene.model,
            damage: scene.damage,
            pairs,
            probes: Probes { neck: map(&scene.probes.neck), outside: map(&scene.probes.outside), moving_end: map(&scene.probes.moving_end) },
            end_time: scene.end_time,
            bodies: scene.bodies.clone(),
            loading: scene.loading.clone(),
        };
        Some((Order { to_scene, to_engine, pair_to_engine }, permuted))
    }

    /// A state of the scene in engine order.
    pub(super) fn to_engine(&self, st: &State) -> State {
        self.map(st, &self.to_scene, |active| self.bits(active, true))
    }

    /// A state of the engine in scene order.
    pub(super) fn to_scene(&self, st: &State) -> State {
        self.map(st, &self.to_engine, |active| self.bits(active, false))
    }

    /// The engine's pair bits in scene order.
    pub(super) fn active_to_scene(&self, active: &[u32]) -> Vec<u32> {
        self.bits(active, false)
    }

    /// Pair bits (`State::active`) carried from scene order to engine order (`to_engine`) or back.
    fn bits(&self, active: &[u32], to_engine: bool) -> Vec<u32> {
        let mut out = vec![0u32; active.len()];
        for (k, &e) in self.pair_to_engine.iter().enumerate() {
            let (from, to) = if to_engine { (k, e as usize) } else { (e as usize, k) };
            if active[from >> 5] >> (from & 31) & 1 == 1 {
                out[to >> 5] |= 1 << (to & 31);
            }
        }
        out
    }

    fn map(&self, st: &State, idx: &[u32], active: impl Fn(&[u32]) -> Vec<u32>) -> State {
        State {
            step: st.step,
            time: st.time,
            dt: st.dt,
            u: permute(&st.u, idx),
            v: permute(&st.v, idx),
            acc: permute(&st.acc, idx),
            f: permute(&st.f, idx),
            fdot: permute_held(&st.fdot, idx),
            f_offset: permute_held(&st.f_offset, idx),
            s: permute(&st.s, idx),
            p: permute(&st.p, idx),
            ep: permute(&st.ep, idx),
            d: permute(&st.d, idx),
            temp: permute(&st.temp, idx),
            e: permute(&st.e, idx),
            wp: permute(&st.wp, idx),
            epdot: permute(&st.epdot, idx),
            wext: permute(&st.wext, idx),
            wbody: permute(&st.wbody, idx),
            wstab: permute(&st.wstab, idx),
            failed: permute(&st.failed, idx),
            active: active(&st.active),
            kernel: permute_held(&st.kernel, idx),
            loading: st.loading.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Order;
    use crate::engine::State;

    /// A ring's engine order runs by angle, and states map there and back unchanged, pair bits included.
    #[test]
    fn a_ring_maps_there_and_back() {
        let cfg = crate::config::Config::shipped("5kv", &["ring.dx=\"0.25 mm\"".into()]).unwrap();
        let scene = cfg.build_scene();
        let (order, inner) = Order::of(&scene).expect("rings get an order of their own");
        let angle = |x: &[f64; 3]| x[1].atan2(x[0]);
        assert!(inner.x0.windows(2).all(|w| angle(&w[0]) <= angle(&w[1])));
        assert_eq!(inner.pairs.len(), scene.pairs.len());
        let mut st = State::initial(&scene);
        for (i, u) in st.u.iter_mut().enumerate() {
            *u = [i as f64, 2.0 * i as f64, -(i as f64)];
        }
        st.d[7] = 0.25;
        for k in (0..scene.pairs.len()).step_by(3) {
            st.active[k >> 5] &= !(1 << (k & 31));
        }
        let there = order.to_engine(&st);
        for i in 0..scene.len() {
            let e = order.to_engine[i] as usize;
            assert_eq!((there.u[e], there.d[e], inner.x0[e]), (st.u[i], st.d[i], scene.x0[i]));
        }
        let back = order.to_scene(&there);
        assert_eq!((back.u, back.d, back.active), (st.u, st.d, st.active));
        // Bars keep the scene's order.
        let bar = crate::config::Config::shipped("bar-5k", &[]).unwrap().build_scene();
        assert!(Order::of(&bar).is_none());
    }
}
