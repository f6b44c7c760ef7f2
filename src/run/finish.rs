//! The end of a run, single or batched: necks and (rings) probes of the final state, `profile.csv`,
//! `ep_bins.csv`, series.csv's final form, the recordings, the failure log, `summary.json` and the figures.

use std::path::Path;

use super::RunState;
use crate::analysis::divergence::Divergence;
use crate::analysis::{necks, SeriesRow};
use crate::config::Config;
use crate::engine::State;
use crate::loading::BodyLoading;
use crate::output::frames::Recorder;
use crate::output::{write_atomic, RingSummary, Series, Summary};
use crate::scene::{Scene, SceneKind};

/// What the end of a run takes from its engine and its loop.
pub(crate) struct Ending {
    /// `Engine::name`, `Engine::adapter`.
    pub engine: &'static str,
    /// Why this engine (`--engine auto`'s choice, or the engine asked for).
    pub engine_choice: String,
    /// The passes the engine ran and skipped, with why.
    pub plan: crate::engine::plan::PassPlan,
    pub adapter: String,
    /// The loading of the run's bodies at its end (`Engine::loading`).
    pub loading: Vec<BodyLoading>,
    pub kernel_fallbacks: usize,
    /// `completed` or `interrupted` (`diverged` where `diverged` is set), with its message.
    pub status: &'static str,
    pub message: Option<String>,
    pub diverged: Option<Divergence>,
    /// Wall time of the run [s].
    pub wall: f64,
}

/// Writes the end-of-run outputs of a run of `cfg` on `scene` into `out` from its final `state` and its
/// loop's bookkeeping `rs`, and returns its summary.
#[allow(clippy::too_many_arguments)]
pub(crate) fn finish(cfg: &Config, out: &Path, scene: &Scene, state: State, mut rs: RunState, series: Series, recorder: Recorder, bins: &necks::Bins, end: Ending) -> Result<Summary, String> {
    let io = |e: std::io::Error| format!("{}: {e}", out.display());
    let Ending { engine, engine_choice, plan, adapter, loading, kernel_fallbacks, mut status, mut message, diverged, wall } = end;
    let is_ring = matches!(scene.kind, SceneKind::Ring { .. });
    if let Some(d) = &diverged {
        status = "diverged";
        message = Some(d.message());
    }
    let (steps, time) = (state.step, state.time);

    // End of run: necks of the final cross-section profile, then (rings) the probes chosen from them.
    let profile = necks::profile(scene, &state, bins);
    let neck_bins = necks::find_necks(&profile.area_ratio, cfg.analysis.neck_depth, bins.periodic);
    crate::output::profile::write_profile(out, bins, &profile).map_err(io)?;
    let first_fracture = rs.watch.first.clone();
    let max_damage = (0..scene.len()).filter(|&i| !state.failed[i]).map(|i| state.d[i]).fold(0.0, f64::max);
    let mut header = SeriesRow::header(scene);
    let mut ring_summary = None;
    if is_ring {
        let probes = probe_bins(scene, bins, &profile, &neck_bins, first_fracture.as_ref().map(|f| f.1[0]), cfg.analysis.probe_near_distance);
        header.extend(["probe_neck_ep", "probe_near_ep", "probe_opposite_ep"]);
        for (r, (_, ep)) in rs.rows.iter_mut().zip(&rs.ep_rows) {
            r.extend(probes.iter().map(|&b| ep[b]));
        }
        write_ep_bins(out, bins, &rs.ep_rows).map_err(io)?;
        ring_summary = Some(RingSummary {
            radial_velocity_40us_m_s: rs.measured.map(|m| m.radial_velocity),
            mean_temperature_40us_K: rs.measured.map(|m| m.temperature),
            peak_I1_A: loading.first().map_or(0.0, |l| l.peak_i1),
            peak_I2_A: loading.first().map_or(0.0, |l| l.peak_i2),
            max_temperature_K: rs.max_temperature,
            probe_angles_rad: probes.map(|b| bins.centre[b]),
        });
    }
    if is_ring {
        series.replace(&header, &rs.rows).map_err(io)?;
    } else {
        series.finish().map_err(io)?;
    }
    let damage_grid = crate::output::figures::DamageGrid::of(scene, &state);
    drop(state);
    recorder.finish().map_err(io)?;
    rs.failure_log.write(out).map_err(io)?;
    let summary = Summary {
        case: cfg.case.clone(),
        version: env!("CARGO_PKG_VERSION").to_string(),
        engine: engine.to_string(),
        adapter,
        particles: scene.len(),
        pairs: scene.pairs.len(),
        steps,
        dt_s: rs.dt,
        end_time_s: time,
        wall_s: wall,
        particle_steps_per_s: scene.len() as f64 * steps as f64 / wall.max(1e-9),
        energy_residual: rs.ledger.max_residual,
        status: status.to_string(),
        message,
        diverged_step: diverged.as_ref().map(|d| d.step),
        diverged_particle: diverged.as_ref().map(|d| d.particle),
        diverged_quantity: diverged.map(|d| d.quantity),
        kernel_fallbacks,
        engine_choice,
        passes_run: plan.run,
        passes_skipped: plan.skipped,
        first_fracture_time_s: first_fracture.as_ref().map(|f| f.0),
        first_fracture_at: first_fracture.map(|f| f.1).unwrap_or_default(),
        first_fracture_resolution_s: rs.watch.check as f64 * rs.dt,
        fragments: rs.fragments,
        failed_particles: rs.failed_particles,
        max_damage,
        necks: neck_bins.len(),
        neck_at: neck_bins.iter().map(|&b| bins.centre[b]).collect(),
        ring: ring_summary,
    };
    let json = serde_json::to_string_pretty(&summary).expect("serialisable summary");
    write_atomic(out, "summary.json", json.as_bytes()).map_err(io)?;
    if let Err(e) = crate::output::figures::write(out, scene, &summary, &header, &rs.rows, damage_grid.as_ref()) {
        eprintln!("error: figures not written: {e}");
    }
    Ok(summary)
}

/// The probe bins of a ring (SPEC §11): the first neck to fracture (the bin beside the first cut with the
/// larger plastic strain; without a cut, the deepest neck; without a neck, the most strained bin), the bin
/// `near` along the circumference from it, and the bin diametrically opposite.
fn probe_bins(scene: &Scene, bins: &necks::Bins, profile: &necks::Profile, neck_bins: &[usize], first_cut: Option<f64>, near: f64) -> [usize; 3] {
    let m = bins.count;
    let ep = &profile.ep_mean;
    let neck = match (first_cut, neck_bins.is_empty()) {
        (Some(angle), _) => {
            // The cut plane at (k + 1/2) 2pi/M lies between bins k and k + 1.
            let k = ((angle / bins.width - 0.5).round() as usize) % m;
            if ep[(k + 1) % m] > ep[k] { (k + 1) % m } else { k }
        }
        (None, false) => *neck_bins.iter().min_by(|&&a, &&b| profile.area_ratio[a].total_cmp(&profile.area_ratio[b])).unwrap(),
        (None, true) => (0..m).max_by(|&a, &b| ep[a].total_cmp(&ep[b])).unwrap_or(0),
    };
    let radius = match scene.kind {
        SceneKind::Ring { radius } => radius,
        SceneKind::Bar { .. } => unreachable!("ring probes"),
    };
    let offset = ((near / (radius * bins.width)).round() as usize).max(1);
    [neck, (neck + offset) % m, (neck + m / 2) % m]
}

/// `ep_bins.csv`: the mean effective plastic strain of every angular bin at every output row, so that any
/// probe can be picked after the run. Columns are named by the bin's reference angle in degrees.
fn write_ep_bins(dir: &Path, bins: &necks::Bins, rows: &[(f64, Vec<f64>)]) -> std::io::Result<()> {
    use std::fmt::Write as _;
    let mut text = String::from("t_s");
    for c in &bins.centre {
        let _ = write!(text, ",ep_{:.3}deg", c.to_degrees());
    }
    text.push('\n');
    for (t, ep) in rows {
        let _ = write!(text, "{t:e}");
        for e in ep {
            let _ = write!(text, ",{e:e}");
        }
        text.push('\n');
    }
    write_atomic(dir, "ep_bins.csv", text.as_bytes())
}
