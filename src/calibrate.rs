//! `ringsph-gpu calibrate`: fits the circuit (one set of values for every voltage) so that the 1-D ring
//! model gives the published mean radial velocities at 40 us (Zhang & Ravi-Chandar 2006: about 80 m/s at
//! 5 kV and 200 m/s at 8 kV), starting from a case's circuit (the shipped cases start from
//! shared/data/circuit-start.toml). Levenberg-Marquardt on the logarithms of the free parameters with
//! forward-difference derivatives; each evaluation is one 1-D run per target (milliseconds).

use crate::config::{Config, LoadingConfig};
use crate::ring1d::{from_config, Ring1d};

/// The circuit parameters `calibrate` may free, as `[loading]` keys.
pub const FREE_KEYS: [&str; 5] =
    ["circuit.capacitance", "circuit.external_inductance", "circuit.primary_resistance", "coil.radius", "coil.pitch"];

/// The published end points: (charging voltage [V], mean radial velocity at 40 us [m/s]).
pub const TARGETS: [(f64, f64); 2] = [(5e3, 80.0), (8e3, 200.0)];

/// Time of the fitted velocity [s] and the 1-D model's step [s].
pub const MEASURE_TIME: f64 = 40e-6;
pub const DT_1D: f64 = 2e-9;

fn field<'a>(l: &'a mut LoadingConfig, key: &str) -> &'a mut f64 {
    match key {
        "circuit.capacitance" => &mut l.circuit.capacitance,
        "circuit.external_inductance" => &mut l.circuit.external_inductance,
        "circuit.primary_resistance" => &mut l.circuit.primary_resistance,
        "coil.radius" => &mut l.coil.radius,
        "coil.pitch" => &mut l.coil.pitch,
        _ => unreachable!("checked against FREE_KEYS"),
    }
}

/// The 1-D mean radial velocity at 40 us of `cfg` charged to `voltage`.
pub fn velocity_at_40us(cfg: &Config, voltage: f64) -> Result<f64, String> {
    let mut c = cfg.clone();
    c.loading.circuit.voltage = voltage;
    let model = from_config(&c)?;
    let s = model.simulate(MEASURE_TIME, DT_1D, usize::MAX);
    Ok(Ring1d::at(&s, MEASURE_TIME).map(|s| s.v).unwrap_or(f64::NAN))
}

/// The result of a calibration.
#[derive(Clone, Debug)]
pub struct Calibration {
    /// `(key, start value, fitted value)` of each free parameter, SI.
    pub fitted: Vec<(String, f64, f64)>,
    /// `(voltage, target, 1-D velocity at 40 us)` per target.
    pub residuals: Vec<(f64, f64, f64)>,
    /// The fitted case (its `[loading]` carries the fitted circuit).
    pub config: Config,
    pub iterations: usize,
}

/// Drops a case table's `[loading.circuit]` and `[loading.coil]`, so that they take the defaults of
/// `LoadingConfig`, which are shared/data/circuit-start.toml's: the start of the shipped calibration
/// (`--set` overrides still apply after it).
pub fn from_circuit_start(case: &mut toml::Table) {
    if let Some(toml::Value::Table(l)) = case.get_mut("loading") {
        l.remove("circuit");
        l.remove("coil");
    }
}

/// Fits the `free` keys of `cfg`'s `[loading]` to `targets` (relative velocity residuals, least squares),
/// starting from `cfg`'s values.
pub fn calibrate(cfg: &Config, free: &[String], targets: &[(f64, f64)]) -> Result<Calibration, String> {
    if cfg.loading.currents != "circuit" {
        return Err(format!("calibrate: {} has loading.currents = {:?}; it fits a circuit", cfg.case, cfg.loading.currents));
    }
    for k in free {
        if !FREE_KEYS.contains(&k.as_str()) {
            return Err(format!("calibrate: --free {k}: not a circuit parameter (one of {})", FREE_KEYS.join(", ")));
        }
    }
    if free.is_empty() {
        return Err("calibrate: --free: name at least one parameter".into());
    }
    let with = |x: &[f64]| -> Config {
        let mut c = cfg.clone();
        for (k, v) in free.iter().zip(x) {
            *field(&mut c.loading, k) = v.exp();
        }
        c
    };
    let residual = |x: &[f64]| -> Result<Vec<f64>, String> {
        let c = with(x);
        targets.iter().map(|&(volt, v)| Ok(velocity_at_40us(&c, volt)? / v - 1.0)).collect()
    };
    let mut start = cfg.clone();
    let mut x: Vec<f64> = free.iter().map(|k| field(&mut start.loading, k).ln()).collect();
    let x_start = x.clone();
    let mut r = residual(&x)?;
    let cost = |r: &[f64]| r.iter().map(|e| e * e).sum::<f64>();
    let mut lambda = 1e-3;
    let mut iterations = 0;
    for it in 0..60 {
        iterations = it + 1;
        if cost(&r) < 1e-16 {
            break;
        }
        // Jacobian by forward differences in log space.
        let h = 1e-5;
        let mut jac = vec![vec![0.0; x.len()]; r.len()];
        for p in 0..x.len() {
            let mut xp = x.clone();
            xp[p] += h;
            let rp = residual(&xp)?;
            for (row, (a, b)) in jac.iter_mut().zip(rp.iter().zip(&r)) {
                row[p] = (a - b) / h;
            }
        }
        let n = x.len();
        let solve = |lambda: f64| -> Vec<f64> {
            let mut a = nalgebra::DMatrix::<f64>::zeros(n, n);
            let mut g = nalgebra::DVector::<f64>::zeros(n);
            for (row, e) in jac.iter().zip(&r) {
                for i in 0..n {
                    g[i] -= row[i] * e;
                    for j in 0..n {
                        a[(i, j)] += row[i] * row[j];
                    }
                }
            }
            for i in 0..n {
                a[(i, i)] *= 1.0 + lambda;
                a[(i, i)] += 1e-12;
            }
            a.lu().solve(&g).map(|d| d.iter().map(|v| v.clamp(-0.5, 0.5)).collect()).unwrap_or_else(|| vec![0.0; n])
        };
        let mut improved = false;
        for _ in 0..12 {
            let d = solve(lambda);
            let xn: Vec<f64> = x.iter().zip(&d).map(|(a, b)| a + b).collect();
            let rn = residual(&xn)?;
            if rn.iter().all(|e| e.is_finite()) && cost(&rn) < cost(&r) {
                x = xn;
                r = rn;
                lambda = (lambda / 3.0).max(1e-9);
                improved = true;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    let config = with(&x);
    let residuals = targets.iter().zip(&r).map(|(&(volt, v), e)| (volt, v, v * (1.0 + e))).collect();
    let fitted = free.iter().zip(x_start.iter().zip(&x)).map(|(k, (a, b))| (k.clone(), a.exp(), b.exp())).collect();
    Ok(Calibration { fitted, residuals, config, iterations })
}

/// The shipped cases that carry the calibrated circuit.
pub const WRITTEN_CASES: [&str; 4] = ["5kv", "6kv", "7kv", "8kv"];

const BEGIN: &str = "# --- calibrated circuit: written by `ringsph-gpu calibrate` ---";
const END: &str = "# --- end of calibrated circuit ---";

/// The `[loading.circuit]` and `[loading.coil]` tables of a calibration, with its inputs, fitted values,
/// residuals and command as comments.
pub fn block(cal: &Calibration, command: &str) -> String {
    use std::fmt::Write;
    let l = &cal.config.loading;
    let mut s = String::new();
    let _ = writeln!(s, "{BEGIN}");
    let _ = writeln!(s, "# command: {command}");
    let _ = writeln!(s, "# 1-D ring model (src/ring1d.rs), targets: mean radial velocity at 40 us of 80 m/s at 5 kV and 200 m/s at 8 kV");
    for (k, a, b) in &cal.fitted {
        let _ = writeln!(s, "# fitted {k}: {a:.6e} -> {b:.6e}");
    }
    for (volt, target, got) in &cal.residuals {
        let _ = writeln!(s, "# residual at {:.0} kV: {got:.4} m/s against {target} m/s ({:+.2e} relative)", volt / 1e3, got / target - 1.0);
    }
    let _ = writeln!(s, "[loading.circuit]");
    let _ = writeln!(s, "capacitance = {:e}            # F", l.circuit.capacitance);
    let _ = writeln!(s, "external_inductance = {:e}    # H", l.circuit.external_inductance);
    let _ = writeln!(s, "primary_resistance = {:e}     # Ohm", l.circuit.primary_resistance);
    let _ = writeln!(s);
    let _ = writeln!(s, "[loading.coil]                 # a single-layer helix centred on the ring's mid-plane");
    let _ = writeln!(s, "turns = {}", l.coil.turns);
    let _ = writeln!(s, "radius = {:e}                  # m", l.coil.radius);
    let _ = writeln!(s, "pitch = {:e}                   # m", l.coil.pitch);
    let _ = writeln!(s, "wire_radius = {:e}             # m", l.coil.wire_radius);
    let _ = write!(s, "{END}");
    s
}

/// Replaces the calibrated block of a case file (between its markers) by this calibration's.
pub fn write_block(path: &std::path::Path, cal: &Calibration, command: &str) -> Result<(), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let (Some(a), Some(b)) = (text.find(BEGIN), text.find(END)) else {
        return Err(format!("{}: no calibrated-circuit block (the lines {BEGIN:?} ... {END:?})", path.display()));
    };
    let new = format!("{}{}{}", &text[..a], block(cal, command), &text[b + END.len()..]);
    let dir = path.parent().unwrap_or(std::path::Path::new("."));
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("case.toml");
    crate::output::write_atomic(dir, name, new.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))
}

/// The printed report: the fit, then the 1-D predictions at 5-8 kV (6 and 7 kV are predictions, not fits).
pub fn report(cal: &Calibration, command: &str) -> Result<String, String> {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(s, "calibration of the circuit against the 1-D ring model ({} iterations)", cal.iterations);
    for (k, a, b) in &cal.fitted {
        let _ = writeln!(s, "  {k:<30} {a:.6e} -> {b:.6e}");
    }
    let _ = writeln!(s, "\n| V0 | 1-D v(40 us) [m/s] | target | peak I1 [kA] | peak I2 [kA] | T(40 us) [K] | r(40 us) [mm] |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for kv in [5.0, 6.0, 7.0, 8.0] {
        let mut c = cal.config.clone();
        c.loading.circuit.voltage = kv * 1e3;
        let m = from_config(&c)?;
        let samples = m.simulate(MEASURE_TIME, DT_1D, 10);
        let at = Ring1d::at(&samples, MEASURE_TIME).ok_or("1-D run ended early")?;
        let p1 = samples.iter().map(|x| x.i1.abs()).fold(0.0, f64::max);
        let p2 = samples.iter().map(|x| x.i2.abs()).fold(0.0, f64::max);
        let target = TARGETS.iter().find(|t| t.0 == kv * 1e3).map_or("prediction".to_string(), |t| format!("{} (fit)", t.1));
        let _ = writeln!(s, "| {kv} kV | {:.2} | {target} | {:.2} | {:.2} | {:.1} | {:.3} |", at.v, p1 / 1e3, p2 / 1e3, at.temp, at.r * 1e3);
    }
    let _ = writeln!(s, "\n{}", block(cal, command));
    Ok(s)
}
