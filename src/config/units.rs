//! Physical quantities in configs: a bare number is SI; a string `"<number> <unit>"` is converted to SI.

/// What a quantity measures; each knows the units it accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dim {
    Dimensionless,
    Length,
    Time,
    Velocity,
    Stress,
    Density,
    Rate,
    Temperature,
    SpecificHeat,
    Voltage,
    Current,
    Capacitance,
    Inductance,
    Resistance,
    Resistivity,
    PerKelvin,
}

impl Dim {
    /// Accepted units and their factor to SI.
    fn units(self) -> &'static [(&'static str, f64)] {
        match self {
            Dim::Dimensionless => &[("", 1.0), ("%", 0.01)],
            Dim::Length => &[("m", 1.0), ("cm", 1e-2), ("mm", 1e-3), ("um", 1e-6)],
            Dim::Time => &[("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("ns", 1e-9)],
            Dim::Velocity => &[("m/s", 1.0), ("km/s", 1e3), ("mm/us", 1e3), ("cm/us", 1e4)],
            Dim::Stress => &[("Pa", 1.0), ("kPa", 1e3), ("MPa", 1e6), ("GPa", 1e9), ("Mbar", 1e11)],
            Dim::Density => &[("kg/m3", 1.0), ("g/cm3", 1e3)],
            Dim::Rate => &[("1/s", 1.0), ("1/ms", 1e3), ("1/us", 1e6)],
            Dim::Temperature => &[("K", 1.0)],
            Dim::SpecificHeat => &[("J/(kg K)", 1.0), ("J/kg/K", 1.0)],
            Dim::Voltage => &[("V", 1.0), ("kV", 1e3)],
            Dim::Current => &[("A", 1.0), ("kA", 1e3)],
            Dim::Capacitance => &[("F", 1.0), ("mF", 1e-3), ("uF", 1e-6), ("nF", 1e-9)],
            Dim::Inductance => &[("H", 1.0), ("mH", 1e-3), ("uH", 1e-6), ("nH", 1e-9)],
            Dim::Resistance => &[("Ohm", 1.0), ("mOhm", 1e-3)],
            Dim::Resistivity => &[("Ohm m", 1.0)],
            Dim::PerKelvin => &[("1/K", 1.0)],
        }
    }

    /// Parses `"0.125 mm"` (or `"0.125mm"`) into SI. The error says which units are accepted.
    pub fn parse(self, text: &str) -> Result<f64, String> {
        let t = text.trim();
        let split = t
            .char_indices()
            .find(|&(i, c)| !(c.is_ascii_digit() || c == '.' || c == '+' || c == '-' || ((c == 'e' || c == 'E') && i > 0 && t[i + 1..].starts_with(|d: char| d.is_ascii_digit() || d == '-' || d == '+'))))
            .map(|(i, _)| i)
            .unwrap_or(t.len());
        let (num, unit) = (t[..split].trim(), t[split..].trim());
        let value: f64 = num.parse().map_err(|_| format!("not a number with a unit: {text:?}"))?;
        let units = self.units();
        match units.iter().find(|(u, _)| *u == unit) {
            Some((_, factor)) => Ok(value * factor),
            None => {
                let names: Vec<&str> = units.iter().map(|(u, _)| *u).filter(|u| !u.is_empty()).collect();
                Err(format!("unknown unit {unit:?} (accepted: {})", names.join(", ")))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_units() {
        assert_eq!(Dim::Length.parse("0.125 mm").unwrap(), 0.125e-3);
        assert_eq!(Dim::Time.parse("30us").unwrap(), 30e-6);
        assert_eq!(Dim::Voltage.parse("7 kV").unwrap(), 7e3);
        assert_eq!(Dim::Stress.parse("1e2 MPa").unwrap(), 1e8);
        assert_eq!(Dim::Stress.parse("-2.5e-1 GPa").unwrap(), -2.5e8);
        assert!(Dim::Length.parse("3 us").unwrap_err().contains("accepted: m, cm, mm, um"));
        assert!(Dim::Length.parse("abc").is_err());
    }
}
