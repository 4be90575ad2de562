//! ROS 2 interoperability without a ROS installation.
//!
//! - [`cdr`]: the CDR wire format of ROS 2 messages;
//! - [`msg`]: the message types fruitcount records and replays, each with its `ros2msg`
//!   definition;
//! - [`bag`]: ROS 2 bags as MCAP files (the `mcap` crate): typed writing with zstd chunks and
//!   indexes, and streaming reading that reports how far it got in a damaged file;
//! - [`dds`]: live ROS 2 over DDS-RTPS (RustDDS), with ROS 2's topic and type names and QoS
//!   profiles, the messages encoded by [`cdr`]; or over Zenoh as `rmw_zenoh` speaks it
//!   ([`rmw_zenoh`], chosen with `RMW_IMPLEMENTATION=rmw_zenoh_cpp`);
//! - [`type_hash`]: ROS 2's `RIHS01` type hashes, from the same definitions.

pub mod bag;
pub mod cdr;
pub mod dds;
pub mod msg;
pub mod options;
pub mod rmw_zenoh;
pub mod type_hash;

pub use bag::{BagError, BagReader, BagWriter, ChannelInfo, Topic};
pub use cdr::{CdrError, CdrReader, CdrWriter};
pub use msg::{Cdr, RosMessage};
