//! The `hypoid_dynamics` command line.

// The CLI's doc comments are clap's --help text, written for the terminal (`sensor:<name>`),
// not Markdown: rustdoc must not read `<name>` as an HTML tag.
#![allow(rustdoc::invalid_html_tags)]

use std::process::ExitCode;

mod cli;

fn main() -> ExitCode {
    cli::run()
}
