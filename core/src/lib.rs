//! The math of teleglove: everything between a glove sample and a joint command.
//!
//! Units everywhere: metres (m), radians (rad), seconds (s), unless a name says otherwise
//! (`_deg`, `_us`, ...). Frames are right-handed.
//!
//! This crate does no I/O, no async, no `unsafe`, and knows nothing of FMI, Zenoh or FlatBuffers.
//! Its inputs and outputs are plain data (see [`frame`]), parsed from strings where they come from files.
#![forbid(unsafe_code)]

pub mod bend;
pub mod collision;
pub mod finger;
pub mod frame;
pub mod fusion;
pub mod geometry;
pub mod glove;
pub mod hand;
pub mod ik;
pub mod kinematics;
pub mod limits;
pub mod pipeline;
pub mod robot;
pub mod robot_source;
pub mod urdf;
