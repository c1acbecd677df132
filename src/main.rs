//! The `palpate` command line.
mod cli;

use std::process::ExitCode;

use clap::Parser;

/// Counts allocations for `palpate bench` (allocations per controller step).
#[global_allocator]
static ALLOC: palpate::bench::CountingAlloc = palpate::bench::CountingAlloc;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::dispatch(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
