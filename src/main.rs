//! The `hilbridge` binary: logging set-up (`tracing`, filtered by `RUST_LOG`, default `info`,
//! to stderr or, while the monitor is on screen, into its log pane),
//! argument parsing and dispatch. This and `cli/` are the only places that use `anyhow`; the
//! library's errors are typed and the library logs nothing on the real-time path.

mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into());
    let ansi = std::io::IsTerminal::is_terminal(&std::io::stderr());
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(cli::log_writer)
        .with_target(false)
        .with_ansi(ansi)
        .init();
    cli::run()
}
