//! `strutt response` (placeholder until its solver lands; exits 2 with a clear message).
use crate::common::CliError;

/// Arguments of `strutt response`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Remaining arguments (ignored until the command is built).
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    rest: Vec<String>,
}

/// Run.
pub fn run(_args: Args) -> Result<u8, CliError> {
    Err(CliError::Unavailable("response"))
}
