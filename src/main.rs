//! The `pamip` command: parses arguments, shows progress, calls the library.

mod cli;

#[global_allocator]
static ALLOC: cli::alloc_peak::Counting = cli::alloc_peak::Counting;

use std::process::ExitCode;

use clap::Parser;

/// The message of the last panic, for the one-line report.
static LAST_PANIC: std::sync::Mutex<String> = std::sync::Mutex::new(String::new());

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    // Ctrl-C, SIGTERM, SIGHUP: remove every temporary file (outputs are renamed into place
    // only whole and together, so none is half-written), then exit 130.
    let _ = ctrlc::set_handler(|| {
        pamip::write::exit_interrupted("error: interrupted; no partial output was left", 130)
    });
    // A panic is a bug. The hook only records it: the library catches some (a method that
    // panics loses its own outputs only), and one that reaches here is reported on one line.
    std::panic::set_hook(Box::new(|info| {
        let what = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        let mut last = LAST_PANIC.lock().unwrap_or_else(|p| p.into_inner());
        *last = format!("internal error{at}: {}", what.replace('\n', " "));
    }));
    let result = std::panic::catch_unwind(|| cli::run(args));
    let Ok(result) = result else {
        let last = LAST_PANIC.lock().unwrap_or_else(|p| p.into_inner());
        eprintln!("error: {last} (this is a bug in pamip; please report it)");
        return ExitCode::from(101);
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line, naming the file and the problem; status 2 for every input error.
            eprintln!("error: {}", e.to_string().replace('\n', " "));
            ExitCode::from(2)
        }
    }
}
