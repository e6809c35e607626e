//! The C99 reference rig (plant-sim/rig-c), compiled with the system C compiler and run on
//! loopback: against a protocol client written with `ckcm-rig-protocol` (`protocol`), and
//! against ckcmd as a rig-clocked remote rig (`daemon`).

mod client;
mod daemon;
mod protocol;
mod rig;
