//! Progress reporting on stderr: an indicatif bar on a terminal, plain periodic lines when
//! stderr is redirected (a log file, CI), so that a long run is never silent.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle, TermLike};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Seconds between two plain progress lines when stderr is not a terminal.
pub const PLAIN_INTERVAL: Duration = Duration::from_secs(5);

/// A progress bar over `len` items named `unit` (e.g. "cells") with a message; drawn as a bar on
/// a terminal, as one plain line every [`PLAIN_INTERVAL`] otherwise.
pub fn bar(len: u64, msg: String, unit: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    if std::io::stderr().is_terminal() {
        pb.set_style(
            ProgressStyle::with_template(&format!("{{msg}} [{{bar:40}}] {{pos}}/{{len}} {unit} ({{eta}})"))
                .expect("template")
                .progress_chars("=> "),
        );
    } else {
        pb.set_style(
            ProgressStyle::with_template(&format!(
                "{{msg}}: {{pos}}/{{len}} {unit} ({{percent}} %, {{elapsed}} elapsed, about {{eta}} left)"
            ))
            .expect("template"),
        );
        pb.set_draw_target(ProgressDrawTarget::term_like_with_hz(
            Box::new(PlainLines { last: Mutex::new(None) }),
            1,
        ));
    }
    pb.set_message(msg);
    pb
}

/// A "terminal" that prints each drawn state as a new stderr line, at most every
/// [`PLAIN_INTERVAL`] (the first state at once).
#[derive(Debug)]
struct PlainLines {
    last: Mutex<Option<Instant>>,
}

impl PlainLines {
    fn emit(&self, s: &str) {
        let s = s.trim();
        if s.is_empty() {
            return;
        }
        let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
        let now = Instant::now();
        if last.is_none_or(|t| now.duration_since(t) >= PLAIN_INTERVAL) {
            eprintln!("{s}");
            *last = Some(now);
        }
    }
}

impl TermLike for PlainLines {
    fn width(&self) -> u16 {
        160
    }
    fn move_cursor_up(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_down(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_right(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn move_cursor_left(&self, _: usize) -> std::io::Result<()> {
        Ok(())
    }
    fn write_line(&self, s: &str) -> std::io::Result<()> {
        self.emit(s);
        Ok(())
    }
    fn write_str(&self, s: &str) -> std::io::Result<()> {
        self.emit(s);
        Ok(())
    }
    fn clear_line(&self) -> std::io::Result<()> {
        Ok(())
    }
    fn flush(&self) -> std::io::Result<()> {
        Ok(())
    }
}
