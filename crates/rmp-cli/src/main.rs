//! `rmp-cli`: RMP reduction from the command line.
fn main() {}
