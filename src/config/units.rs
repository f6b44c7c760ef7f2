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
    /// Accepted units and their factor to SI, as a power of ten (so that "30 us" is exactly 30e-6).
    fn units(self) -> &'static [(&'static str, i32)] {
        match self {
            Dim::Dimensionless => &[("", 0), ("%", -2)],
            Dim::Length => &[("m", 0), ("cm", -2), ("mm", -3), ("um", -6)],
            Dim::Time => &[("s", 0), ("ms", -3), ("us", -6), ("ns", -9)],
            Dim::Velocity => &[("m/s", 0), ("km/s", 3), ("mm/us", 3), ("cm/us", 4)],
            Dim::Stress => &[("Pa", 0), ("kPa", 3), ("MPa", 6), ("GPa", 9), ("Mbar", 11)],
            Dim::Density => &[("kg/m3", 0), ("g/cm3", 3)],
            Dim::Rate => &[("1/s", 0), ("1/ms", 3), ("1/us", 6)],
            Dim::Temperature => &[("K", 0)],
            Dim::SpecificHeat => &[("J/(kg K)", 0), ("J/kg/K", 0)],
            Dim::Voltage => &[("V", 0), ("kV", 3)],
            Dim::Current => &[("A", 0), ("kA", 3)],
            Dim::Capacitance => &[("F", 0), ("mF", -3), ("uF", -6), ("nF", -9)],
            Dim::Inductance => &[("H", 0), ("mH", -3), ("uH", -6), ("nH", -9)],
            Dim::Resistance => &[("Ohm", 0), ("mOhm", -3)],
            Dim::Resistivity => &[("Ohm m", 0)],
            Dim::PerKelvin => &[("1/K", 0)],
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
        let bad = || format!("not a number with a unit: {text:?}");
        num.parse::<f64>().map_err(|_| bad())?;
        let units = self.units();
        match units.iter().find(|(u, _)| *u == unit) {
            Some((_, exp)) => {
                // Shift the decimal exponent in the text, then round once.
                let (mant, e) = match num.find(['e', 'E']) {
                    Some(k) => (&num[..k], num[k + 1..].parse::<i32>().map_err(|_| bad())?),
                    None => (num, 0),
                };
                let e = e.checked_add(*exp).ok_or_else(bad)?;
                format!("{mant}e{e}").parse::<f64>().map_err(|_| bad())
            }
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
        // An exponent that overflows with the unit's is refused, not wrapped around to a tiny number.
        assert!(Dim::Stress.parse("1e2147483647 GPa").is_err());
    }
}
