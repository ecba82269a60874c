//! Suggestions for misspelt names (parameters, scenario keys), the "did you mean" clause
//! of error messages and numbers as messages print them: the `knuckle-naming` crate,
//! which the generator shares.

pub use knuckle_naming::{closest, did_you_mean, number};
