//! The copy-control pipeline: glove frames and tracker poses in, a safe joint trajectory out.

pub mod invariants;
pub mod trajectory;

#[cfg(test)]
mod tests;
