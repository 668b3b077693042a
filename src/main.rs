//! The `pamip` command: parses arguments, shows progress, calls the library.

mod cli;

/// mimalloc rather than the system allocator: the parallel stages allocate and free large
/// buffers on worker threads, and glibc's malloc answers that with mmap/munmap pairs whose TLB
/// shootdowns stall every core (measured: the surface measurement of the Spot asset at 1024^2
/// ran no faster on 2 threads than on 1). Counted, so that `pamip bench` reports the peak heap.
#[global_allocator]
static ALLOC: pamip::alloc::Counting<mimalloc::MiMalloc> =
    pamip::alloc::Counting(mimalloc::MiMalloc);

use std::process::ExitCode;

use clap::Parser;

/// The message of the last panic, for the one-line report.
static LAST_PANIC: std::sync::Mutex<String> = std::sync::Mutex::new(String::new());

fn main() -> ExitCode {
    let args = match cli::Cli::try_parse() {
        Ok(a) => a,
        Err(e) => return usage_error(e),
    };
    // Ctrl-C, SIGTERM, SIGHUP: remove every temporary file (outputs are renamed into place
    // only whole and together, so none is half-written), then exit 130.
    let _ = ctrlc::set_handler(|| {
        pamip::write::exit_interrupted("error: interrupted; no partial output was left", 130)
    });
    // A panic is a bug. The hook only records it: the library catches some (a method that
    // panics loses its own outputs only), and one that reaches here is reported on one line.
    std::panic::set_hook(Box::new(|info| {
        let what = pamip::error::panic_message(info.payload());
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        let mut last = LAST_PANIC.lock().unwrap_or_else(|p| p.into_inner());
        *last = format!("internal error{at}: {what}");
    }));
    let result = std::panic::catch_unwind(|| cli::run(args));
    let Ok(result) = result else {
        let last = LAST_PANIC.lock().unwrap_or_else(|p| p.into_inner());
        eprintln!("error: {last} (this is a bug in pamip; please report it)");
        return ExitCode::from(BUG);
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line, naming the file and the problem.
            let line = e.to_string().replace('\n', " ");
            let status = exit_status(&e);
            if status == BUG {
                eprintln!("error: {line} (this is a bug in pamip; please report it)");
            } else {
                eprintln!("error: {line}");
            }
            ExitCode::from(status)
        }
    }
}

/// Reports an error of the command line's parser (clap) on one line, as every error is:
/// `error: <problem>[; tip: <clap's tip>]; see 'pamip <command> --help'`, status 2. `--help`
/// and `--version` print as clap prints them (stdout, status 0).
fn usage_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
        let _ = e.print();
        return ExitCode::SUCCESS;
    }
    if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
        use clap::CommandFactory;
        let names: Vec<String> = cli::Cli::command()
            .get_subcommands()
            .map(|c| c.get_name().to_string())
            .filter(|n| n != "help")
            .collect();
        eprintln!(
            "error: give a command: {}; see 'pamip --help'",
            names.join(", ")
        );
        return ExitCode::from(2);
    }
    let text = e.render().to_string();
    let mut parts: Vec<String> = Vec::new();
    // The subcommand the arguments name, for the pointer to its help.
    let sub = std::env::args().nth(1).filter(|a| {
        use clap::CommandFactory;
        cli::Cli::command().find_subcommand(a).is_some()
    });
    let mut command = match sub {
        Some(s) => format!("pamip {s}"),
        None => "pamip".to_string(),
    };
    let mut list = false;
    for line in text.lines().map(str::trim).filter(|l| !l.is_empty()) {
        if let Some(usage) = line.strip_prefix("Usage:") {
            // "Usage: pamip generate [OPTIONS] <MESH>": the command's words.
            let words: Vec<&str> = usage
                .split_whitespace()
                .take_while(|w| !w.starts_with(['[', '<', '-']))
                .collect();
            if words.len() > 1 {
                command = words.join(" ");
            }
            break;
        }
        if line.starts_with("For more information") {
            break;
        }
        let line = line.strip_prefix("error: ").unwrap_or(line);
        match parts.last_mut() {
            // The items of a list under "...:" continue its line.
            Some(last) if list && !line.starts_with("tip:") => {
                last.push_str(if last.ends_with(':') { " " } else { ", " });
                last.push_str(line);
            }
            _ => {
                list = line.ends_with(':');
                parts.push(line.to_string());
            }
        }
    }
    let line = parts.join("; ").replace('\n', " ");
    eprintln!("error: {line}; see '{command} --help'");
    ExitCode::from(2)
}

/// The status of a run that failed with `e`: 2 for everything the user can act on, [`BUG`]
/// for what means a bug.
fn exit_status(e: &anyhow::Error) -> u8 {
    use pamip::Error;
    // The command's own errors (clap aside) are one-line messages or the library's errors.
    let Some(e) = e.chain().find_map(|c| c.downcast_ref::<Error>()) else {
        return 2;
    };
    match e {
        // What the user gave or asked for, or an encoder that refused the data: fix the input,
        // the options or the environment.
        Error::Input { .. }
        | Error::Output { .. }
        | Error::Usage(_)
        | Error::Limit(_)
        | Error::Encode { .. } => 2,
        // A broken precondition is a bug like a panic, and reported as one: one status for
        // "pamip is wrong, report it", whether it was caught as an error or as a panic.
        Error::Internal(_) => BUG,
        // Only a binding cancels a run (the CLI's Ctrl-C exits at once, with status 130).
        Error::Cancelled => 130,
    }
}

/// The status of a bug: a panic's (Rust's own convention) and an [`pamip::Error::Internal`].
const BUG: u8 = 101;
