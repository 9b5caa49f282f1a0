//! `rmp-cli`: RMP reduction from the command line.
mod mcap_in;
mod ros_msgs;
fn main() {}
