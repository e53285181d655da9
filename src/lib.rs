//! `ribbon`: twisted-ribbon wrinkling, from one elastic sample to whole campaigns.
//!
//! Data flows one way: `sweep -> queue -> runner -> experiment -> solver ->
//! mechanics -> mesh`. The simulation core (`mesh`, `mechanics`, `solver`,
//! `experiment`) does no I/O.

pub mod experiment;
pub mod mechanics;
pub mod mesh;
pub mod report;
pub mod units;
