//! `[loading]` of a ring case (SPEC §8): the current source, the circuit, the coil and the conductor, read
//! and checked (errors name the key and the value, or the currents file and line), and written back.

use std::path::{Path, PathBuf};

use super::reader::{ConfigError, Result, Section};
use super::units::Dim;
use super::Config;
use crate::loading::{Circuit, Conductor, CurrentSource, CurrentTable, LoadingSpec};
use crate::physics::em::Coil;
use crate::scene::ring::RingSpec;

/// The coil as configured (`[loading.coil]`): a single-layer helix centred on the ring's mid-plane.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CoilSpec {
    pub turns: u64,
    pub radius: f64,
    pub pitch: f64,
    pub wire_radius: f64,
}

impl Default for CoilSpec {
    /// shared/data/circuit-start.toml.
    fn default() -> Self {
        CoilSpec { turns: 3, radius: 11.0e-3, pitch: 2.0e-3, wire_radius: 0.5e-3 }
    }
}

impl CoilSpec {
    pub fn coil(&self) -> Coil {
        Coil::helix(self.turns as usize, self.radius, self.pitch, self.wire_radius)
    }
}

/// A ring's loading as configured (`[loading]`, SPEC §8).
#[derive(Clone, Debug, PartialEq)]
pub struct LoadingConfig {
    /// `circuit`, `table` or `none` (initial radial velocity only).
    pub currents: String,
    /// Uniform initial radial velocity [m/s].
    pub radial_velocity: f64,
    /// The currents table (read and checked when the case is loaded), with its path.
    pub table: Option<(PathBuf, CurrentTable)>,
    /// The bank and primary; `voltage` is `loading.voltage`.
    pub circuit: Circuit,
    pub coil: CoilSpec,
    pub conductor: Conductor,
}

impl Default for LoadingConfig {
    /// shared/data/circuit-start.toml, no currents.
    fn default() -> Self {
        LoadingConfig {
            currents: "none".into(),
            radial_velocity: 0.0,
            table: None,
            circuit: Circuit { capacitance: 12e-6, voltage: 0.0, external_inductance: 300e-9, primary_resistance: 20e-3 },
            coil: CoilSpec::default(),
            conductor: Conductor::default(),
        }
    }
}

impl LoadingConfig {
    /// The scene's loading: `None` without currents.
    pub fn spec(&self) -> Option<LoadingSpec> {
        let currents = match self.currents.as_str() {
            "circuit" => CurrentSource::Circuit(self.circuit),
            "table" => CurrentSource::Table(self.table.as_ref().expect("validated: table present").1.clone()),
            _ => return None,
        };
        Some(LoadingSpec { coil: self.coil.coil(), currents, conductor: self.conductor })
    }
}

impl Config {
    pub(super) fn loading_toml(&self) -> toml::Table {
        let l = &self.loading;
        let mut t = toml::Table::new();
        t.insert("currents".into(), l.currents.clone().into());
        t.insert("voltage".into(), l.circuit.voltage.into());
        t.insert("radial_velocity".into(), l.radial_velocity.into());
        if let Some((p, _)) = &l.table {
            let abs = std::fs::canonicalize(p).unwrap_or_else(|_| p.clone());
            t.insert("table".into(), abs.display().to_string().into());
        }
        let mut c = toml::Table::new();
        c.insert("capacitance".into(), l.circuit.capacitance.into());
        c.insert("external_inductance".into(), l.circuit.external_inductance.into());
        c.insert("primary_resistance".into(), l.circuit.primary_resistance.into());
        t.insert("circuit".into(), toml::Value::Table(c));
        let mut coil = toml::Table::new();
        coil.insert("turns".into(), (l.coil.turns as i64).into());
        coil.insert("radius".into(), l.coil.radius.into());
        coil.insert("pitch".into(), l.coil.pitch.into());
        coil.insert("wire_radius".into(), l.coil.wire_radius.into());
        t.insert("coil".into(), toml::Value::Table(coil));
        let mut cond = toml::Table::new();
        cond.insert("resistivity".into(), l.conductor.resistivity.into());
        cond.insert("resistivity_temp_coeff".into(), l.conductor.resistivity_temp_coeff.into());
        cond.insert("reference_temperature".into(), l.conductor.reference_temperature.into());
        t.insert("conductor".into(), toml::Value::Table(cond));
        t
    }
}

const CURRENTS: [&str; 3] = ["circuit", "table", "none"];

/// `[loading]` of a ring (SPEC §8) with its `circuit`, `coil` and `conductor` sub-tables.
pub(super) fn read(sec: &Section, ring: &RingSpec, base: &Path) -> Result<LoadingConfig> {
    let d = LoadingConfig::default();
    let empty = toml::Table::new();
    let currents = sec.choice("currents", &CURRENTS, &d.currents)?;
    let voltage = sec.non_negative("voltage", Dim::Voltage, 0.0)?;
    let radial_velocity = sec.quantity("radial_velocity", Dim::Velocity, 0.0)?;
    let table_name = sec.string("table")?;

    let c = sec.section("circuit", &empty)?;
    let circuit = Circuit {
        capacitance: c.positive("capacitance", Dim::Capacitance, d.circuit.capacitance)?,
        voltage,
        external_inductance: c.non_negative("external_inductance", Dim::Inductance, d.circuit.external_inductance)?,
        primary_resistance: c.non_negative("primary_resistance", Dim::Resistance, d.circuit.primary_resistance)?,
    };
    c.finish()?;

    let k = sec.section("coil", &empty)?;
    let turns = k.integer("turns", d.coil.turns)?;
    if turns == 0 {
        return Err(k.error("turns", &toml::Value::Integer(0), "must be at least 1"));
    }
    let coil = CoilSpec {
        turns,
        radius: k.positive("radius", Dim::Length, d.coil.radius)?,
        pitch: k.non_negative("pitch", Dim::Length, d.coil.pitch)?,
        wire_radius: k.positive("wire_radius", Dim::Length, d.coil.wire_radius)?,
    };
    let inner = ring.radius - 0.5 * ring.thickness;
    if coil.radius + coil.wire_radius >= inner {
        return Err(k.error_at(
            "radius",
            coil.radius,
            &format!(
                "the coil's turns ({} + {} = {:e} m) overlap the ring (inner radius ring.radius - ring.thickness / 2 = {inner:e} m)",
                k.key("radius"),
                k.key("wire_radius"),
                coil.radius + coil.wire_radius
            ),
        ));
    }
    if turns > 1 && coil.pitch < 2.0 * coil.wire_radius {
        let why = format!("the {} = {turns} turns overlap each other (pitch below twice {})", k.key("turns"), k.key("wire_radius"));
        return Err(k.error_at("pitch", coil.pitch, &why));
    }
    k.finish()?;

    let e = sec.section("conductor", &empty)?;
    let conductor = Conductor {
        resistivity: e.positive("resistivity", Dim::Resistivity, d.conductor.resistivity)?,
        resistivity_temp_coeff: e.non_negative("resistivity_temp_coeff", Dim::PerKelvin, d.conductor.resistivity_temp_coeff)?,
        reference_temperature: e.positive("reference_temperature", Dim::Temperature, d.conductor.reference_temperature)?,
    };
    e.finish()?;

    let table = match (currents.as_str(), table_name) {
        ("table", None) => return Err(ConfigError(format!("{}: required with {} = \"table\" (a CSV t_s,I1_A,I2_A)", sec.key("table"), sec.key("currents")))),
        ("table", Some(name)) => {
            let path = base.join(&name);
            let tab = CurrentTable::read(&path).map_err(|e| ConfigError(format!("{} = {name:?}: {e}", sec.key("table"))))?;
            Some((path, tab))
        }
        (_, Some(name)) => return Err(sec.error("table", &name.into(), &format!("only read with {} = \"table\"", sec.key("currents")))),
        (_, None) => None,
    };
    if currents == "circuit" && voltage <= 0.0 {
        return Err(sec.error_at("voltage", voltage, &format!("must be positive with {} = \"circuit\"", sec.key("currents"))));
    }
    sec.finish()?;
    Ok(LoadingConfig { currents, radial_velocity, table, circuit, coil, conductor })
}
