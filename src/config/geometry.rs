//! The `[bar]` and `[ring]` tables (SPEC §9): geometry and spacing, validated against each other.

use super::reader::{Result, Section};
use super::units::Dim;
use crate::scene::bar::BarSpec;
use crate::scene::ring::RingSpec;

pub(super) fn read_bar(sec: &Section) -> Result<BarSpec> {
    let d = BarSpec::default();
    let b = BarSpec {
        length: sec.positive("length", Dim::Length, d.length)?,
        thickness: sec.positive("thickness", Dim::Length, d.thickness)?,
        height: sec.positive("height", Dim::Length, d.height)?,
        dx: sec.positive("dx", Dim::Length, d.dx)?,
        v_end: sec.quantity("v_end", Dim::Velocity, d.v_end)?,
        grip: sec.non_negative("grip", Dim::Length, d.grip)?,
        defect: sec.boolean("defect", d.defect)?,
        defect_length: sec.positive("defect_length", Dim::Length, d.defect_length)?,
        defect_depth: sec.positive("defect_depth", Dim::Length, d.defect_depth)?,
        defect_hardening: sec.checked("defect_hardening", Dim::Dimensionless, d.defect_hardening, |x| (0.0..=1.0).contains(&x), "must be in [0, 1]")?,
        disorder: sec.checked("disorder", Dim::Dimensionless, d.disorder, |x| (0.0..0.5).contains(&x), "must be in [0, 0.5)")?,
    };
    let bad = |k: &str, x: f64, why: &str| Err(sec.error_at(k, x, why));
    if b.dx > b.thickness.min(b.height) {
        return bad("dx", b.dx, &format!("must not exceed {} ({:e} m) and {} ({:e} m)", sec.key("thickness"), b.thickness, sec.key("height"), b.height));
    }
    if 2.0 * b.grip + 4.0 * b.dx > b.length {
        let why = format!("the two grips leave less than 4 particles ({}) of free {} ({:e} m)", sec.key("dx"), sec.key("length"), b.length);
        return bad("grip", b.grip, &why);
    }
    if b.defect_depth >= b.thickness {
        return bad("defect_depth", b.defect_depth, &format!("must be less than {} ({:e} m)", sec.key("thickness"), b.thickness));
    }
    sec.finish()?;
    Ok(b)
}

pub(super) fn read_ring(sec: &Section) -> Result<RingSpec> {
    let d = RingSpec::default();
    let r = RingSpec {
        radius: sec.positive("radius", Dim::Length, d.radius)?,
        thickness: sec.positive("thickness", Dim::Length, d.thickness)?,
        height: sec.positive("height", Dim::Length, d.height)?,
        dx: sec.positive("dx", Dim::Length, d.dx)?,
    };
    if r.dx > r.thickness.min(r.height) {
        let why = format!("must not exceed {} ({:e} m) and {} ({:e} m)", sec.key("thickness"), r.thickness, sec.key("height"), r.height);
        return Err(sec.error_at("dx", r.dx, &why));
    }
    if r.thickness >= 2.0 * r.radius {
        return Err(sec.error_at("thickness", r.thickness, &format!("must be less than the diameter (2 {} = {:e} m)", sec.key("radius"), 2.0 * r.radius)));
    }
    sec.finish()?;
    Ok(r)
}
