//! What a bed's state says, from its particles (and gas) alone: the diagnostics a series row
//! holds, the segregation measures, and the health checks.

pub mod diagnostics;
pub mod health;
