//! Benchmarks live in `benches/benches/rmp.rs`.
