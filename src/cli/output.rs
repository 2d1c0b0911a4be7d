//! The printing layer of the binary: every line a command prints on stdout goes through
//! [`text`] (the `out!` / `outln!` macros), which turns a closed pipe (`raffaello legs M | head
//! -3`) into the error [`Closed`] instead of a panic. `main` ends such a run quietly with the
//! status a shell reports for a process ended by SIGPIPE, [`CLOSED_PIPE_STATUS`] = 128 + 13 =
//! 141, after the usual clean-up (a staging folder not yet committed is removed as on any
//! error). [`install_pipe_guard`] covers the prints this layer does not see (a note on a closed
//! stderr, a library progress line): it ends the process the same way from the panic hook.
//!
//! [`NothingProduced`] is the error of a run that wrote none of what it was asked for (a
//! dataset of 0 frames): `main` prints its reason and exits with [`NOTHING_STATUS`] = 1
//! (bad input exits 2).

use std::io::Write;

/// Exit status of a run whose stdout (or stderr) was closed by its reader: 128 + SIGPIPE.
pub const CLOSED_PIPE_STATUS: i32 = 141;
/// Exit status of a run that produced nothing it was asked for.
pub const NOTHING_STATUS: i32 = 1;

/// Stdout was closed by its reader (EPIPE): the run stops writing and ends quietly.
#[derive(Debug, thiserror::Error)]
#[error("stdout closed by its reader")]
pub struct Closed;

/// The run finished but wrote none of what it was asked for; the text says why.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct NothingProduced(pub String);

/// Write `s` to stdout and flush; a closed pipe is [`Closed`], any other failure an error.
pub fn text(s: &str) -> anyhow::Result<()> {
    let mut o = std::io::stdout().lock();
    match o.write_all(s.as_bytes()).and_then(|_| o.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(Closed.into()),
        Err(e) => Err(anyhow::Error::new(e).context("cannot write to stdout")),
    }
}

/// `print!` through [`text`]: `out!("{x}")?`.
macro_rules! out {
    ($($t:tt)*) => { $crate::cli::output::text(&format!($($t)*)) };
}
/// `println!` through [`text`]: `outln!("{x}")?`.
macro_rules! outln {
    () => { $crate::cli::output::text("\n") };
    ($($t:tt)*) => { $crate::cli::output::text(&(format!($($t)*) + "\n")) };
}
pub(crate) use {out, outln};

/// Whether `e` (or a cause) is a closed stdout.
pub fn is_closed(e: &anyhow::Error) -> bool {
    e.chain().any(|c| c.downcast_ref::<Closed>().is_some())
        || e.chain().any(|c| {
            c.downcast_ref::<std::io::Error>()
                .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
        })
}

/// The reason of a run that produced nothing, if `e` is one.
pub fn nothing_produced(e: &anyhow::Error) -> Option<String> {
    e.chain()
        .find_map(|c| c.downcast_ref::<NothingProduced>())
        .map(|n| n.0.clone())
}

/// A panic raised by `print!`/`eprint!` on a closed pipe (outside [`text`]) ends the process
/// quietly with [`CLOSED_PIPE_STATUS`] after removing this process's staging folders and locks
/// ([`raffaello::io::cleanup_all`]); every other panic keeps the default report.
pub fn install_pipe_guard() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let msg = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if msg.contains("Broken pipe") || msg.contains("os error 32") {
            raffaello::io::cleanup_all();
            std::process::exit(CLOSED_PIPE_STATUS);
        }
        default(info);
    }));
}
