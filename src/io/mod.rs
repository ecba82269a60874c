//! What a run writes: the one table of [`outputs`] (name, unit, description, how each is
//! computed from a sample) that drives the [`csv`] file, the [`svg`] figure and the
//! [`summary`] line; files are written through [`atomic`] renames.

pub mod atomic;
pub mod csv;
pub mod outputs;
pub mod summary;
pub mod svg;
