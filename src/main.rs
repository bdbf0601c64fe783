//! The `homview` command line. It parses arguments and calls the library; each subcommand is
//! one function in `src/cli/` returning its exit status.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use homview::gpu::Backend;

mod cli;

#[derive(Parser)]
#[command(
    name = "homview",
    version,
    about = "Multi-object tracking for moving-camera (drone) video"
)]
struct Cli {
    /// Compute backend: a GPU adapter when one exists (auto), require one (gpu), or the CPU twins.
    #[arg(long, global = true, value_enum, default_value_t = Backend::Auto)]
    backend: Backend,
    /// Adapter to use: a substring of its name (also HOMVIEW_ADAPTER).
    #[arg(long, global = true)]
    adapter: Option<String>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the adapter in use and the limits HomView depends on.
    Info,
    /// Write one synthetic moving-camera sequence with exact ground truth.
    Synth(cli::synth::Args),
    /// Estimate the homography mapping pixels of IMG_A to pixels of IMG_B (key-frame HE).
    Homography(cli::homography::Args),
    /// Track each sequence; writes OUT_DIR/<seq>.txt (MOTChallenge results).
    Track(Box<cli::track::Args>),
    /// Write the per-frame homographies the tracker uses (homography.txt format).
    Fhe(cli::fhe::Args),
    /// Score tracker results with HOTA, CLEAR and Identity metrics (TrackEval's definitions).
    Eval(cli::eval::Args),
    /// What a detector is like against the truth: recall and precision by score threshold,
    /// the fit of its boxes, how its false boxes recur and sit near true objects, its scores.
    Detstats(cli::detstats::Args),
    /// Print every setting with its default value and meaning, as a TOML file for --config.
    Config,
    /// Draw a result: boxes with id and class and ground-fixed trails (PNG frames or MP4), or
    /// the stabilized mosaic.
    Render(cli::render::Args),
    /// The standard synthetic suite tracked offline and online and scored (report.json and
    /// report.md); --baseline fails on a regression.
    Bench(cli::bench::Args),
    /// Synthesize a short drone sequence, track it with and without HMF, score both, draw overlays.
    Demo(cli::demo::Args),
    /// Fit the settings to your own labelled sequences (TPE, early stopping, a journal for
    /// --resume); writes the best as a TOML file for --config and reports held-out figures.
    Tune(cli::tune::Args),
}

/// Frames are a few MiB each, allocated and freed at the frame rate. glibc's defaults hand
/// such blocks back to the kernel (mmap, heap trim) and fault every page of the next frame in
/// again; keeping them in the heap halved `track`'s system time (jerky 720p: 0.37 -> 0.15 s).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn keep_frame_buffers() {
    // SAFETY: plain settings of the allocator, made before any thread starts.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 256 << 20);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn keep_frame_buffers() {}

/// The commands that only print what they computed (`homview eval ... | head`) end quietly,
/// as other command-line tools do, when their reader goes: SIGPIPE at its default instead of a
/// panic on the failed write. Not for the commands that feed ffmpeg or keep results files
/// open (track, render, demo, bench, tune), which must see the error and finish their files.
#[cfg(unix)]
fn quiet_on_closed_pipe(command: &Command) {
    if matches!(
        command,
        Command::Info | Command::Eval(_) | Command::Detstats(_) | Command::Config
    ) {
        // SAFETY: restores a signal's default disposition before any thread starts.
        unsafe {
            libc::signal(libc::SIGPIPE, libc::SIG_DFL);
        }
    }
}

#[cfg(not(unix))]
fn quiet_on_closed_pipe(_: &Command) {}

fn main() -> ExitCode {
    keep_frame_buffers();
    let args = Cli::parse();
    quiet_on_closed_pipe(&args.command);
    let compute = cli::ComputeChoice {
        backend: args.backend,
        adapter: args.adapter,
    };
    let result = match args.command {
        Command::Info => cli::info::run(&compute),
        Command::Synth(a) => cli::synth::run(a),
        Command::Homography(a) => cli::homography::run(&compute, a),
        Command::Track(a) => cli::track::run(&compute, *a),
        Command::Fhe(a) => cli::fhe::run(&compute, a),
        Command::Eval(a) => cli::eval::run(a),
        Command::Detstats(a) => cli::detstats::run(a),
        Command::Config => cli::config::run(),
        Command::Render(a) => cli::render::run(&compute, a),
        Command::Demo(a) => cli::demo::run(&compute, a),
        Command::Bench(a) => cli::bench::run(&compute, a),
        Command::Tune(a) => cli::tune::run(&compute, a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("homview: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
