//! The quantities `compare` judges resolutions by, as pure functions of a run's columns (tested below with
//! synthetic data).
//!
//! * **Plateau** of the outside strain (bars: `outside_ep`; rings: `probe_opposite_ep`): its value at the end
//!   of the run, and its growth over the last third of the run's time (end value less the value, linearly
//!   interpolated, at `t_end - (t_end - t_0) / 3`). It is **still rising** when that growth exceeds
//!   [`RISING_FRACTION`] of the end value.
//! * **Relative difference** of a run's quantity against the reference run's (the last, finest, given):
//!   `(x - x_ref) / |x_ref|`.
//! * **Verdict**: `within 10%` when `|relative difference| <= tolerance` (issue 7's criterion, tolerance 0.1),
//!   `not within 10%` otherwise, `n/a (...)` when a value is missing (no fracture, no data).

use serde::Serialize;

/// Growth over the last third, as a fraction of the end value, above which the strain is "still rising".
pub const RISING_FRACTION: f64 = 0.02;

/// Issue 7's agreement criterion between resolutions.
pub const TOLERANCE: f64 = 0.10;

/// The outside strain at the end of a run and whether it has stopped growing.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Plateau {
    /// Value at the last row.
    pub strain: f64,
    /// End value less the value at two thirds of the run's time span.
    pub growth_last_third: f64,
    pub rising: bool,
}

impl Plateau {
    pub fn state(&self) -> &'static str {
        if self.rising { "still rising" } else { "plateau" }
    }
}

/// `y(t)` at `at`, linear between the samples (`t` increasing); clamped to the end values outside.
pub fn interp(t: &[f64], y: &[f64], at: f64) -> Option<f64> {
    let n = t.len().min(y.len());
    if n == 0 {
        return None;
    }
    if at <= t[0] {
        return Some(y[0]);
    }
    for k in 1..n {
        if at <= t[k] {
            let span = t[k] - t[k - 1];
            let w = if span > 0.0 { (at - t[k - 1]) / span } else { 1.0 };
            return Some(y[k - 1] + w * (y[k] - y[k - 1]));
        }
    }
    Some(y[n - 1])
}

/// The plateau of `y(t)` (rows with a non-finite value are skipped); `None` with fewer than two rows.
pub fn plateau(t: &[f64], y: &[f64]) -> Option<Plateau> {
    let (t, y): (Vec<f64>, Vec<f64>) = t.iter().zip(y).filter(|(a, b)| a.is_finite() && b.is_finite()).map(|(a, b)| (*a, *b)).unzip();
    if t.len() < 2 {
        return None;
    }
    let (t0, t1) = (t[0], t[t.len() - 1]);
    let end = y[y.len() - 1];
    let growth = end - interp(&t, &y, t1 - (t1 - t0) / 3.0)?;
    Some(Plateau { strain: end, growth_last_third: growth, rising: growth > RISING_FRACTION * end.abs() })
}

/// `(x - reference) / |reference|`; `None` if either is missing or not finite, or the reference is zero.
pub fn rel_diff(x: Option<f64>, reference: Option<f64>) -> Option<f64> {
    match (x, reference) {
        (Some(x), Some(r)) if x.is_finite() && r.is_finite() && r != 0.0 => Some((x - r) / r.abs()),
        _ => None,
    }
}

/// The verdict on a relative difference: `within 10%` / `not within 10%` (the percentage is the tolerance's).
pub fn verdict(rel: f64, tolerance: f64) -> String {
    let pct = format!("{}%", (tolerance * 100.0 * 1e6).round() / 1e6);
    if rel.abs() <= tolerance { format!("within {pct}") } else { format!("not within {pct}") }
}

/// The verdict on a quantity a run may lack (a first fracture time): `n/a (...)` names who lacks it.
pub fn verdict_of(x: Option<f64>, reference: Option<f64>, tolerance: f64) -> (Option<f64>, String) {
    match (x, reference) {
        (None, None) => (None, "n/a (neither has it)".into()),
        (None, Some(_)) => (None, "n/a (this run has none)".into()),
        (Some(_), None) => (None, "n/a (the reference has none)".into()),
        (Some(_), Some(_)) => match rel_diff(x, reference) {
            Some(r) => (Some(r), verdict(r, tolerance)),
            None => (None, "n/a (reference is zero)".into()),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ts(n: usize, end: f64) -> Vec<f64> {
        (0..n).map(|k| end * k as f64 / (n - 1) as f64).collect()
    }

    #[test]
    fn interp_is_linear_and_clamped() {
        let (t, y) = (vec![0.0, 1.0, 3.0], vec![0.0, 10.0, 30.0]);
        assert_eq!(interp(&t, &y, 2.0), Some(20.0));
        assert_eq!(interp(&t, &y, 0.5), Some(5.0));
        assert_eq!(interp(&t, &y, -1.0), Some(0.0));
        assert_eq!(interp(&t, &y, 9.0), Some(30.0));
        assert_eq!(interp(&[], &[], 1.0), None);
    }

    #[test]
    fn a_strain_that_stops_is_a_plateau_and_one_that_grows_is_still_rising() {
        // Ramp to 0.12 at 10 us, then flat to 30 us: the last third (20-30 us) grows by 0.
        let t = ts(301, 30e-6);
        let flat: Vec<f64> = t.iter().map(|&t| 0.12 * (t / 10e-6).min(1.0)).collect();
        let p = plateau(&t, &flat).unwrap();
        assert!((p.strain - 0.12).abs() < 1e-12 && p.growth_last_third.abs() < 1e-12, "{p:?}");
        assert!(!p.rising);
        assert_eq!(p.state(), "plateau");
        // A steady ramp: the last third adds a third of the end value.
        let ramp: Vec<f64> = t.iter().map(|&t| 0.3 * t / 30e-6).collect();
        let p = plateau(&t, &ramp).unwrap();
        assert!((p.growth_last_third - 0.1).abs() < 1e-9, "{p:?}");
        assert!(p.rising);
        assert_eq!(p.state(), "still rising");
    }

    #[test]
    fn the_rising_threshold_is_two_percent_of_the_end_value() {
        // Flat at 0.1 except a last-third rise of g: rising iff g > 0.02 * (0.1 + g).
        let t = ts(31, 30.0);
        let with = |g: f64| -> Vec<f64> { t.iter().map(|&t| if t <= 20.0 { 0.1 } else { 0.1 + g * (t - 20.0) / 10.0 }).collect() };
        assert!(!plateau(&t, &with(0.0019)).unwrap().rising);
        assert!(plateau(&t, &with(0.0022)).unwrap().rising);
        // The last third is measured from the first row, not from zero.
        let t2: Vec<f64> = t.iter().map(|x| x + 30.0).collect();
        let p = plateau(&t2, &with(0.0022)).unwrap();
        assert!((p.growth_last_third - 0.0022).abs() < 1e-12 && p.rising, "{p:?}");
    }

    #[test]
    fn non_finite_rows_are_skipped_and_one_row_gives_none() {
        let t = vec![0.0, 1.0, 2.0, 3.0];
        let y = vec![0.0, 0.1, 0.1, f64::NAN];
        let p = plateau(&t, &y).unwrap();
        assert_eq!(p.strain, 0.1);
        assert!(!p.rising);
        assert_eq!(plateau(&[1.0], &[0.2]), None);
    }

    #[test]
    fn relative_differences_and_verdicts() {
        assert!((rel_diff(Some(11.0), Some(10.0)).unwrap() - 0.1).abs() < 1e-12);
        assert!((rel_diff(Some(9.0), Some(10.0)).unwrap() + 0.1).abs() < 1e-12);
        assert_eq!(rel_diff(Some(1.0), Some(0.0)), None);
        assert_eq!(rel_diff(None, Some(1.0)), None);
        assert_eq!(verdict(0.0999, TOLERANCE), "within 10%");
        assert_eq!(verdict(-0.0999, TOLERANCE), "within 10%");
        assert_eq!(verdict(0.1001, TOLERANCE), "not within 10%");
        assert_eq!(verdict(-0.25, TOLERANCE), "not within 10%");
        assert_eq!(verdict(0.04, 0.05), "within 5%");
        let (r, v) = verdict_of(Some(10.68e-6), Some(12.0e-6), TOLERANCE);
        assert!((r.unwrap() + 0.11).abs() < 1e-12);
        assert_eq!(v, "not within 10%");
        assert_eq!(verdict_of(Some(11.5e-6), Some(12.0e-6), TOLERANCE).1, "within 10%");
        assert_eq!(verdict_of(None, None, TOLERANCE), (None, "n/a (neither has it)".to_string()));
        assert_eq!(verdict_of(None, Some(1.0), TOLERANCE).1, "n/a (this run has none)");
        assert_eq!(verdict_of(Some(1.0), None, TOLERANCE).1, "n/a (the reference has none)");
    }
}
