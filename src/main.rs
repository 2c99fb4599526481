//! The `hilbridge` binary: argument parsing and dispatch only. This and `cli/` are the only
//! places that use `anyhow`; the library's errors are typed.

mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    cli::run()
}
