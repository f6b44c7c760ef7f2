//! The neck detector and the cross-section profiles of SPEC §11 (src/analysis/necks.rs): synthetic profiles
//! with planted necks (noise, the 0/360 seam, close pairs, bar ends) and real ring and bar scenes.

use ringsph::analysis::necks::*;
use ringsph::engine::State;
use ringsph::scene::Scene;
use rand::{Rng, SeedableRng};
use std::f64::consts::{PI, TAU};
use rand_chacha::ChaCha8Rng;

// ---------- synthetic profiles ----------

/// `1 - sum depth exp(-d^2 / 2 sigma^2)` (FWHM `fwhm` bins, periodic distance when `periodic`) plus
/// uniform noise in `[-noise, noise]`.
fn synth(n: usize, dips: &[(f64, f64, f64)], noise: f64, seed: u64, periodic: bool) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|k| {
            let dip: f64 = dips
                .iter()
                .map(|&(c, depth, fwhm)| {
                    let mut d = k as f64 - c;
                    if periodic {
                        d -= n as f64 * (d / n as f64).round();
                    }
                    let s = fwhm / 2.354_820_045;
                    depth * (-d * d / (2.0 * s * s)).exp()
                })
                .sum();
            1.0 - dip + noise * (2.0 * rng.random::<f64>() - 1.0)
        })
        .collect()
}

/// Asserts that `found` matches `expected` one to one within `tol` bins (periodic distance on `n`).
fn assert_match(found: &[usize], expected: &[usize], tol: usize, n: usize, what: &str) {
    assert_eq!(found.len(), expected.len(), "{what}: found {found:?}, expected {expected:?}");
    let dist = |a: usize, b: usize| {
        let d = a.abs_diff(b);
        d.min(n - d)
    };
    for &e in expected {
        assert!(found.iter().any(|&f| dist(f, e) <= tol), "{what}: no neck near {e} in {found:?}");
    }
}

const M: usize = 779;

/// Two dips of FWHM 8 bins, 35% and 30% deep, `sep` bins apart: sep 9 leaves a ridge 5.7% above the
/// shallower minimum (one neck), sep 12 a ridge 19% above it (two necks).
fn pair(at: f64, sep: f64) -> [(f64, f64, f64); 2] {
    [(at, 0.35, 8.0), (at + sep, 0.30, 8.0)]
}

/// The ridge between the two dips of `pair` relative to the shallower minimum, on the clean profile.
fn ridge(sep: f64) -> f64 {
    let p = synth(60, &pair(20.0, sep), 0.0, 0, false);
    let (a, b) = (20, 20 + sep as usize);
    let hump = p[a..=b].iter().cloned().fold(f64::MIN, f64::max);
    let shallow = p[b - 1..=b + 1].iter().cloned().fold(f64::MAX, f64::min);
    (hump - shallow) / hump
}

#[test]
fn planted_dips_on_a_noisy_ring_are_found_exactly() {
    let (one, two) = (ridge(9.0), ridge(12.0));
    assert!((0.04..0.07).contains(&one), "ridge of the close pair {one}");
    assert!((0.15..0.25).contains(&two), "ridge of the separated pair {two}");
    // (centre, depth, FWHM): 15..40% deep, 3..10 bins wide.
    let common = [(60.0, 0.15, 3.0), (150.0, 0.40, 10.0), (255.0, 0.25, 6.0), (520.0, 0.30, 8.0), (650.0, 0.20, 4.0)];
    // Layout A: a neck at bin 0; layout B: one at bin 777 (2 bins from 0, so never both in one profile).
    let (mut shallowest_neck, mut deepest_other) = (f64::MAX, 0.0f64);
    for (seam, seam_dip) in [(0usize, (0.0, 0.35, 5.0)), (777, (777.0, 0.25, 10.0))] {
        for seed in 0..40 {
            let mut dips = common.to_vec();
            dips.push(seam_dip);
            dips.extend(pair(380.0, 9.0)); // one neck, at 380
            dips.extend(pair(440.0, 12.0)); // two necks, at 440 and 452
            let p = synth(M, &dips, 0.01, seed, true);
            let expected = [seam, 60, 150, 255, 380, 440, 452, 520, 650];
            let found = find_necks(&p, DEFAULT_MIN_DEPTH, true);
            assert_match(&found, &expected, 2, M, &format!("seam {seam}, seed {seed}"));
            for (k, d) in neck_depths(&p, true) {
                if found.contains(&k) {
                    shallowest_neck = shallowest_neck.min(d);
                } else {
                    deepest_other = deepest_other.max(d);
                }
            }
        }
    }
    eprintln!("planted: ridges {one:.4} / {two:.4}; shallowest neck found {shallowest_neck:.4}, deepest other minimum {deepest_other:.4}");
    // The seam bins themselves, and a profile rotated so that the neck lies in bin M-1 and bin 0 equally.
    let mut p = vec![1.0; M];
    p[M - 1] = 0.5;
    p[0] = 0.5;
    assert_eq!(find_necks(&p, 0.1, true), vec![M - 1], "plateau across the seam counts once, at its left middle");
    p[1] = 0.5;
    assert_eq!(find_necks(&p, 0.1, true), vec![0], "3-bin plateau across the seam counts once, at its middle");
}

#[test]
fn close_minima_count_by_the_ridge_between_them() {
    for (sep, count) in [(9.0, 1usize), (12.0, 2)] {
        let p = synth(M, &pair(400.0, sep), 0.0, 0, true);
        let d = neck_depths(&p, true);
        let found = find_necks(&p, 0.1, true);
        assert_eq!(found.len(), count, "sep {sep}: {d:?}");
        assert_eq!(found[0], 400);
        // The deeper is the global minimum: its reference is the global maximum (1 less a far tail).
        let deep = d.iter().find(|&&(k, _)| k == 400).unwrap().1;
        assert!((deep - (1.0 - p[400])).abs() < 1e-9, "{deep} vs {}", 1.0 - p[400]);
    }
}

#[test]
fn equal_minima_are_one_neck_unless_the_ridge_is_high() {
    for periodic in [false, true] {
        for (ridge, expected) in [(0.63, vec![40usize]), (0.8, vec![40, 60])] {
            let mut p = vec![1.0; 100];
            p[35..66].fill(ridge);
            p[40] = 0.6;
            p[60] = 0.6;
            let d = neck_depths(&p, periodic);
            assert_eq!(find_necks(&p, 0.1, periodic), expected, "ridge {ridge}, periodic {periodic}: {d:?}");
            assert!((d[0].1 - 0.4).abs() < 1e-12, "{d:?}");
        }
    }
}

#[test]
fn shallow_dip_depends_on_min_depth() {
    for noise in [0.0, 0.01] {
        for seed in 0..20 {
            let p = synth(M, &[(300.0, 0.05, 6.0)], noise, seed, true);
            assert!(find_necks(&p, 0.1, true).is_empty(), "noise {noise} seed {seed}: {:?}", neck_depths(&p, true));
            assert_match(&find_necks(&p, 0.04, true), &[300], 2, M, &format!("noise {noise} seed {seed}"));
        }
    }
}

#[test]
fn uniform_and_constant_profiles_have_no_necks() {
    let mut worst: f64 = 0.0;
    for seed in 0..50 {
        for periodic in [true, false] {
            let p = synth(M, &[], 0.01, seed, periodic);
            assert!(find_necks(&p, 0.1, periodic).is_empty());
            worst = worst.max(neck_depths(&p, periodic).iter().map(|d| d.1).fold(0.0, f64::max));
        }
    }
    // Uniform noise in [-1%, 1%] cannot make a minimum deeper than (1.01 - 0.99) / 1.01.
    assert!(worst > 0.015 && worst < 0.0199, "deepest noise minimum {worst}");
    eprintln!("uniform noise: deepest minimum {worst:.4}");
    for periodic in [true, false] {
        assert!(neck_depths(&[0.7; M], periodic).is_empty());
        assert!(neck_depths(&[], periodic).is_empty());
        assert!(neck_depths(&[1.0, 0.5], periodic).is_empty());
    }
    // A plateau minimum counts once, at its middle.
    let mut p = vec![1.0; 100];
    p[40..44].fill(0.6);
    assert_eq!(find_necks(&p, 0.1, false), vec![41]);
    assert_eq!(find_necks(&p, 0.1, true), vec![41]);
}

#[test]
fn bar_profiles_ends_are_not_minima() {
    let n = 176;
    for seed in 0..20 {
        // A dip whose minimum is 4 bins from the end is found.
        let p = synth(n, &[(4.0, 0.3, 5.0), (100.0, 0.2, 6.0)], 0.01, seed, false);
        assert_match(&find_necks(&p, 0.1, false), &[4, 100], 2, n, &format!("seed {seed}"));
        // A dip at bin 1: bracketed by bin 0 (0.85), so its depth is measured against bin 0, not 1.0.
        let p = synth(n, &[(1.0, 0.3, 2.0)], 0.01, seed, false);
        let d = neck_depths(&p, false);
        let at1 = d.iter().find(|&&(k, _)| k == 1).expect("minimum at bin 1").1;
        assert!((at1 - 0.176).abs() < 0.035, "{at1}");
        assert_eq!(find_necks(&p, 0.1, false), vec![1]);
    }
    // Half dips centred on the ends, and a ramp down to the end: the end bins are not necks on a bar...
    let mut p = synth(n, &[(0.0, 0.3, 6.0), (175.0, 0.3, 6.0)], 0.0, 0, false);
    assert!(find_necks(&p, 0.1, false).is_empty(), "{:?}", neck_depths(&p, false));
    // ... but the same values closed into a ring are one neck across the seam (a plateau of bins 175 and 0,
    // reported at its left middle).
    let d = neck_depths(&p, true);
    assert_eq!(p[0], p[n - 1]);
    assert_eq!(find_necks(&p, 0.1, true), vec![n - 1], "{d:?}");
    p = (0..n).map(|k| if k > 170 { 1.0 - 0.06 * (k - 170) as f64 } else { 1.0 }).collect();
    assert!(neck_depths(&p, false).is_empty());
    // An end lower than its neighbour is still not a minimum, however deep.
    p = vec![1.0; n];
    p[0] = 0.1;
    p[n - 1] = 0.1;
    assert!(neck_depths(&p, false).is_empty());
}

// ---------- real scenes ----------

fn scene_of(text: &str) -> Scene {
    ringsph::config::Config::from_table(&toml::from_str(text).unwrap(), "t").unwrap().build_scene()
}

fn ring() -> Scene {
    scene_of("scene = \"ring\"\nmodel = \"model1\"\n")
}

/// The ring expanded radially by 5% (`r = 1.05 R`), rotated by `rot`, with the hoop stretch raised by a
/// cosine bump of relative amplitude `a` and half-width `w` [rad] about angle `at`, and the axial stretch
/// `1 / (lambda_r lambda_theta)` so that `J = 1`. `theta = Theta + rot + g(Theta)`, `g` periodic with
/// `g' = a (b - w / 2 pi)`; `u` and `F` exact (`F = dx/dX` in cylindrical components).
fn ring_state(scene: &Scene, rot: f64, a: f64, at: f64, w: f64) -> State {
    let mut st = State::initial(scene);
    let lr = 1.05;
    for i in 0..scene.len() {
        let x = scene.x0[i];
        let (rr, th0) = (x[0].hypot(x[1]), x[1].atan2(x[0]));
        let t = wrap_to_pi(th0 - at);
        let (bump, big_b, dbump) = if t.abs() < w {
            let (s, c) = (PI * t / w).sin_cos();
            (0.5 * (1.0 + c), 0.5 * ((t + w) + w / PI * s), -0.5 * PI / w * s)
        } else {
            (0.0, if t < 0.0 { 0.0 } else { w }, 0.0)
        };
        let g = a * (big_b - w * (t + PI) / TAU);
        let gp = a * (bump - w / TAU);
        let lt = lr * (1.0 + gp);
        let lz = 1.0 / (lr * lt);
        let dlz = -lz * lr * a * dbump / lt; // d lambda_z / d Theta
        let th = th0 + rot + g;
        let (r, z) = (lr * rr, lz * x[2]);
        st.u[i] = [r * th.cos() - x[0], r * th.sin() - x[1], z - x[2]];
        let (er, et) = ([th.cos(), th.sin(), 0.0], [-th.sin(), th.cos(), 0.0]);
        let (e_r, e_t) = ([th0.cos(), th0.sin(), 0.0], [-th0.sin(), th0.cos(), 0.0]);
        let mut f = [0.0; 9];
        for p in 0..3 {
            for q in 0..3 {
                let ez = |k: usize| if k == 2 { 1.0 } else { 0.0 };
                f[3 * p + q] = lr * er[p] * e_r[q] + lt * et[p] * e_t[q] + lz * ez(p) * ez(q) + x[2] * dlz / rr * ez(p) * e_t[q];
            }
        }
        st.f[i] = f;
    }
    st
}

fn spread(v: &[f64]) -> f64 {
    let (lo, hi) = v.iter().fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    hi / lo - 1.0
}

#[test]
fn ring_bins_follow_the_cut_planes() {
    let scene = ring();
    let b = bins(&scene);
    assert_eq!(b.count, 779);
    assert!(b.periodic);
    let mut per = vec![0usize; b.count];
    for (i, &k) in b.of.iter().enumerate() {
        per[k as usize] += 1;
        let th = scene.x0[i][1].atan2(scene.x0[i][0]);
        let off = wrap_to_pi(th - b.centre[k as usize]);
        assert!(off.abs() <= 0.5 * b.width * (1.0 + 1e-9), "particle {i} at {off} from its bin centre");
    }
    let (lo, hi) = (per.iter().min().unwrap(), per.iter().max().unwrap());
    assert!(*lo > 0, "empty bin in the default ring");
    assert!((28..=36).contains(lo) && (28..=36).contains(hi), "{lo}..{hi} particles per bin");
    eprintln!("ring bins: {} bins, {lo}..{hi} particles per bin", b.count);
    // Removing exactly the pairs between bins 194 and 195 cuts the ring at the plane between them.
    let signed = |k: u32| ((k as i64 - 195 + b.count as i64 / 2).rem_euclid(b.count as i64)) - b.count as i64 / 2;
    let mut st = State::initial(&scene);
    for i in 0..scene.len() {
        for k in scene.pairs.range(i) {
            let j = scene.pairs.neighbour(i, k);
            if (signed(b.of[i]) < 0) != (signed(b.of[j]) < 0) && signed(b.of[i]).abs() < 20 {
                st.active[k / 32] &= !(1 << (k % 32));
            }
        }
    }
    let cuts = ringsph::analysis::fracture::cut_sections(&scene, &st.active);
    assert_eq!(cuts.len(), 1, "{cuts:?}");
    assert!((cuts[0] - (b.centre[194] + 0.5 * b.width)).abs() < 1e-12, "{} vs {}", cuts[0], b.centre[194] + 0.5 * b.width);
}

#[test]
fn a_ring_is_cut_through_by_a_slanted_crack_at_any_angle() {
    // Pairs across the surface theta = theta0 + k (z - z_c) removed near theta0 (a crack slanted over ~4
    // angular planes): one cut opens the ring (one piece, cut through, no section free of pairs), a second
    // one opposite makes two pieces. theta0 = pi puts the crack on atan2's branch, where the lift of
    // analysis::fracture::cut_through changes by a turn; 0 on the branch of cut_sections' angles.
    let scene = ring();
    let dx = scene.numerics.dx;
    let z: Vec<f64> = scene.x0.iter().map(|x| x[2]).collect();
    let (zlo, zhi) = z.iter().fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    let k = 4.0 * dx / (15.5e-3 * (zhi - zlo));
    let rel = |i: usize, theta0: f64| wrap_to_pi(scene.x0[i][1].atan2(scene.x0[i][0]) - theta0 - k * (z[i] - 0.5 * (zlo + zhi)));
    let whole = State::initial(&scene);
    assert!(!ringsph::analysis::fracture::cut_through(&scene, &whole.active));
    for theta0 in [0.0, 1.0, PI] {
        let mut st = State::initial(&scene);
        let cut = |st: &mut State, at: f64| {
            for i in 0..scene.len() {
                for kk in scene.pairs.range(i) {
                    let j = scene.pairs.neighbour(i, kk);
                    let (a, b) = (rel(i, at), rel(j, at));
                    if (a > 0.0) != (b > 0.0) && a.abs() < 0.5 && b.abs() < 0.5 {
                        st.active[kk / 32] &= !(1 << (kk % 32));
                    }
                }
            }
        };
        cut(&mut st, theta0);
        let f = |st: &State| ringsph::analysis::fracture::fragments(&scene, &st.active, 0.01);
        assert!(ringsph::analysis::fracture::cut_sections(&scene, &st.active).is_empty(), "theta0 {theta0}");
        assert_eq!(f(&st), 1, "theta0 {theta0}");
        let at = ringsph::analysis::fracture::first_cut(&scene, &st.active).unwrap_or_else(|| panic!("theta0 {theta0}: not cut through"));
        let off: Vec<f64> = at.iter().map(|&a| wrap_to_pi(a - theta0)).collect();
        eprintln!("theta0 {theta0}: narrowest sections at {off:?} rad from it");
        assert!(!off.is_empty() && off.iter().all(|o| o.abs() < 3.0 * dx / 15.5e-3), "{off:?}");
        cut(&mut st, theta0 + PI);
        assert_eq!(f(&st), 2, "theta0 {theta0}");
        assert!(ringsph::analysis::fracture::cut_through(&scene, &st.active));
    }
}

#[test]
fn ring_uniform_expansion_is_flat_and_a_planted_neck_is_found() {
    let scene = ring();
    let b = bins(&scene);
    for rot in [0.0, 0.3, PI] {
        let st = ring_state(&scene, rot, 0.0, 0.0, 0.0);
        let p = profile(&scene, &st, &b);
        let s = spread(&p.area_ratio);
        assert!(s < 1e-12, "rot {rot}: area_ratio spread {s:e}");
        assert!(((p.area_ratio[0] - 1.0 / 1.05) / p.area_ratio[0]).abs() < 1e-12, "{}", p.area_ratio[0]);
        assert!(find_necks(&p.area_ratio, 0.1, true).is_empty());
        // The raw area carries the particles-per-bin scatter the ratio removes.
        let raw = spread(&p.area);
        assert!(raw > 0.05, "raw area spread {raw}");
        if rot == 0.0 {
            eprintln!("uniform: area_ratio spread {s:e}, raw area spread {raw:.4}");
        }
    }
    // Plant a neck: hoop stretch up by 30% within +-2 degrees of 90 degrees.
    let quarter = (b.count as f64 / 4.0).round() as usize; // bin 195, centre 90.12 degrees
    for rot in [0.0, PI] {
        let st = ring_state(&scene, rot, 0.3, 0.5 * PI, 2f64.to_radians());
        let p = profile(&scene, &st, &b);
        let d = neck_depths(&p.area_ratio, true);
        let found = find_necks(&p.area_ratio, 0.1, true);
        assert_eq!(found.len(), 1, "{found:?}");
        assert!(found[0].abs_diff(quarter) <= 1, "neck at bin {} ({:.2} deg)", found[0], b.centre[found[0]].to_degrees());
        let depth = d.iter().find(|&&(k, _)| k == found[0]).unwrap().1;
        // Continuum: 1 - (1 - 0.3 w / 2 pi) / (1 + 0.3 (1 - w / 2 pi)) = 0.231.
        assert!((0.20..0.24).contains(&depth), "depth {depth}");
        // Away from the neck the ratio is flat: 1 / (1.05 (1 - 0.3 w / 2 pi)).
        let far = 1.0 / (1.05 * (1.0 - 0.3 * 2f64.to_radians() / TAU));
        let off = (0..b.count).filter(|k| k.abs_diff(quarter) > 8).map(|k| (p.area_ratio[k] / far - 1.0).abs()).fold(0.0, f64::max);
        assert!(off < 1e-9, "off-neck deviation {off:e}");
        if rot == 0.0 {
            eprintln!("planted neck at bin {} ({:.3} deg), depth {depth:.4}, off-neck deviation {off:.1e}", found[0], b.centre[found[0]].to_degrees());
        }
    }
}

/// The ring without the particles of some bins: particle fields filtered, no pairs (profile reads none).
fn without_bins(scene: &Scene, b: &Bins, gone: &[u32]) -> Scene {
    let keep: Vec<usize> = (0..scene.len()).filter(|&i| !gone.contains(&b.of[i])).collect();
    let pick = |v: &[f64]| keep.iter().map(|&i| v[i]).collect::<Vec<_>>();
    let mut s = scene.clone();
    s.x0 = keep.iter().map(|&i| scene.x0[i]).collect();
    s.v0 = keep.iter().map(|&i| scene.v0[i]).collect();
    s.prescribed = keep.iter().map(|&i| scene.prescribed[i]).collect();
    s.body = keep.iter().map(|&i| scene.body[i]).collect();
    s.material = keep.iter().map(|&i| scene.material[i]).collect();
    s.mass = pick(&scene.mass);
    s.volume = pick(&scene.volume);
    s.d0 = pick(&scene.d0);
    s.pairs = ringsph::scene::Pairs::from_rows(vec![Vec::<u32>::new(); keep.len()]);
    s
}

#[test]
fn empty_and_failed_bins() {
    let full = ring();
    let scene = without_bins(&full, &bins(&full), &[100, 300, 301, 778, 0]);
    let b = bins(&scene);
    assert!(![100, 300, 301, 778, 0].iter().any(|k| b.of.contains(k)));
    let mut st = ring_state(&scene, 0.3, 0.0, 0.0, 0.0);
    // Plastic strain linear in the bin index, to check the interpolation.
    for i in 0..scene.len() {
        st.ep[i] = 0.001 * b.of[i] as f64;
    }
    let p = profile(&scene, &st, &b);
    assert!(p.area.iter().chain(&p.area_ratio).chain(&p.ep_mean).all(|x| x.is_finite()));
    let s = spread(&p.area_ratio);
    assert!(s < 1e-12, "area_ratio spread with empty bins {s:e}");
    assert!(find_necks(&p.area_ratio, 0.1, true).is_empty());
    assert!((p.ep_mean[100] - 0.100).abs() < 1e-12 && (p.ep_mean[300] - 0.300).abs() < 1e-12, "{} {}", p.ep_mean[100], p.ep_mean[300]);
    assert!((p.area[100] - 0.5 * (p.area[99] + p.area[101])).abs() < 1e-12 * p.area[100]);
    // Across the seam: bins 778 and 0 empty, 777 and 1 present: 778 = 777 + (1 - 777) / 3 of the way.
    let seam = p.ep_mean[777] + (p.ep_mean[1] - p.ep_mean[777]) / 3.0;
    assert!((p.ep_mean[778] - seam).abs() < 1e-12, "{} vs {seam}", p.ep_mean[778]);
    // A bin whose particles all failed has no area: the deepest neck.
    for i in 0..scene.len() {
        st.failed[i] = b.of[i] == 400;
    }
    let p = profile(&scene, &st, &b);
    assert_eq!(p.area_ratio[400], 0.0);
    assert!((p.ep_mean[400] - 0.4).abs() < 1e-12);
    assert_eq!(find_necks(&p.area_ratio, 0.1, true), vec![400]);
}

#[test]
fn bar_uniform_stretch_and_a_planted_neck() {
    let scene = scene_of("scene = \"bar\"\nmodel = \"model1\"\n");
    let b = bins(&scene);
    assert_eq!(b.count, 176);
    assert!(!b.periodic);
    for (i, &k) in b.of.iter().enumerate() {
        assert!((scene.x0[i][0] - b.centre[k as usize]).abs() < 0.5 * b.width);
    }
    // u_x = s(X) with stretch 1.1 everywhere plus a bump of 30% more near mid-length; J = 1.
    let (mid, w) = (11e-3, 0.5e-3);
    let bar_state = |a: f64| {
        let mut st = State::initial(&scene);
        for i in 0..scene.len() {
            let x = scene.x0[i];
            let t = x[0] - mid;
            let (bump, big) = if t.abs() < w {
                let (s, c) = (PI * t / w).sin_cos();
                (0.5 * (1.0 + c), 0.5 * ((t + w) + w / PI * s))
            } else {
                (0.0, if t < 0.0 { 0.0 } else { w })
            };
            let lx = 1.1 * (1.0 + a * bump);
            st.u[i][0] = 0.1 * x[0] + 1.1 * a * big;
            let lt = 1.0 / lx.sqrt();
            st.u[i][1] = (lt - 1.0) * x[1];
            st.u[i][2] = (lt - 1.0) * x[2];
            st.f[i] = [lx, 0.0, 0.0, 0.0, lt, 0.0, 0.0, 0.0, lt];
        }
        st
    };
    let p = profile(&scene, &bar_state(0.0), &b);
    let s = spread(&p.area_ratio);
    assert!(s < 1e-12, "bar area_ratio spread {s:e}");
    assert!((p.area_ratio[0] * 1.1 - 1.0).abs() < 1e-12);
    assert!(find_necks(&p.area_ratio, 0.1, false).is_empty());
    let p = profile(&scene, &bar_state(0.3), &b);
    let found = find_necks(&p.area_ratio, 0.1, false);
    assert_eq!(found.len(), 1, "{found:?}");
    assert!(found[0].abs_diff(88) <= 1, "{found:?}");
    let depth = neck_depths(&p.area_ratio, false).into_iter().find(|&(k, _)| k == found[0]).unwrap().1;
    assert!((0.15..0.24).contains(&depth), "bar neck depth {depth}");
    eprintln!("bar: planted neck at slab {} (x = {:.4} mm), depth {depth:.4}", found[0], b.centre[found[0]] * 1e3);
}
