//! Compiler phase 4a: the choice of the form each entry of B (with its derivatives
//! ∂B/∂qₖ) is emitted from. The derivation ([`crate::derive`]) gives four forms; the
//! emitter counts the operations of each through Symbolica's evaluator and these pure
//! functions pick: per entry the cheapest, then a whole-block form where it beats the
//! entries chosen one by one (the evaluator shares subexpressions across entries, which
//! matters when the parameters are symbolic); for gravity, the link form where cheaper.

/// The form in which one entry of B, with its derivatives ∂B/∂qₖ, was handed to the
/// optimising evaluator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MassForm {
    /// Expanded trigonometric normal form (sin² reduced through cos²).
    Normal,
    /// The sums of products J_vᵀ m J_v + Ωᵀ I Ω as built, unexpanded.
    Structured,
    /// The normal form with each link's unit vector (cos ψ, sin ψ), length and angle
    /// rates and their derivatives as variables ([`crate::derive::LinkQuantity`]).
    Link,
    /// The link form's sums of products, unexpanded.
    LinkStructured,
}

impl MassForm {
    /// Every form, in the order the operation counts are given in.
    pub const ALL: [MassForm; 4] = [MassForm::Normal, MassForm::Structured, MassForm::Link, MassForm::LinkStructured];

    /// As the generated file's header names it.
    pub fn name(self) -> &'static str {
        match self {
            MassForm::Normal => "normal form",
            MassForm::Structured => "structured form",
            MassForm::Link => "link form",
            MassForm::LinkStructured => "structured link form",
        }
    }

    /// Whether it uses the link quantities.
    pub fn is_link(self) -> bool {
        matches!(self, MassForm::Link | MassForm::LinkStructured)
    }
}

/// The form chosen for each entry (i, j) of B's upper triangle that is not exactly zero.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MassForms(pub Vec<((usize, usize), MassForm)>);

impl MassForms {
    /// The form of every entry, or of each entry where they differ.
    pub fn describe(&self) -> String {
        match self.0.first() {
            None => "normal form".into(),
            Some((_, first)) if self.0.iter().all(|(_, f)| f == first) => first.name().into(),
            Some(_) => {
                self.0.iter().map(|((i, j), f)| format!("B[{i}][{j}] {}", f.name())).collect::<Vec<_>>().join(", ")
            }
        }
    }
}

/// The cheapest of an entry's forms, given the operations of each in [`MassForm::ALL`]
/// order: the first of the least.
pub fn cheapest_form(operations: &[usize; 4]) -> MassForm {
    let mut best = 0;
    for f in 1..4 {
        if operations[f] < operations[best] {
            best = f;
        }
    }
    MassForm::ALL[best]
}

/// The whole-block form that beats the entries chosen one by one (`per_entry`
/// operations for all of B and ∂B/∂q), given each form's operations for the whole block:
/// the first of the least among those strictly below `per_entry`, or `None`.
pub fn whole_block_form(per_entry: usize, whole: &[usize; 4]) -> Option<MassForm> {
    let mut best = per_entry;
    let mut form = None;
    for (f, &ops) in MassForm::ALL.iter().zip(whole) {
        if ops < best {
            best = ops;
            form = Some(*f);
        }
    }
    form
}

/// The form of τ_g and V: the link form only where it takes strictly fewer operations.
pub fn gravity_form(normal: usize, link: usize) -> MassForm {
    if link < normal {
        MassForm::Link
    } else {
        MassForm::Normal
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cheapest_form_is_the_first_of_the_least() {
        assert_eq!(cheapest_form(&[40, 30, 20, 50]), MassForm::Link);
        assert_eq!(cheapest_form(&[10, 30, 20, 50]), MassForm::Normal);
        assert_eq!(cheapest_form(&[30, 20, 20, 20]), MassForm::Structured, "ties go to the earlier form");
        assert_eq!(cheapest_form(&[7, 7, 7, 7]), MassForm::Normal);
        assert_eq!(cheapest_form(&[9, 9, 9, 1]), MassForm::LinkStructured);
    }

    #[test]
    fn a_whole_block_form_must_beat_the_entries_chosen_one_by_one() {
        assert_eq!(whole_block_form(100, &[120, 110, 105, 101]), None);
        assert_eq!(whole_block_form(100, &[120, 100, 105, 101]), None, "equal is not better");
        assert_eq!(whole_block_form(100, &[120, 90, 80, 99]), Some(MassForm::Link));
        assert_eq!(whole_block_form(100, &[80, 90, 80, 99]), Some(MassForm::Normal), "ties go to the earlier");
    }

    #[test]
    fn gravity_takes_the_link_form_only_when_strictly_cheaper() {
        assert_eq!(gravity_form(50, 49), MassForm::Link);
        assert_eq!(gravity_form(50, 50), MassForm::Normal);
        assert_eq!(gravity_form(50, 60), MassForm::Normal);
        let forms = MassForms(vec![((0, 0), MassForm::Link), ((1, 1), MassForm::Normal)]);
        assert_eq!(forms.describe(), "B[0][0] link form, B[1][1] normal form");
        assert_eq!(MassForms(vec![((0, 0), MassForm::Link)]).describe(), "link form");
        assert_eq!(MassForms(vec![]).describe(), "normal form");
    }
}
