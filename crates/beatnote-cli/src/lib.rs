//! The `beatnote` command line: argument parsing lives in `main.rs`, what each
//! subcommand does and prints in [`commands`], the work in [`pipeline`] and the modules
//! beside it, so that tests drive exactly what users run.

pub mod bench;
pub mod bench_plot;
pub mod bench_row;
pub mod budget;
pub mod commands;
pub mod compare;
pub mod experiments;
pub mod faults;
pub mod images;
pub mod init;
pub mod motion;
pub mod pipeline;
pub mod plot;
pub mod shard;
pub mod spectrum;
pub mod transient;
pub mod warmup;
