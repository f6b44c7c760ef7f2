//! `numerics.preset` (SPEC §12): the defaults of the kernel mode and the stabilisation, as a whole.

use crate::physics::kernel::KernelMode;
use crate::scene::Renormalisation;

/// The defaults of the kernel mode and the stabilisation (`numerics.preset`, SPEC §12): explicit keys
/// override them. `stabilised` (the default of every case) is what passes the verification and converges
/// under refinement (README "Numerics: the defaults and why"); `paper` is the paper's own numerics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NumericsPreset {
    pub name: &'static str,
    pub kernel_mode: KernelMode,
    /// The hourglass coefficient; with `hourglass_length`, its floor.
    pub hourglass: f64,
    /// Where the coefficient `(l / h)^2` of this penalty length exceeds `hourglass` (finer scenes), it is the
    /// coefficient: the penalty's length, which sets the neck, then stays fixed under refinement (README
    /// "What sets the neck").
    pub hourglass_length: Option<f64>,
    pub renormalisation: Renormalisation,
    /// The diameter of SPEC §7's visibility cone at the failed particle, in units of `dx`.
    pub cone_diameter: f64,
}

/// The stabilised preset's penalty length: the coefficient 0.3 at `dx = 0.125 mm`, `h = 1.3 dx` (bar-5k and
/// the rings), `l = h sqrt(0.3)`.
pub const HOURGLASS_LENGTH: f64 = 8.900491559458949e-5;

/// The stabilised preset's cone diameter [dx]: that of the sphere of a particle's volume `dx^3`,
/// `(6 / pi)^(1/3)`. A failed cross-section then hides every pair that crosses it (SPEC §7's `dx` leaves the
/// diagonal pairs such as (0,0,0)-(2,1,1) dx, which need 1.2247 dx: README "What the crack criterion sees").
pub const CONE_SPHERE: f64 = 1.2407009817988002;

impl NumericsPreset {
    pub const STABILISED: NumericsPreset =
        NumericsPreset {
            name: "stabilised",
            kernel_mode: KernelMode::Corrected,
            hourglass: 0.3,
            hourglass_length: Some(HOURGLASS_LENGTH),
            renormalisation: Renormalisation::Continuous,
            cone_diameter: CONE_SPHERE,
        };
    pub const PAPER: NumericsPreset = NumericsPreset {
        name: "paper",
        kernel_mode: KernelMode::Shepard,
        hourglass: 0.0,
        hourglass_length: None,
        renormalisation: Renormalisation::Recompute,
        cone_diameter: 1.0,
    };
    pub const CHOICES: [&'static str; 2] = ["stabilised", "paper"];

    pub fn named(name: &str) -> NumericsPreset {
        if name == "paper" { Self::PAPER } else { Self::STABILISED }
    }

    /// The hourglass coefficient at smoothing length `h` from `numerics.hourglass` (`coefficient`) and
    /// `numerics.hourglass_length` (`length`), with where it came from for messages ("" when given): a
    /// length gives `(l / h)^2` (a coefficient given beside it must agree), a coefficient alone is taken as
    /// it is, and without either the preset's coefficient holds, or its length's where that is larger.
    pub fn hourglass_at(&self, coefficient: Option<f64>, length: Option<f64>, h: f64) -> Result<(f64, String), String> {
        let of = |l: f64| (l / h).powi(2);
        match (coefficient, length, self.hourglass_length) {
            (c, Some(l), _) => {
                let from_length = of(l);
                if let Some(c) = c.filter(|c| (c - from_length).abs() > 1e-9 * from_length) {
                    return Err(format!(
                        "numerics.hourglass = {c} and numerics.hourglass_length = {l} m disagree: the length gives the coefficient \
                         (l / h)^2 = {from_length} at h = kernel.h_over_dx * dx = {h} m; give one of them"
                    ));
                }
                Ok((from_length, " (from numerics.hourglass_length)".into()))
            }
            (Some(c), None, _) => Ok((c, String::new())),
            (None, None, Some(l)) if of(l) > self.hourglass => {
                Ok((of(l), format!(" (from the penalty length {:.4} mm of numerics.preset = \"{}\")", l * 1e3, self.name)))
            }
            (None, None, _) => Ok((self.hourglass, format!(" (the default of numerics.preset = \"{}\")", self.name))),
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_stabilised_length_is_the_coefficient_0_3_at_dx_0_125_mm() {
        let h = 1.3 * 0.125e-3;
        assert!(((super::HOURGLASS_LENGTH / h).powi(2) - 0.3).abs() < 1e-14);
    }

    #[test]
    fn the_stabilised_cone_is_the_sphere_of_a_particles_volume() {
        let d = super::CONE_SPHERE;
        assert!((std::f64::consts::PI / 6.0 * d.powi(3) - 1.0).abs() < 1e-14);
    }
}
