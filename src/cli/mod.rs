//! The binary's command line, in three steps: [`args`] (the raw `clap` flags and their value
//! parsers), [`args::parse`] into [`typed`] (every command's checked, typed arguments, before
//! any work) and [`commands`] (one function per command, calling the library).

pub mod args;
pub mod commands;
pub mod typed;
