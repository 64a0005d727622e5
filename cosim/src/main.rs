//! `cosim`: parses the command line, dispatches to the library and exits with the status the
//! command gives (README "Failure behaviour"; the statuses are in `cosim::exit`).

use std::process::ExitCode;

use clap::Parser;
use cosim::cli::{Cli, Command};
use cosim::exit::USAGE;
use shared_types::cli::clap_one_line;

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => return clap_exit(&e),
    };
    match cli.command {
        Command::Run(r) => cosim::run::run(&r),
        Command::Reference(r) => cosim::run::passthrough::reference(&r),
        Command::Best(b) => cosim::run::passthrough::best(&b),
        Command::Table(t) => cosim::experiments::table::table(&t),
        Command::Compare(c) => cosim::experiments::compare::compare(&c),
        Command::Campaign(c) => cosim::campaign::campaign(&c),
    }
}

/// Help and version as clap prints them; any other error on one line, status 2.
fn clap_exit(e: &clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    match e.kind() {
        ErrorKind::DisplayHelp
        | ErrorKind::DisplayVersion
        | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            let _ = e.print();
            ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(USAGE))
        }
        _ => {
            eprintln!("cosim: {}", clap_one_line(e));
            ExitCode::from(USAGE)
        }
    }
}
