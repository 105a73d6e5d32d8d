//! teleglove as an FMI 2.0 co-simulation FMU (`teleglove.fmu`, model identifier `teleglove`).
//!
//! The FMU wraps the core pipeline: glove and tracker samples in, joint commands out. Its parts:
//! - [`variables`]: the variable table, the one source of truth for every FMI variable;
//! - [`description`]: `modelDescription.xml` rendered from the table with `fmi-schema`, and the GUID;
//! - [`docs`]: `documentation/index.html`, rendered from the table;
//! - [`instance`]: the safe instance (state machine, getters and setters, `fmi2DoStep`, FMU state);
//! - [`state`]: the serialised FMU state format;
//! - [`package`]: the `.fmu` archive;
//! - `ffi` (private): the 34 exported `fmi2*` functions, the only hand-written `unsafe` code of the workspace.
//!
//! The library is built both as a `cdylib` (the FMU binary `teleglove.so`) and as an `rlib`, so that tests,
//! benchmarks and `cargo xtask fmu` can use the table and the safe instance directly.
//!
//! ```
//! let xml = teleglove_fmu::description::model_description_xml();
//! assert!(xml.contains("modelIdentifier=\"teleglove\""));
//! ```

pub mod description;
pub mod docs;
mod ffi;
pub mod instance;
pub mod model;
pub mod package;
pub mod state;
mod uri;
pub mod variables;

pub use ffi::{CApiInstance, CallbackFunctions, Component, FmuState};
