//! The `regseg` binary: the app (no subcommand, or `gui`) and the CLI.

use clap::{Parser, Subcommand};
use regseg::cli;

#[derive(Parser, Debug)]
#[command(name = "regseg", version, long_version = long_version(), about = "Build, review and evaluate Referring Navigable Region datasets")]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Open the app window (the default when no subcommand is given).
    Gui(cli::gui::Args),
    /// Import Talk2Car / Talk2Car-RegSeg files into a new project.
    Import(cli::import::Args),
    /// Progress counts by state, split and category.
    Status(cli::status::Args),
    /// Render synthetic driving scenes with exactly known navigable regions.
    Synth(cli::synth::Args),
    /// Submit a mask as the next revision of a sample.
    Submit(cli::submit::Args),
    /// Accept or send back a revision.
    Vote(cli::vote::Args),
    /// Reopen an accepted sample (maintainers).
    Reopen(cli::reopen::Args),
    /// Mark gold samples and make review traps (maintainers).
    Gold(cli::gold::Args),
    /// Give samples to annotators or reviewers, by filter or round-robin (maintainers).
    Assign(cli::assign::Args),
    /// List the roster, or change it (maintainers).
    Roster(cli::roster::Args),
    /// Show, register, rotate or revoke signing keys.
    Key(cli::key::Args),
    /// Check hash chains, signatures and referenced masks; exit code 1 on any break, 2 on an error.
    Verify(cli::verify::Args),
    /// Every event about one sample.
    History(cli::history::Args),
    /// Export accepted samples (RNR layout, RefCOCO-style, PNG + CSV), or --verify an export.
    Export(cli::export::Args),
    /// Inspect, create, import (reference weights) and export (TorchScript) RNR models.
    Model(cli::model::Args),
    /// Predict the navigable region for an image and a command.
    Predict(cli::predict::Args),
    /// A model's proposals for a project's queue, into the cache the app reads.
    Preannotate(cli::preannotate::Args),
    /// Train an RNR model on a project's accepted samples or RNR folders (resumable).
    Train(cli::train::Args),
    /// The paper's metrics (PGM, Recall@k, IoU, breakdowns) of a model on a split.
    Eval(cli::eval::Args),
    /// Plan a path for the car to a sample's region (plan.json, image and bird's-eye PNGs).
    Plan(cli::plan::Args),
    /// The scripted clicker with the click tool on RNR samples, as JSON (for studies).
    #[command(hide = true)]
    Clicks(cli::clicks::Args),
}

fn long_version() -> String {
    format!(
        "{}\n{}",
        env!("CARGO_PKG_VERSION"),
        regseg_model::device::describe()
    )
}

/// How the process reacts to writing into a pipe whose reader has gone.
#[derive(Clone, Copy)]
enum ClosedPipe {
    /// End quietly, as `cat`, `grep` and ripgrep do (`regseg status P | head -1`): the
    /// default action of SIGPIPE. Rust starts with SIGPIPE ignored, which turns the write
    /// into an EPIPE error, and `println!` panics on that.
    EndQuietly,
    /// Report the write as an error (Rust's default): for the app, whose connections to
    /// the display server must fail as errors, not kill the window.
    Error,
}

fn on_closed_pipe(how: ClosedPipe) {
    #[cfg(unix)]
    {
        let action = match how {
            ClosedPipe::EndQuietly => libc::SIG_DFL,
            ClosedPipe::Error => libc::SIG_IGN,
        };
        // SAFETY: signal(2) only sets the disposition of SIGPIPE (default or ignore); no
        // handler of ours is installed, so nothing runs in signal context.
        unsafe {
            libc::signal(libc::SIGPIPE, action);
        }
    }
    #[cfg(not(unix))]
    let _ = how;
}

/// Whether an error is a write into a closed pipe (where SIGPIPE does not end the
/// process, e.g. not on unix): such a command ends quietly too.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

fn main() -> std::process::ExitCode {
    // Before parsing: `regseg --help | head -1` ends quietly too.
    on_closed_pipe(ClosedPipe::EndQuietly);
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_env("REGSEG_LOG"))
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    if matches!(cli.command, None | Some(Command::Gui(_))) {
        on_closed_pipe(ClosedPipe::Error);
    }
    let result = match &cli.command {
        None => cli::gui::run(&cli::gui::Args::default()),
        Some(Command::Gui(a)) => cli::gui::run(a),
        Some(Command::Import(a)) => cli::import::run(a),
        Some(Command::Clicks(a)) => cli::clicks::run(a),
        Some(Command::Status(a)) => cli::status::run(a),
        Some(Command::Synth(a)) => cli::synth::run(a),
        Some(Command::Submit(a)) => cli::submit::run(a),
        Some(Command::Vote(a)) => cli::vote::run(a),
        Some(Command::Reopen(a)) => cli::reopen::run(a),
        Some(Command::Gold(a)) => cli::gold::run(a),
        Some(Command::Assign(a)) => cli::assign::run(a),
        Some(Command::Roster(a)) => cli::roster::run(a),
        Some(Command::Key(a)) => cli::key::run(a),
        Some(Command::Verify(a)) => cli::verify::run(a),
        Some(Command::History(a)) => cli::history::run(a),
        Some(Command::Export(a)) => cli::export::run(a),
        Some(Command::Model(a)) => cli::model::run(a),
        Some(Command::Predict(a)) => cli::predict::run(a),
        Some(Command::Preannotate(a)) => cli::preannotate::run(a),
        Some(Command::Train(a)) => cli::train::run(a),
        Some(Command::Eval(a)) => cli::eval::run(a),
        Some(Command::Plan(a)) => cli::plan::run(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) if is_broken_pipe(&e) => std::process::ExitCode::SUCCESS,
        // Stdout failed (a full disk): exit 2, the message says what was written before.
        Err(e) if e.downcast_ref::<cli::output::OutputError>().is_some() => {
            eprintln!("regseg: error: {e:#}");
            std::process::ExitCode::from(2)
        }
        Err(e) => match e.downcast_ref::<cli::Ending>() {
            Some(cli::Ending::Interrupted) => std::process::ExitCode::from(130),
            Some(cli::Ending::Found(_)) => {
                eprintln!("regseg: error: {e:#}");
                std::process::ExitCode::from(1)
            }
            // Any other error: exit 2 (clap's usage errors are 2 as well).
            None => {
                eprintln!("regseg: error: {e:#}");
                std::process::ExitCode::from(2)
            }
        },
    }
}
