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
    if v == 0.0 || !v.is_finite() || (1e-4..1e6).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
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
}
