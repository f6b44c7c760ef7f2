//! Reference neighbour search: a cell list on `X`, once, into CSR (SPEC §1). Pairs never cross bodies.

use rayon::prelude::*;

/// Neighbour lists in compressed-sparse-row form: the neighbours of `i` are
/// `neighbours[offsets[i]..offsets[i+1]]`, sorted ascending, self excluded. Pair `k` is `(i, neighbours[k])`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pairs {
    pub offsets: Vec<u32>,
    pub neighbours: Vec<u32>,
}

impl Pairs {
    pub fn len(&self) -> usize {
        self.neighbours.len()
    }

    pub fn is_empty(&self) -> bool {
        self.neighbours.is_empty()
    }

    pub fn range(&self, i: usize) -> std::ops::Range<usize> {
        self.offsets[i] as usize..self.offsets[i + 1] as usize
    }

    /// The index of pair `(i, j)` in the CSR arrays, if `j` is a reference neighbour of `i`.
    pub fn find(&self, i: usize, j: u32) -> Option<usize> {
        let r = self.range(i);
        self.neighbours[r.clone()].binary_search(&j).ok().map(|k| r.start + k)
    }
}

/// All pairs closer than `radius` in the reference configuration, within the same body.
pub fn build(x: &[[f64; 3]], body: &[u32], radius: f64) -> Pairs {
    let n = x.len();
    if n == 0 {
        return Pairs { offsets: vec![0], neighbours: vec![] };
    }
    let (lo, hi) = super::bounds(x).expect("non-empty");
    let dims: [usize; 3] = std::array::from_fn(|a| (((hi[a] - lo[a]) / radius).floor() as usize + 1).max(1));
    let cell_of = |p: &[f64; 3]| -> [usize; 3] {
        std::array::from_fn(|a| (((p[a] - lo[a]) / radius) as usize).min(dims[a] - 1))
    };
    let flat = |c: [usize; 3]| (c[2] * dims[1] + c[1]) * dims[0] + c[0];
    // Counting sort of particles by cell.
    let ncell = dims[0] * dims[1] * dims[2];
    let mut start = vec![0u32; ncell + 1];
    let cells: Vec<usize> = x.iter().map(|p| flat(cell_of(p))).collect();
    for &c in &cells {
        start[c + 1] += 1;
    }
    for c in 0..ncell {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut sorted = vec![0u32; n];
    for (i, &c) in cells.iter().enumerate() {
        sorted[fill[c] as usize] = i as u32;
        fill[c] += 1;
    }
    let r2 = radius * radius;
    let search = |i: usize| {
            let c = cell_of(&x[i]);
            let mut out = Vec::with_capacity(96);
            for dz in -1i64..=1 {
                for dy in -1i64..=1 {
                    for dxc in -1i64..=1 {
                        let cc = [c[0] as i64 + dxc, c[1] as i64 + dy, c[2] as i64 + dz];
                        if (0..3).any(|a| cc[a] < 0 || cc[a] >= dims[a] as i64) {
                            continue;
                        }
                        let f = flat([cc[0] as usize, cc[1] as usize, cc[2] as usize]);
                        for &j in &sorted[start[f] as usize..start[f + 1] as usize] {
                            let j_us = j as usize;
                            if j_us == i || body[j_us] != body[i] {
                                continue;
                            }
                            let d2: f64 = (0..3).map(|a| (x[j_us][a] - x[i][a]).powi(2)).sum();
                            if d2 < r2 {
                                out.push(j);
                            }
                        }
                    }
                }
            }
            out.sort_unstable();
            out
    };
    // Blocks of particles searched in parallel and appended in order: the transient lists stay small
    // (the 366k bar has ~28M pairs; one Vec per particle for all of them would double the peak memory).
    let mut offsets = Vec::with_capacity(n + 1);
    offsets.push(0u32);
    let total: usize = (0..n).into_par_iter().map(|i| search(i).len()).sum();
    let mut neighbours = Vec::with_capacity(total);
    for block in (0..n).collect::<Vec<_>>().chunks(8192) {
        let lists: Vec<Vec<u32>> = block.par_iter().map(|&i| search(i)).collect();
        for l in lists {
            neighbours.extend_from_slice(&l);
            offsets.push(neighbours.len() as u32);
        }
    }
    Pairs { offsets, neighbours }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_brute_force_and_is_symmetric() {
        let mut x = Vec::new();
        for i in 0..7 {
            for j in 0..5 {
                for k in 0..3 {
                    x.push([i as f64 * 0.1 + 0.01 * (j as f64).sin(), j as f64 * 0.1, k as f64 * 0.1]);
                }
            }
        }
        let body: Vec<u32> = (0..x.len()).map(|i| (i >= 60) as u32).collect();
        let r = 0.26;
        let p = build(&x, &body, r);
        for i in 0..x.len() {
            let brute: Vec<u32> = (0..x.len())
                .filter(|&j| j != i && body[i] == body[j] && (0..3).map(|a| (x[i][a] - x[j][a]).powi(2)).sum::<f64>() < r * r)
                .map(|j| j as u32)
                .collect();
            assert_eq!(&p.neighbours[p.range(i)], &brute[..]);
            for &j in &brute {
                assert!(p.find(j as usize, i as u32).is_some());
            }
        }
    }
}
