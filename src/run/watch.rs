//! The run's watch for the first cut (SPEC §11), advancing the engine between its checks for failures.

use serde::{Deserialize, Serialize};

use crate::engine::Engine;
use crate::output::failures::FailureLog;
use crate::scene::Scene;

/// Detects the first cut when it happens: after every `check` steps in which some particle failed (the
/// engine's failure counter is cheap to read), the graph of active pairs is checked for a cut through the
/// body (SPEC §11; `analysis::fracture::first_cut`). Stops looking once the first cut is found, but goes on
/// logging the checks with failures.
#[derive(Serialize, Deserialize)]
pub(crate) struct FractureWatch {
    /// Steps between checks (`Engine::check_every`).
    pub(crate) check: u64,
    /// The engine's failure count at the last check.
    pub(crate) failures: u64,
    /// `(time, cut sections)` of the first cut.
    pub(crate) first: Option<(f64, Vec<f64>)>,
    /// Whether anything can fail (damage on).
    pub(crate) on: bool,
}

/// The time `steps` steps of `dt` after `t`, as the engines accumulate it (one addition a step, so that it
/// does not depend on how the steps are split).
pub(crate) fn time_after(t: f64, dt: f64, steps: u64) -> f64 {
    (0..steps).fold(t, |t, _| t + dt)
}

impl FractureWatch {
    /// The steps of an advance of `steps` up to its first check (all of them where nothing can fail).
    pub(crate) fn first_check(&self, steps: u64) -> u64 {
        if self.on { self.check.min(steps) } else { steps }
    }

    /// Advances `steps` from `(t0, step0)` at `dt`, of which the first `started` were started already
    /// (`Engine::start_advance`; 0 or [`FractureWatch::first_check`] of `steps`).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn advance(&mut self, engine: &mut dyn Engine, scene: &Scene, steps: u64, (t0, step0, dt): (f64, u64, f64), log: &mut FailureLog, started: u64) -> Result<(), String> {
        if started != 0 && started != self.first_check(steps) {
            return Err(format!("run loop: {started} steps started ahead of an advance of {steps} (its first check is at {})", self.first_check(steps)));
        }
        if !self.on {
            return engine.advance(steps - started);
        }
        let (mut done, mut t) = (0, t0);
        while done < steps {
            let k = self.check.min(steps - done);
            if done > 0 || started == 0 {
                engine.advance(k)?;
            }
            done += k;
            t = time_after(t, dt, k);
            let f = engine.failures();
            if f != self.failures {
                log.failed(scene, t, step0 + done, self.failures, f, || engine.observe()).map_err(|e| format!("the failure history ({} in the run directory): {e}", crate::output::failures::SPOOL))?;
                self.failures = f;
                if self.first.is_none() {
                    if let Some(at) = crate::analysis::fracture::first_cut(scene, &engine.active_pairs()) {
                        self.first = Some((t, at));
                    }
                }
            }
        }
        Ok(())
    }
}
