//! Robot logs in: the files a reduction reads ([`log`], over [`mcap`] and
//! its bounds-checked records [`mcap_records`]), the ROS 2 messages in them
//! ([`ros_msgs`]), joint states merged into the model's joint vector
//! ([`joints`]) and the base pose ([`tf`]); and the reduction's own outputs
//! read back ([`reduced`]); OpenSim motion tables ([`motion`]) and force
//! plates ([`grf`]).

pub mod grf;
pub mod joints;
pub mod log;
pub mod mcap;
pub mod mcap_records;
pub mod motion;
pub mod reduced;
pub mod ros_msgs;
pub mod tf;
