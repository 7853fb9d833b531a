//! The `dicurve` command line: parses arguments, calls the library, prints.

/// `println!` that does not panic when stdout is gone (`dicurve ... | head`): the output files
/// still get written, what is printed past the reader's end is dropped.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

/// `eprintln!` that does not panic when stderr is gone (`dicurve process CAP 2>&1 | head -3`,
/// a terminal that went away): progress and messages past the reader's end are dropped, the run
/// goes on, writes all its files and exits as it would have.
macro_rules! tell {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

/// `print!` with the same leniency as [`say!`].
macro_rules! say_raw {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($arg)*);
    }};
}

mod args;
mod correlate;
mod curvature;
mod info;
mod noise;
mod process;
mod resolution;
mod sweep;
mod synth;

use anyhow::{bail, Context, Result};
use args::*;
use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(e) = dicurve::image::limits::set_max_megapixels(cli.max_megapixels) {
        tell!("error: {e}");
        return ExitCode::from(2);
    }
    let result = match cli.command {
        Command::Info {
            images,
            bit_depth,
            subset,
            json,
        } => info::cmd_info(&images, &bit_depth, subset, json),
        Command::Synth(args) => synth::cmd_synth(&args).map(|_| true),
        Command::Correlate(args) => {
            with_threads(args.input.threads, || correlate::cmd_correlate(&args))
        }
        Command::Noise(args) => with_threads(args.input.threads, || noise::cmd_noise(&args)),
        Command::Resolution(args) => {
            with_threads(args.input.threads, || resolution::cmd_resolution(&args))
        }
        Command::Strain(args) => correlate::cmd_strain(&args),
        Command::Profile(args) => correlate::cmd_profile(&args),
        Command::Process(args) => with_threads(args.threads, || process::cmd_process(&args)),
        Command::Demo {
            dir,
            small,
            no_process,
            progress,
        } => process::cmd_demo(&dir, small, no_process, &progress),
        Command::Merge { outputs } => process::cmd_merge(&outputs),
        Command::Sweep(args) => with_threads(args.threads, || sweep::cmd_sweep(&args)),
        Command::Curvature(args) => curvature::cmd_curvature(&args),
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            tell!("error: {}", one_line(&e));
            ExitCode::from(2)
        }
    }
}

/// The error and its causes on one line, `context: error: cause`, leaving out a cause whose text
/// the line already holds (library I/O errors show their OS error as part of the message).
fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let s = cause.to_string();
        if line.contains(&s) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&s);
    }
    line
}

/// `name: message`, unless the message already starts with the name (decoding and I/O errors do).
fn named(name: &str, e: &dicurve::Error) -> String {
    let m = e.to_string();
    if m.starts_with(name) {
        m
    } else {
        format!("{name}: {m}")
    }
}

/// The output folder `out` of `command`, what the command reads and what it writes there.
fn output_claim<'a>(
    command: &'a str,
    out: &'a std::path::Path,
    inputs: Vec<std::path::PathBuf>,
    names: Vec<String>,
    force: bool,
) -> dicurve::output::guard::Claim<'a> {
    dicurve::output::guard::Claim {
        command,
        out,
        inputs,
        scanned: Vec::new(),
        names,
        force,
        shard: None,
    }
}

/// The most worker threads a command takes: 4 x the logical CPUs.
fn max_threads() -> usize {
    4 * std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Runs `f` in a rayon pool of `threads` workers (or the global pool).
fn with_threads(threads: Option<usize>, f: impl FnOnce() -> Result<bool> + Send) -> Result<bool> {
    match threads {
        None => f(),
        Some(0) => bail!("--threads 0: need at least one thread"),
        Some(n) if n > max_threads() => bail!(
            "--threads {n}: at most {} (4 x the {} logical CPUs); more threads than that only \
             wait for each other",
            max_threads(),
            max_threads() / 4
        ),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .context("creating the thread pool")?
            .install(f),
    }
}
