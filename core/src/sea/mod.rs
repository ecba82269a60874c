//! The crane at sea: the vessel file and its hydrodynamic database, the waves, the
//! floating platform's forces and the base motion a prescribed run follows. The crane's
//! coupling to its moving base is the simulator's (`crate::sim::crane`, `base.rs`).

pub mod database;
pub mod motion;
pub mod platform;
pub mod radiation;
pub mod rao;
pub mod vessel;
pub mod waves;
