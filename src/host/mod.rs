//! What the core asks of an operating system, as this host gives it: threads, a team of them
//! and the clock for the CPU engine ([`cpu`], [`team`], [`threads`]), the GPU opened by
//! blocking and the environment's adapter and knobs ([`gpu`]), the engine a run gets
//! ([`engine`]), the host's memory ([`memory`]) and scenario files ([`scenario`]), and what
//! it keeps for one process only, which a forked child does not share ([`process`]).

pub mod cpu;
pub mod engine;
pub mod gpu;
pub mod memory;
pub mod process;
pub mod scenario;
pub mod team;
pub mod threads;
