//! `raffaello` command line: parse the flags into typed arguments ([`cli::args::parse`]), run
//! the command ([`cli::commands::run`]), print the result or the error (exit status 2).

use clap::Parser;
use std::path::PathBuf;

mod cli;

/// Mesa's loaders (probed by wgpu when a command looks for a GPU) print `XDG_RUNTIME_DIR is
/// invalid or not set` on headless machines. Point the variable at a private, empty folder when
/// it is unset or not a folder; returns that folder so that `main` removes it at the end.
fn quiet_gpu_loader() -> Option<PathBuf> {
    let valid = std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| std::path::Path::new(&d).is_dir());
    if valid {
        return None;
    }
    let dir = std::env::temp_dir().join(format!("raffaello-runtime-{}", std::process::id()));
    let mut b = std::fs::DirBuilder::new();
    #[cfg(unix)]
    std::os::unix::fs::DirBuilderExt::mode(&mut b, 0o700);
    b.create(&dir).ok()?;
    // Single-threaded here: nothing else reads the environment yet.
    std::env::set_var("XDG_RUNTIME_DIR", &dir);
    Some(dir)
}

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
    let raw = cli::args::Cli::parse();
    raffaello::io::install_signal_cleanup();
    let runtime_dir = quiet_gpu_loader();
    let result = cli::args::parse(raw).and_then(cli::commands::run);
    if let Some(d) = runtime_dir {
        let _ = std::fs::remove_dir(d);
    }
    if let Err(e) = result {
        eprintln!("error: {}", error_text(&e));
        std::process::exit(2);
    }
}
