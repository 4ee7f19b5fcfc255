//! The `speed4e` study command line.
//!
//! Each subcommand lives in its own module and only parses, runs and reports;
//! the physics is in the library crates.

/// `println!` for the command's output: a closed stdout (`speed4e sweep-beta | head`) ends the
/// process quietly with success instead of the panic `println!` gives; another write error is
/// one line on stderr and exit code 1.
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::write_line(format_args!($($arg)*))
    };
}

mod dp;
mod figures;
mod fit;
mod horizon;
mod mpc;
mod paths;
mod plot;
mod reproduce;
mod road_load;
mod sensitivity;
mod study;
mod sweep;
mod trips;

use std::io::Write;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Reproduce and extend the Speed4E fatigue-aware energy management study.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Road load of a drive cycle: duration, distance, top speed and wheel energies.
    RoadLoad(road_load::Args),
    /// The offline optimum of the whole cycle by dynamic programming (eqs. 11-16).
    Dp(dp::Args),
    /// The receding-horizon controller with DP inside (section 3.3).
    Mpc(mpc::Args),
    /// DP at the 20 weights of eq. (20).
    SweepBeta(sweep::BetaSweepArgs),
    /// The horizon study: predictors x prediction horizons x weights against DP, on a cycle or
    /// a set of trips (J, energy and life gaps, forecast errors, solve times; CSV and figures).
    SweepHorizon(horizon::Args),
    /// The whole study: Tables 2-3, the beta sweep, baselines, Figs. 4-9, into a directory.
    Reproduce(reproduce::Args),
    /// Every fatigue convention set: recalibration, beta-sweep onset and gains, MPC against DP.
    Sensitivity(sensitivity::Args),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            // --help and --version go to stdout in full.
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) if e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            eprintln!(
                "error: a command is required (road-load, dp, mpc, sweep-beta, sweep-horizon, \
                 reproduce, sensitivity); see `speed4e --help`"
            );
            return ExitCode::FAILURE;
        }
        Err(e) => {
            let text = e.to_string();
            eprintln!("{}", text.lines().next().unwrap_or("error: bad arguments"));
            return ExitCode::FAILURE;
        }
    };
    let result = match cli.command {
        Command::RoadLoad(args) => road_load::run(&args),
        Command::Dp(args) => dp::run(&args),
        Command::Mpc(args) => mpc::run(&args),
        Command::SweepBeta(args) => sweep::run_beta(&args),
        Command::SweepHorizon(args) => horizon::run(&args),
        Command::Reproduce(args) => reproduce::run(&args),
        Command::Sensitivity(args) => sensitivity::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line, no backtrace: the library errors name the file and the problem.
            eprintln!("error: {}", one_line(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes joined by `: `, leaving out a cause whose text its parent already
/// shows (the library errors print their source in their own message).
fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line.replace('\n', " ")
}

/// The body of [`out!`].
fn write_line(args: std::fmt::Arguments<'_>) {
    let mut stdout = std::io::stdout().lock();
    if let Err(e) = stdout
        .write_fmt(args)
        .and_then(|()| stdout.write_all(b"\n"))
    {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: cannot write to stdout: {e}");
        std::process::exit(1);
    }
}

#[cfg(test)]
mod tests {
    use clap::CommandFactory;

    use super::*;

    #[test]
    fn cli_is_well_formed() {
        Cli::command().debug_assert();
    }

    #[test]
    fn road_load_defaults() {
        let cli = Cli::try_parse_from(["speed4e", "road-load"]).unwrap();
        let Command::RoadLoad(args) = cli.command else {
            panic!("not road-load");
        };
        assert_eq!(args.cycle.to_str(), Some("cycles/wltc_class3b.csv"));
        assert_eq!(args.vehicle.to_str(), Some("maps/speed4e/vehicle.ron"));
        assert!(!args.json);
    }

    #[test]
    fn reproduce_defaults() {
        let cli = Cli::try_parse_from(["speed4e", "reproduce"]).unwrap();
        let Command::Reproduce(args) = cli.command else {
            panic!("not reproduce");
        };
        assert_eq!(args.out.to_str(), Some("results"));
        assert_eq!(
            args.problem.cycle,
            [std::path::PathBuf::from("cycles/wltc_class3b.csv")]
        );
        assert!(!args.quiet);
    }

    #[test]
    fn one_line_leaves_out_causes_already_shown() {
        let e = anyhow::anyhow!("inner problem").context("outer: inner problem");
        assert_eq!(one_line(&e), "outer: inner problem");
        let e = anyhow::anyhow!("inner").context("outer");
        assert_eq!(one_line(&e), "outer: inner");
    }
}
