//! `profile.csv`: the cross-section profile (SPEC §11) at the end of a run, one row per bin — what the
//! neck detector read, so that the neck's shape can be compared between runs (`ringsph-gpu compare`).

use std::fmt::Write as _;
use std::path::Path;

use crate::analysis::necks::{Bins, Profile};

use super::write_atomic;

/// The position column: a bar's bins are slabs along `x`, a ring's are angular.
pub fn position_column(periodic: bool) -> &'static str {
    if periodic { "angle_rad" } else { "x_m" }
}

/// The text of `profile.csv`: `x_m` (bar: reference `x` of the slab's centre) or `angle_rad` (ring: reference
/// angle of the bin's centre), `area_m2` (current cross-section), `area_ratio` (to the bin's reference area)
/// and `ep_mean` (mean effective plastic strain of the bin's particles, failed ones included).
pub fn profile_csv(bins: &Bins, profile: &Profile) -> String {
    let mut text = format!("{},area_m2,area_ratio,ep_mean\n", position_column(bins.periodic));
    for b in 0..bins.count {
        let _ = writeln!(text, "{:e},{:e},{:e},{:e}", bins.centre[b], profile.area[b], profile.area_ratio[b], profile.ep_mean[b]);
    }
    text
}

/// Writes `dir/profile.csv` atomically.
pub fn write_profile(dir: &Path, bins: &Bins, profile: &Profile) -> std::io::Result<()> {
    write_atomic(dir, "profile.csv", profile_csv(bins, profile).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_row_per_bin_with_the_named_columns() {
        let bins = Bins { count: 2, periodic: false, of: vec![0, 1], centre: vec![0.5e-3, 1.5e-3], width: 1e-3 };
        let p = Profile { area: vec![1e-7, 2e-7], area_ratio: vec![0.5, 1.0], ep_mean: vec![0.3, 0.1] };
        let text = profile_csv(&bins, &p);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "x_m,area_m2,area_ratio,ep_mean");
        assert_eq!(lines.len(), 3);
        let row: Vec<f64> = lines[1].split(',').map(|c| c.parse().unwrap()).collect();
        assert_eq!(row, vec![0.5e-3, 1e-7, 0.5, 0.3]);
        let ring = Bins { periodic: true, ..bins };
        assert!(profile_csv(&ring, &p).starts_with("angle_rad,"));
    }
}
