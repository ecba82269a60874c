//! The actuator limit switches of appendix E.6: a link at or beyond the end of its
//! stroke raises a stop signal, which the speed controllers use to let only motion
//! back into the stroke pass ([`crate::control::speed::corrected_set_point`]).

/// The stop signals of one link.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StopSignals {
    /// Length ≤ the stroke minimum (E.6's `stopA11`, `stopA21`).
    pub at_lower_stop: bool,
    /// Length ≥ the stroke maximum (E.6's `stopA12`, `stopA22`).
    pub at_upper_stop: bool,
}

/// Stop signals of a link of `length` \[m\] with stroke `[min, max]` \[m\], as E.6
/// compares them (inclusive at both ends).
pub fn stop_signals(length: f64, stroke: [f64; 2]) -> StopSignals {
    StopSignals { at_lower_stop: length <= stroke[0], at_upper_stop: length >= stroke[1] }
}
