//! Measured currents (config `loading.currents = "table"`): a CSV file `t_s,I1_A,I2_A`, linearly
//! interpolated, zero current outside the table (SPEC §8).

use std::path::Path;

/// `I1(t)`, `I2(t)` at strictly increasing, non-negative times.
#[derive(Clone, Debug, PartialEq)]
pub struct CurrentTable {
    pub t: Vec<f64>,
    pub i1: Vec<f64>,
    pub i2: Vec<f64>,
}

impl CurrentTable {
    /// Reads a CSV with the header `t_s,I1_A,I2_A` (columns in any order, extra columns ignored). Errors
    /// name the file and the line.
    pub fn read(path: &Path) -> Result<CurrentTable, String> {
        let name = path.display();
        let text = std::fs::read_to_string(path).map_err(|e| format!("{name}: {e}"))?;
        CurrentTable::parse(&text).map_err(|e| format!("{name}:{e}"))
    }

    /// Parses the CSV text; errors start with the 1-based line number.
    pub fn parse(text: &str) -> Result<CurrentTable, String> {
        let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        let Some((hl, header)) = lines.next() else { return Err("1: empty file (expected the header t_s,I1_A,I2_A)".into()) };
        let cols: Vec<&str> = header.split(',').map(str::trim).collect();
        let col = |name: &str| cols.iter().position(|c| *c == name).ok_or_else(|| format!("{}: no column {name} in the header {header:?}", hl + 1));
        let (ct, c1, c2) = (col("t_s")?, col("I1_A")?, col("I2_A")?);
        let mut tab = CurrentTable { t: vec![], i1: vec![], i2: vec![] };
        for (ln, line) in lines {
            let cells: Vec<&str> = line.split(',').map(str::trim).collect();
            let get = |c: usize, what: &str| -> Result<f64, String> {
                let s = cells.get(c).ok_or_else(|| format!("{}: missing column {what}", ln + 1))?;
                let x: f64 = s.parse().map_err(|_| format!("{}: {what} = {s:?}: not a number", ln + 1))?;
                if !x.is_finite() {
                    return Err(format!("{}: {what} = {s}: not finite", ln + 1));
                }
                Ok(x)
            };
            let (t, a, b) = (get(ct, "t_s")?, get(c1, "I1_A")?, get(c2, "I2_A")?);
            if t < 0.0 {
                return Err(format!("{}: t_s = {t}: negative time", ln + 1));
            }
            if let Some(&last) = tab.t.last() {
                if t <= last {
                    return Err(format!("{}: t_s = {t}: not after the previous time {last} (the table must be sorted)", ln + 1));
                }
            }
            tab.t.push(t);
            tab.i1.push(a);
            tab.i2.push(b);
        }
        if tab.t.len() < 2 {
            return Err(format!("{}: fewer than two rows of currents", text.lines().count().max(1)));
        }
        Ok(tab)
    }

    /// `(I1, I2)` at `t`, linearly interpolated; zero before the first and after the last row.
    pub fn at(&self, t: f64) -> (f64, f64) {
        let n = self.t.len();
        if n == 0 || t < self.t[0] || t > self.t[n - 1] {
            return (0.0, 0.0);
        }
        let k = self.t.partition_point(|&x| x <= t).clamp(1, n - 1);
        let (t0, t1) = (self.t[k - 1], self.t[k]);
        let w = (t - t0) / (t1 - t0);
        (self.i1[k - 1] + w * (self.i1[k] - self.i1[k - 1]), self.i2[k - 1] + w * (self.i2[k] - self.i2[k - 1]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_and_names_bad_lines() {
        let t = CurrentTable::parse("t_s,I1_A,I2_A\n0,0,0\n1e-6,10,-5\n3e-6,30,-15\n").unwrap();
        assert_eq!(t.at(0.5e-6), (5.0, -2.5));
        assert_eq!(t.at(2e-6), (20.0, -10.0));
        assert_eq!(t.at(4e-6), (0.0, 0.0));
        let err = |s: &str| CurrentTable::parse(s).unwrap_err();
        assert!(err("t_s,I1_A,I2_A\n0,0,0\n2e-6,1,1\n1e-6,1,1\n").starts_with("4: t_s = 0.000001: not after"));
        assert!(err("t_s,I1_A,I2_A\n0,0,0\n1e-6,NaN,1\n").starts_with("3: I1_A = NaN: not finite"));
        assert!(err("t_s,I1_A,I2_A\n0,0,0\n1e-6,x,1\n").starts_with("3: I1_A = \"x\": not a number"));
        assert!(err("t_s,I1_A\n0,0\n1,1\n").starts_with("1: no column I2_A"));
        assert!(err("t_s,I1_A,I2_A\n-1e-6,0,0\n1e-6,1,1\n").starts_with("2: t_s = -0.000001: negative time"));
        assert!(err("t_s,I1_A,I2_A\n0,0,0\n1e-6,1\n").starts_with("3: missing column I2_A"));
    }
}
