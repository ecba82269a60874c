//! Names and numbers in knuckle's messages, one implementation for the generator
//! (`knuckle-codegen`, whose spec errors suggest frames, points and parameters) and the
//! runtime (`knuckle`, whose errors suggest parameters, keys and names): the closest
//! known names by edit distance (Levenshtein, from the strsim crate), the "did you mean"
//! clause, numbers printed compactly, and the line of a byte offset in a file's text.

/// The line starts of a text, to find the 1-based line of a byte offset (a spec's,
/// a scenario's or a study's errors name it).
#[derive(Debug, Clone)]
pub struct Lines {
    starts: Vec<usize>,
}

impl Lines {
    /// Indexes the line starts of `text`.
    pub fn new(text: &str) -> Self {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        Lines { starts }
    }

    /// The 1-based line holding byte `offset` (the last line past the end).
    pub fn line(&self, offset: usize) -> usize {
        match self.starts.binary_search(&offset) {
            Ok(i) => i + 1,
            Err(i) => i,
        }
    }
}

/// The 1-based line of byte `offset` in `text`.
pub fn line_of(text: &str, offset: usize) -> usize {
    Lines::new(text).line(offset)
}

/// A number as messages print it: plainly from 1e-4 to 1e6 (and 0), else in exponent
/// form (`1e160`, not 161 digits).
pub fn number(v: f64) -> String {
    Decimal::with_plain_below(v, 1e6).to_string()
}

/// A number as knuckle writes it into its CSVs (and, with a lower bound for the plain
/// form, its messages): the shortest text that reads back to the same value
/// (Rust's round-trip formatting), plain from 1e-4 up to 1e15 (`0.5270894341022875`,
/// `-45`, `1833.2`), in exponent form outside (`9.87e-41`, `1e20`); `-0` prints as `0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decimal {
    value: f64,
    plain_below: f64,
}

impl Decimal {
    /// `v` as a CSV field.
    pub fn new(v: f64) -> Decimal {
        Decimal::with_plain_below(v, 1e15)
    }

    /// `v` as a CSV field, written as `0` where it is below [`Decimal::NOISE`] of
    /// `scale` in magnitude: rounding noise such as a θ1 of 6.6e-63 rad on an arm that
    /// never slews.
    pub fn denoised(v: f64, scale: f64) -> Decimal {
        Decimal::new(if v.abs() < Decimal::NOISE * scale { 0.0 } else { v })
    }

    /// The share of a column's scale below which [`Decimal::denoised`] writes 0.
    pub const NOISE: f64 = 1e-12;

    /// `v`, plain from 1e-4 up to `plain_below`.
    pub fn with_plain_below(v: f64, plain_below: f64) -> Decimal {
        // −0 compares equal to 0 and prints as 0.
        Decimal { value: if v == 0.0 { 0.0 } else { v }, plain_below }
    }
}

impl std::fmt::Display for Decimal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (v, a) = (self.value, self.value.abs());
        if a == 0.0 || !a.is_finite() || (1e-4..self.plain_below).contains(&a) {
            write!(f, "{v}")
        } else {
            write!(f, "{v:e}")
        }
    }
}

/// `items` as a sentence lists them: `a`, `a and b`, `a, b and c` (empty for none).
pub fn and_list(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} and {last}", init.join(", ")),
    }
}

/// `; did you mean `a`, `b`?` for non-empty suggestions, else nothing.
pub fn did_you_mean(s: &[String]) -> String {
    if s.is_empty() {
        String::new()
    } else {
        format!("; did you mean {}?", s.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", "))
    }
}

/// Up to three known names closest to `name`, best first (ties by name): those within
/// an edit distance of half its length (at least 2), letter case ignored.
pub fn closest<'a>(name: &str, known: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    let lower = name.to_lowercase();
    let mut scored: Vec<(usize, &str)> =
        known.into_iter().map(|k| (strsim::levenshtein(&lower, &k.to_lowercase()), k)).collect();
    scored.sort();
    scored.dedup();
    let limit = (name.chars().count() / 2).max(2);
    scored.into_iter().filter(|(d, _)| *d <= limit).take(3).map(|(_, k)| k.to_string()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_read_as_sentences() {
        let l = |v: &[&str]| and_list(&v.iter().map(|s| s.to_string()).collect::<Vec<_>>());
        assert_eq!(
            (l(&[]), l(&["a"]), l(&["a", "b"]), l(&["a", "b", "c"])),
            ("".into(), "a".into(), "a and b".into(), "a, b and c".into())
        );
    }

    #[test]
    fn noise_below_a_millionth_of_a_millionth_of_the_scale_is_zero() {
        assert_eq!(Decimal::denoised(6.6e-63, 1.0).to_string(), "0");
        assert_eq!(Decimal::denoised(-9.9e-13, 1.0).to_string(), "0");
        assert_eq!(Decimal::denoised(1.1e-12, 1.0).to_string(), "1.1e-12");
        assert_eq!(Decimal::denoised(1e-9, 1e4).to_string(), "0", "a column of kilonewtons");
        assert_eq!(Decimal::denoised(f64::NAN, 1.0).to_string(), "NaN");
        assert_eq!(Decimal::denoised(0.5270894341022875, 1.0).to_string(), "0.5270894341022875");
    }

    #[test]
    fn closest_names_best_first_within_the_limit() {
        let known = ["LAGR", "LAGI", "UAGR", "L1", "RE50RI"];
        // LAGRR: LAGR at 1, LAGI and UAGR at 2 (ties by name), L1 at 4 > max(5/2, 2).
        assert_eq!(closest("LAGRR", known), ["LAGR", "LAGI", "UAGR"]);
        assert_eq!(closest("lagr", known)[0], "LAGR", "case-insensitive");
        assert!(closest("completely_different", known).is_empty());
        // Distances counted in characters, not bytes: one substitution.
        assert_eq!(closest("θ2", ["t2", "x99"]), ["t2"]);
        assert_eq!(
            (number(1e160), number(-16.0), number(0.0023), number(1e-9), number(0.0)),
            ("1e160".into(), "-16".into(), "0.0023".into(), "1e-9".into(), "0".into())
        );
        assert_eq!(did_you_mean(&[]), "");
        // Lines against a count of the newlines before the offset.
        let text = "a = 1\n\nb = [\n  2]\n";
        for offset in 0..text.len() + 3 {
            let counted = text.as_bytes()[..offset.min(text.len())].iter().filter(|&&b| b == b'\n').count() + 1;
            assert_eq!(line_of(text, offset), counted, "offset {offset}");
        }
        assert_eq!(did_you_mean(&["L1".into(), "L2".into()]), "; did you mean `L1`, `L2`?");
    }

    /// CSV numbers read back to the same bits (the parser as the oracle), in the plain
    /// form between 1e-4 and 1e15 and the exponent form outside, never `-0`.
    #[test]
    fn decimals_are_shortest_round_trips() {
        let d = |v: f64| Decimal::new(v).to_string();
        assert_eq!(d(0.5270894341022875), "0.5270894341022875");
        assert_eq!((d(-0.0), d(0.0), d(1472.0), d(-45.0)), ("0".into(), "0".into(), "1472".into(), "-45".into()));
        assert_eq!(
            (d(6.6e-63), d(1e20), d(1e-4), d(0.99e-4)),
            ("6.6e-63".into(), "1e20".into(), "0.0001".into(), "9.9e-5".into())
        );
        assert_eq!((d(f64::NAN), d(f64::INFINITY)), ("NaN".into(), "inf".into()));
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..20_000 {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let v = f64::from_bits(state);
            if v.is_finite() {
                let text = d(v);
                assert_eq!(text.parse::<f64>().unwrap().to_bits(), if v == 0.0 { 0 } else { v.to_bits() }, "{text}");
                assert!(text.contains('e') != (v == 0.0 || (1e-4..1e15).contains(&v.abs())), "{text}");
            }
        }
    }
}
