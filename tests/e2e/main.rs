//! The one integration test binary: every end-to-end test is a module here.

mod bimanual;
mod broad;
mod fmu;
mod glove;
mod ik;
mod nodes;
mod pipeline;
mod ros2;
mod security;
mod urdf;
mod workflow;
mod zenoh;
