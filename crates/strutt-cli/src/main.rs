//! `strutt` — stability and vibration of gear drives, from one case file.
//!
//! The only crate of the workspace that prints or exits. Exit codes: 0 success, 1 a check
//! failed (`check`, `margin`), 2 bad input (nothing written), 3 numerical failure or I/O.

// `print!`, `println!` and `eprintln!` are replaced crate-wide (textual macro scope covers
// every module declared below): a failed write to stdout (full disk, closed pipe) is
// recorded and ends the run with exit 3 instead of a panic; stderr failures are ignored
// (there is nowhere left to report them).
macro_rules! print {
    ($($arg:tt)*) => { $crate::common::stdout_write(format_args!($($arg)*)) };
}
macro_rules! println {
    () => { $crate::common::stdout_write(format_args!("\n")) };
    ($($arg:tt)*) => {
        $crate::common::stdout_write(format_args!("{}\n", format_args!($($arg)*)))
    };
}
macro_rules! eprintln {
    ($($arg:tt)*) => {
        $crate::common::stderr_write(format_args!("{}\n", format_args!($($arg)*)))
    };
}

mod cmd;
mod common;
mod finite;

use clap::{Parser, Subcommand};
#[cfg(test)]
mod tests {
    #[test]
    fn command_tree_is_consistent() {
        super::cli_command().debug_assert();
    }
}
use common::CliError;
use std::process::ExitCode;

/// strutt: tells a gear-drive designer whether a drive vibrates stably, and how much.
///
/// The model is the non-dimensional mesh equation of the dynamic transmission error
///
///   x'' + 2ζx' + k(Ωτ) f(x) = F̄ + Σ η_n n² Ω² sin(nΩτ + ψ_n),
///
/// k = 1 + Σ κ_j cos(jΩτ + φ_j) (or the rectangular wave of a spur mesh), f(x) = x for the
/// pre-loaded zero-backlash drive and a dead zone of half-width b for a conventional pair.
/// Every command reads a case file (see reports/cases/README.md) and/or flags such as
/// --zeta, --kappa, --omega; flags override the case. Exit codes: 0 ok, 1 a check failed,
/// 2 bad input (nothing is written), 3 numerical failure or I/O error.
#[derive(Debug, Parser)]
#[command(name = "strutt", version, about, long_about, max_term_width = 100)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Show a case's parameters and the physical ↔ non-dimensional conversion.
    Params(cmd::params::Args),
    /// Time history by classic RK4: transient, steady state, metrics and plots.
    Simulate(cmd::simulate::Args),
    /// Floquet multipliers, verdict and margin at one operating point.
    Floquet(cmd::floquet::Args),
    /// Stability map over two parameters (default Ω × κ) with traced tongue boundaries.
    Map(Box<cmd::map::Args>),
    /// Periodic steady-state response at one operating point (harmonic balance).
    Response(cmd::response::Args),
    /// Frequency-response curve by pseudo-arclength continuation.
    Frc(cmd::frc::Args),
    /// Time-domain up/down frequency sweeps (jumps, hysteresis).
    Sweep(cmd::sweep::Args),
    /// Bifurcation diagram: Poincaré samples of x against Ω.
    Bifurcation(cmd::bifurcation::Args),
    /// Cross-check the Floquet, harmonic-balance and RK4 solvers against each other.
    Check(cmd::check::Args),
    /// Parametric-resonance margin check over the operating speed range.
    Margin(cmd::margin::Args),
    /// Design report (Markdown, HTML, figures, results.json).
    Report(cmd::report::Args),
    /// Merge the shards of a sharded stability map.
    Merge(cmd::merge::Args),
    /// Campbell diagram: mesh orders against the natural frequency over the speed range.
    Campbell(cmd::campbell::Args),
    /// Natural modes of a whole drive ([drive] case) and its resonance speeds.
    Modes(cmd::modes::Args),
    /// Required pre-load of a whole drive ([drive] case) against speed.
    Preload(cmd::preload::Args),
    /// Reversal of a whole drive ([drive] case): lost motion, mesh forces, contact states.
    Reverse(cmd::reverse::Args),
    /// Mesh stiffness, transmission error and load sharing from the tooth design ([mesh] case).
    Mesh(cmd::mesh::Args),
    /// Mesh excitation (κ harmonics, TE peak-to-peak) against one design variable ([mesh] case).
    Study(cmd::study::Args),
}

/// The command tree with negative numbers accepted as values everywhere (`--fbar -0.5`,
/// `--orbit-omega -1` reaches validation and is refused there, naming the flag).
fn cli_command() -> clap::Command {
    use clap::CommandFactory;
    Cli::command().mut_subcommands(|s| s.allow_negative_numbers(true))
}

fn main() -> ExitCode {
    let parsed = cli_command()
        .try_get_matches()
        .and_then(|m| <Cli as clap::FromArgMatches>::from_arg_matches(&m));
    let cli = match parsed {
        Ok(cli) => cli,
        Err(e) => {
            // Help and version go to stdout, usage errors to stderr (exit 2) — through the
            // same checked writers, so `--help > /dev/full` is exit 3, not a silent 0.
            use std::io::IsTerminal;
            let styled = e.render();
            let terminal = if e.use_stderr() {
                std::io::stderr().is_terminal()
            } else {
                std::io::stdout().is_terminal()
            };
            let text = if terminal {
                styled.ansi().to_string()
            } else {
                styled.to_string()
            };
            if e.use_stderr() {
                eprintln!("{}", text.trim_end());
                return ExitCode::from(2);
            }
            print!("{text}");
            return match common::finish_stdout() {
                Ok(()) => ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2)),
                Err(common::StdoutError::Closed) => ExitCode::from(3),
                Err(common::StdoutError::Failed(err)) => {
                    eprintln!("error: cannot write to stdout: {err}");
                    ExitCode::from(3)
                }
            };
        }
    };
    let result: Result<u8, CliError> = match cli.command {
        Command::Params(a) => cmd::params::run(a),
        Command::Simulate(a) => cmd::simulate::run(a),
        Command::Floquet(a) => cmd::floquet::run(a),
        Command::Map(a) => cmd::map::run(*a),
        Command::Response(a) => cmd::response::run(a),
        Command::Frc(a) => cmd::frc::run(a),
        Command::Sweep(a) => cmd::sweep::run(a),
        Command::Bifurcation(a) => cmd::bifurcation::run(a),
        Command::Check(a) => cmd::check::run(a),
        Command::Margin(a) => cmd::margin::run(a),
        Command::Report(a) => cmd::report::run(a),
        Command::Merge(a) => cmd::merge::run(a),
        Command::Campbell(a) => cmd::campbell::run(a),
        Command::Modes(a) => cmd::modes::run(a),
        Command::Preload(a) => cmd::preload::run(a),
        Command::Reverse(a) => cmd::reverse::run(a),
        Command::Mesh(a) => cmd::mesh::run(a),
        Command::Study(a) => cmd::study::run(a),
    };
    // Flush stdout and collect a write failure: a closed pipe (`| head`) ends quietly with
    // exit 3, any other failure (`> /dev/full`) says so on stderr.
    let out = common::finish_stdout();
    match (result, out) {
        (Err(e), _) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
        (Ok(_), Err(common::StdoutError::Closed)) => ExitCode::from(3),
        (Ok(_), Err(common::StdoutError::Failed(e))) => {
            eprintln!("error: cannot write to stdout: {e}");
            ExitCode::from(3)
        }
        (Ok(code), Ok(())) => ExitCode::from(code),
    }
}
