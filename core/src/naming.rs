//! Suggestions for misspelt names (parameters, scenario keys), the "did you mean" clause
//! of error messages, numbers as messages print them and the line of a byte offset: the `knuckle-naming` crate,
//! which the generator shares.

pub use knuckle_naming::{and_list, closest, did_you_mean, line_of, number};
