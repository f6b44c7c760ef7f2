//! Statistics across the seeds of an ensemble: mean, sample standard deviation, extremes, histograms of
//! counts and distributions of measurements that may be missing (nulls counted, never dropped silently).

use serde::Serialize;

/// Mean, sample standard deviation (n - 1; null below two values), minimum and maximum of some values.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stats {
    pub n: usize,
    pub mean: Option<f64>,
    pub sd: Option<f64>,
    pub min: Option<f64>,
    pub max: Option<f64>,
}

impl Stats {
    /// The statistics of `values` (all finite).
    pub fn of(values: &[f64]) -> Stats {
        let n = values.len();
        if n == 0 {
            return Stats { n, mean: None, sd: None, min: None, max: None };
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let sd = (n > 1).then(|| (values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1) as f64).sqrt());
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Stats { n, mean: Some(mean), sd, min: Some(min), max: Some(max) }
    }
}

/// One bar of a histogram of a count (fragments, necks): how many seeds had `value`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Bin {
    pub value: i64,
    pub count: usize,
}

/// Counts of every integer from the smallest value to the largest (zeros included, so it plots as is).
pub fn histogram(values: &[i64]) -> Vec<Bin> {
    let (Some(&lo), Some(&hi)) = (values.iter().min(), values.iter().max()) else { return Vec::new() };
    (lo..=hi).map(|v| Bin { value: v, count: values.iter().filter(|&&x| x == v).count() }).collect()
}

/// The quantiles of a distribution (linear interpolation between the sorted values, R's type 7).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Quantiles {
    pub p05: f64,
    pub p25: f64,
    pub p50: f64,
    pub p75: f64,
    pub p95: f64,
}

/// A measurement over the seeds that some runs may lack (no fracture; a run that ended before 40 us).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Distribution {
    /// Seeds without the measurement (null in their summary).
    pub nulls: usize,
    /// The values of the others, sorted.
    pub values: Vec<f64>,
    #[serde(flatten)]
    pub stats: Stats,
    pub quantiles: Option<Quantiles>,
}

impl Distribution {
    /// The distribution of `values`, `None` counted as null.
    pub fn of(values: &[Option<f64>]) -> Distribution {
        let mut v: Vec<f64> = values.iter().flatten().copied().collect();
        v.sort_by(f64::total_cmp);
        let q = |p: f64| {
            let x = p * (v.len() - 1) as f64;
            let (i, w) = (x.floor() as usize, x - x.floor());
            if i + 1 < v.len() { v[i] + w * (v[i + 1] - v[i]) } else { v[i] }
        };
        let quantiles = (!v.is_empty()).then(|| Quantiles { p05: q(0.05), p25: q(0.25), p50: q(0.5), p75: q(0.75), p95: q(0.95) });
        Distribution { nulls: values.len() - v.len(), stats: Stats::of(&v), quantiles, values: v }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_histogram_and_quantiles() {
        let s = Stats::of(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert_eq!((s.n, s.mean, s.min, s.max), (8, Some(5.0), Some(2.0), Some(9.0)));
        assert!((s.sd.unwrap() - (32.0f64 / 7.0).sqrt()).abs() < 1e-12);
        assert_eq!(Stats::of(&[3.0]).sd, None);
        assert_eq!(Stats::of(&[]).mean, None);
        assert_eq!(histogram(&[3, 5, 3]), vec![Bin { value: 3, count: 2 }, Bin { value: 4, count: 0 }, Bin { value: 5, count: 1 }]);
        let d = Distribution::of(&[Some(4.0), None, Some(1.0), Some(2.0), Some(3.0), Some(5.0)]);
        assert_eq!((d.nulls, d.values.clone()), (1, vec![1.0, 2.0, 3.0, 4.0, 5.0]));
        let q = d.quantiles.unwrap();
        assert_eq!((q.p05, q.p25, q.p50, q.p95), (1.2, 2.0, 3.0, 4.8));
        let none = Distribution::of(&[None, None]);
        assert_eq!((none.nulls, none.quantiles, none.stats.mean), (2, None, None));
    }
}
