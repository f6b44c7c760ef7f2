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
    pub hourglass: f64,
    pub renormalisation: Renormalisation,
}

impl NumericsPreset {
    pub const STABILISED: NumericsPreset =
        NumericsPreset { name: "stabilised", kernel_mode: KernelMode::Corrected, hourglass: 0.3, renormalisation: Renormalisation::Continuous };
    pub const PAPER: NumericsPreset =
        NumericsPreset { name: "paper", kernel_mode: KernelMode::Shepard, hourglass: 0.0, renormalisation: Renormalisation::Recompute };
    pub const CHOICES: [&'static str; 2] = ["stabilised", "paper"];

    pub fn named(name: &str) -> NumericsPreset {
        if name == "paper" { Self::PAPER } else { Self::STABILISED }
    }
}
