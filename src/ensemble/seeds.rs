//! `--seeds` lists: `1-32`, `1,4,9`, `1-4,9` (ranges inclusive, in the order written, no seed twice).

/// The seeds of a `--seeds` list, or an error naming the bad part.
pub fn parse(spec: &str) -> Result<Vec<u64>, String> {
    let err = |why: String| format!("--seeds {spec:?}: {why}");
    if spec.trim().is_empty() {
        return Err(err("empty (expected e.g. 1-32, 1,4,9 or 1-4,9)".into()));
    }
    let number = |s: &str| s.trim().parse::<u64>().map_err(|_| err(format!("{:?} is not a seed (a non-negative integer)", s.trim())));
    let mut seeds = Vec::new();
    for part in spec.split(',') {
        if part.trim().is_empty() {
            return Err(err("an empty item between commas".into()));
        }
        match part.split_once('-') {
            Some((a, b)) => {
                let (lo, hi) = (number(a)?, number(b)?);
                if lo > hi {
                    return Err(err(format!("the range {} is reversed (write {hi}-{lo})", part.trim())));
                }
                seeds.extend(lo..=hi);
            }
            None => seeds.push(number(part)?),
        }
    }
    let mut sorted = seeds.clone();
    sorted.sort_unstable();
    if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
        return Err(err(format!("seed {} is listed twice", w[0])));
    }
    Ok(seeds)
}

/// The seeds as a `--seeds` list again, ranges collapsed (`1-4,9`).
pub fn format(seeds: &[u64]) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < seeds.len() {
        let mut j = i;
        while j + 1 < seeds.len() && seeds[j + 1] == seeds[j] + 1 {
            j += 1;
        }
        parts.push(if j > i { format!("{}-{}", seeds[i], seeds[j]) } else { seeds[i].to_string() });
        i = j + 1;
    }
    parts.join(",")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_and_ranges() {
        assert_eq!(parse("1-4").unwrap(), vec![1, 2, 3, 4]);
        assert_eq!(parse("1,4,9").unwrap(), vec![1, 4, 9]);
        assert_eq!(parse("1-4, 9").unwrap(), vec![1, 2, 3, 4, 9]);
        assert_eq!(parse("7").unwrap(), vec![7]);
        assert_eq!(format(&[1, 2, 3, 4, 9, 11, 12]), "1-4,9,11-12");
    }

    #[test]
    fn bad_lists_are_named() {
        assert!(parse("5-1").unwrap_err().contains("the range 5-1 is reversed"));
        assert!(parse("").unwrap_err().contains("empty"));
        assert!(parse("a-b").unwrap_err().contains("\"a\" is not a seed"));
        assert!(parse("1,,2").unwrap_err().contains("empty item"));
        assert!(parse("1-3,2").unwrap_err().contains("seed 2 is listed twice"));
        assert!(parse("-3").unwrap_err().contains("\"\" is not a seed"));
    }
}
