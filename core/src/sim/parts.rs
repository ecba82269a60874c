//! The shape every subsystem of the crane shares: a [`Part`] has parameters (by name,
//! with units and admissible ranges, in a [`ParameterDef`] table declared in the part's
//! own file), a slice of the crane's state whose values it names ([`StateDef`]), the
//! rates of that slice, and the efforts and flows at its ports ([`Part::Inputs`] in,
//! [`Part::Outputs`] out), as a bond-graph element has. The crane
//! ([`crate::sim::crane`]) composes the parts through the generalized coordinates; its
//! state layout ([`crate::sim::layout`]) is computed from the parts' state sizes.

/// One parameter of a part: a row of the drive and controller table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParameterDef {
    /// Name, as the thesis writes it (appendix E.1, tables 4.1, 4.2, 6.2, 6.3).
    pub name: &'static str,
    /// SI unit.
    pub unit: &'static str,
    /// What it is and where the thesis gives it.
    pub description: &'static str,
    /// The thesis's value: the one place the default lives.
    pub default: f64,
    /// Admissible values `[min, max]`, inclusive; a min of `f64::MIN_POSITIVE` means
    /// strictly positive.
    pub range: [f64; 2],
}

/// One value of a part's slice of the state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateDef {
    /// Name within the part.
    pub name: &'static str,
    /// SI unit.
    pub unit: &'static str,
    /// What it is.
    pub description: &'static str,
}

/// A subsystem of the crane.
pub trait Part {
    /// The meaning of each value of the part's slice of the state, in order; its length
    /// is the slice's size.
    const STATES: &'static [StateDef];
    /// The parameters this kind of part reads from the drive table (may be empty: the
    /// spec's parameters are the kinematics spec's).
    const PARAMETERS: &'static [ParameterDef];
    /// Efforts and flows arriving at its ports.
    type Inputs;
    /// Efforts and flows it gives at its ports.
    type Outputs;
    /// The part at its `inputs` and its `state` (of [`Part::STATES`]'s length): writes the
    /// rates of its state into `rates` (the same length) and returns its port outputs.
    fn evaluate(&self, inputs: &Self::Inputs, state: &[f64], rates: &mut [f64]) -> Self::Outputs;
}

/// `(0, 1]`: an efficiency.
pub const EFFICIENCY: [f64; 2] = [f64::MIN_POSITIVE, 1.0];

/// Declares a part's parameter table and a module of index constants into it:
///
/// ```ignore
/// parameter_table! {
///     /// The RE50's parameters (appendix E.1).
///     pub const PARAMETERS; pub mod param;
///     RE50TI, "H", [1e-6, 0.1], 0.000177, "RE50 terminal inductance (E.1)";
/// }
/// ```
macro_rules! parameter_table {
    ($(#[$doc:meta])* $vis:vis const $table:ident; $ivis:vis mod $index:ident;
     $($name:ident, $unit:literal, $range:expr, $default:expr, $description:literal;)*) => {
        $(#[$doc])*
        $vis const $table: &[$crate::sim::parts::ParameterDef] = &[
            $($crate::sim::parts::ParameterDef {
                name: stringify!($name), unit: $unit, description: $description, default: $default, range: $range,
            },)*
        ];
        /// Index of each parameter in the part's table.
        #[allow(non_upper_case_globals)]
        $ivis mod $index {
            $crate::sim::parts::parameter_table!(@index 0usize; $($name)*);
        }
    };
    (@index $i:expr; $first:ident $($rest:ident)*) => {
        #[doc = concat!("`", stringify!($first), "`.")]
        pub const $first: usize = $i;
        $crate::sim::parts::parameter_table!(@index $i + 1usize; $($rest)*);
    };
    (@index $i:expr;) => {};
}
pub(crate) use parameter_table;

/// The defaults of a table, as an array (for the parts' thesis constants).
pub const fn defaults<const N: usize>(table: &[ParameterDef]) -> [f64; N] {
    let mut out = [0.0; N];
    let mut i = 0;
    while i < N {
        out[i] = table[i].default;
        i += 1;
    }
    out
}
