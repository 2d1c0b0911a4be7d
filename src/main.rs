//! `raffaello` command line: parse the flags into typed arguments ([`cli::args::parse`]), run
//! the command ([`cli::commands::run`]), print the result or the error. Exit status: 0 done; 1
//! the run produced nothing it was asked for (the reason on stderr); 2 bad input or a failure
//! (the error on stderr); 141 stdout (or stderr) closed by its reader, e.g. `| head` (quiet, as
//! a process ended by SIGPIPE; [`cli::output`]); 130 interrupted (Ctrl-C, SIGTERM).

use clap::Parser;

mod cli;

/// The error and its causes on one line, each cause once (a cause whose text the message
/// already contains, such as the OS error inside an I/O message, is not repeated).
fn error_text(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for c in e.chain() {
        let s = c.to_string();
        if out.contains(&s) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&s);
    }
    out
}

fn main() {
    let raw = cli::args::Cli::parse_from(cli::values::protect_negative_x(std::env::args_os()));
    raffaello::io::install_signal_cleanup();
    cli::output::install_pipe_guard();
    // Before any thread starts: the GPU loaders' runtime folder (see `quiet_loader`).
    let runtime_dir = raffaello::explore::gpu::quiet_loader();
    let result = cli::args::parse(raw).and_then(cli::commands::run);
    if let Some(d) = runtime_dir {
        let _ = std::fs::remove_dir(d);
    }
    if let Err(e) = result {
        if cli::output::is_closed(&e) {
            std::process::exit(cli::output::CLOSED_PIPE_STATUS);
        }
        if let Some(why) = cli::output::nothing_produced(&e) {
            eprintln!("error: nothing produced: {why}");
            std::process::exit(cli::output::NOTHING_STATUS);
        }
        eprintln!("error: {}", error_text(&e));
        std::process::exit(2);
    }
}
