//! The `[material]`, `[model]` and `[damage]` tables (SPEC §5, §6, §10): the material's parameters, the
//! model switches and the damage law, each validated by name.

use super::reader::{Result, Section};
use super::units::Dim;
use crate::physics::damage::DamageParams;
use crate::physics::material::Material;
use crate::physics::stress::ModelSwitches;

pub(super) fn read_material(sec: &Section) -> Result<(String, Material)> {
    let preset = sec.choice("preset", &["paper", "al6061-o"], "paper")?;
    let mut m = Material::preset(&preset).expect("listed preset");
    type Field = (&'static str, Dim, fn(&mut Material) -> &mut f64, bool);
    // (key, unit, field, zero allowed)
    let fields: [Field; 18] = [
        ("density", Dim::Density, |m| &mut m.density, false),
        ("shear_modulus", Dim::Stress, |m| &mut m.shear_modulus, false),
        ("A", Dim::Stress, |m| &mut m.jc_a, true),
        ("B", Dim::Stress, |m| &mut m.jc_b, true),
        ("n", Dim::Dimensionless, |m| &mut m.n, false),
        ("C", Dim::Dimensionless, |m| &mut m.jc_c, true),
        ("epdot0", Dim::Rate, |m| &mut m.epdot0, false),
        ("d_cs", Dim::Rate, |m| &mut m.d_cs, false),
        ("E_cs", Dim::Dimensionless, |m| &mut m.e_cs, false),
        ("m", Dim::Dimensionless, |m| &mut m.m, false),
        ("Tm", Dim::Temperature, |m| &mut m.t_melt, false),
        ("Tr", Dim::Temperature, |m| &mut m.t_room, false),
        ("Gamma", Dim::Dimensionless, |m| &mut m.gamma, true),
        ("c", Dim::Velocity, |m| &mut m.c0, false),
        ("S1", Dim::Dimensionless, |m| &mut m.s1, true),
        ("S2", Dim::Dimensionless, |m| &mut m.s2, true),
        ("Cp", Dim::SpecificHeat, |m| &mut m.cp, false),
        ("beta_TQ", Dim::Dimensionless, |m| &mut m.taylor_quinney, true),
    ];
    for (key, dim, field, zero_ok) in fields {
        let default = *field(&mut m);
        *field(&mut m) = if zero_ok { sec.non_negative(key, dim, default)? } else { sec.positive(key, dim, default)? };
    }
    if m.taylor_quinney > 1.0 {
        return Err(sec.error("beta_TQ", &m.taylor_quinney.into(), "must be in [0, 1]"));
    }
    if m.t_melt <= m.t_room {
        return Err(sec.error("Tm", &m.t_melt.into(), &format!("must exceed {} = {}", sec.key("Tr"), m.t_room)));
    }
    sec.finish()?;
    Ok((preset, m))
}

const MODELS: [&str; 6] = ["model1", "model2", "model3", "model4", "model5", "model6"];

/// `model = "model3"`, or a `[model]` table with an optional `preset` and any of the four switches.
pub(super) fn read_model(top: &Section, empty: &toml::Table) -> Result<(Option<String>, ModelSwitches)> {
    if let Some(toml::Value::String(s)) = top.raw("model") {
        return match ModelSwitches::preset(s) {
            Some(m) => Ok((Some(s.clone()), m)),
            None => Err(top.error("model", &s.clone().into(), &format!("expected one of {}", MODELS.join(", ")))),
        };
    }
    let sec = top.section("model", empty)?;
    let preset = match sec.string("preset")? {
        Some(p) if ModelSwitches::preset(&p).is_none() => {
            return Err(sec.error("preset", &p.into(), &format!("expected one of {}", MODELS.join(", "))))
        }
        p => p,
    };
    let base = ModelSwitches::preset(preset.as_deref().unwrap_or("model1")).expect("listed");
    let m = ModelSwitches {
        damage: sec.boolean("damage", base.damage)?,
        strain_rate_extra_term: sec.boolean("strain_rate_extra_term", base.strain_rate_extra_term)?,
        plastic_work_heating: sec.boolean("plastic_work_heating", base.plastic_work_heating)?,
        random_initial_damage: sec.boolean("random_initial_damage", base.random_initial_damage)?,
    };
    sec.finish()?;
    // A preset name is only kept while the switches are still that preset's.
    let preset = preset.filter(|p| ModelSwitches::preset(p) == Some(m));
    Ok((preset, m))
}

pub(super) fn read_damage(sec: &Section) -> Result<DamageParams> {
    let d = DamageParams::default();
    let p = DamageParams {
        s: sec.positive("S", Dim::Stress, d.s)?,
        t: sec.positive("t", Dim::Dimensionless, d.t)?,
        d_c: sec.checked("D_c", Dim::Dimensionless, d.d_c, |x| x > 0.0 && x < 1.0, "must be in (0, 1)")?,
        ep_threshold: sec.non_negative("ep_threshold", Dim::Dimensionless, d.ep_threshold)?,
        alpha: sec.quantity("alpha", Dim::Dimensionless, d.alpha)?,
        beta: sec.quantity("beta", Dim::Dimensionless, d.beta)?,
        weibull_mean: sec.positive("weibull_mean", Dim::Dimensionless, d.weibull_mean)?,
        weibull_sd: sec.positive("weibull_sd", Dim::Dimensionless, d.weibull_sd)?,
        seed: sec.integer("seed", d.seed)?,
    };
    sec.finish()?;
    Ok(p)
}
