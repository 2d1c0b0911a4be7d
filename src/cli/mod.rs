//! The binary's command line, in three steps: [`args`] (the raw `clap` flags, with their value
//! parsers in [`values`]), [`args::parse`] into [`typed`] (every command's checked, typed arguments, before
//! any work) and [`commands`] (one function per command, calling the library); [`output`] is the printing layer
//! (a closed pipe ends the run quietly).

pub mod args;
pub mod commands;
pub mod output;
pub mod typed;
pub mod values;
