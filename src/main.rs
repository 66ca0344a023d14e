//! The `hypoid_dynamics` command line.
use std::process::ExitCode;

fn main() -> ExitCode {
    hypoid_dynamics::cli::run()
}
