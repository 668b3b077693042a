//! The `pamip` command: parses arguments, shows progress, calls the library.

mod cli;

#[global_allocator]
static ALLOC: cli::alloc_peak::Counting = cli::alloc_peak::Counting;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line, naming the file and the problem; status 2 for every input error.
            eprintln!("error: {}", e.to_string().replace('\n', " "));
            ExitCode::from(2)
        }
    }
}
