//! OpenSim models (`.osim`).

pub mod functions;
