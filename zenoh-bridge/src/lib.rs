//! teleglove's Zenoh nodes. Work in progress: see issue "The Zenoh node".

pub mod ros2;
