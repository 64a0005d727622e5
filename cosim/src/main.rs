//! `cosim`: parses the command line, dispatches to the library, and exits with the status the
//! command gives or, for a command that could not do its work, prints its `cosim::Error` and
//! exits with that error's status (README "Failure behaviour").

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
    let result: Result<u8, cosim::Error> = match cli.command {
        Command::Run(r) => cosim::run::run(&r).map_err(Into::into),
        Command::Reference(r) => cosim::run::passthrough::reference(&r).map_err(Into::into),
        Command::Best(b) => cosim::run::passthrough::best(&b).map_err(Into::into),
        Command::Table(t) => cosim::experiments::table::table(&t).map_err(Into::into),
        Command::Compare(c) => cosim::experiments::compare::compare(&c).map_err(Into::into),
        Command::Campaign(c) => cosim::campaign::campaign(&c).map_err(Into::into),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("cosim: {e}");
            ExitCode::from(e.exit_code())
        }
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
