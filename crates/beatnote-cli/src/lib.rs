//! The `beatnote` command line: argument parsing lives in `main.rs`, the work in
//! [`pipeline`] so that tests drive exactly what users run.

pub mod pipeline;
pub mod spectrum;
