//! What a bed's state says, from its particles (and gas) alone: the diagnostics a series row
//! holds, the segregation measures, the health checks, and the analysis of a run's records
//! (the seed's phenomena measured).

pub mod analysis;
pub mod diagnostics;
pub mod health;
