//! The `dicurve` command line: parses arguments, calls the library, prints.

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use dicurve::image::inspect::frame_stats;
use dicurve::image::{quantise, DepthOverride, OutputFormat};
use dicurve::io::{create_dir, read_frame, write_atomic};
use dicurve::output::export::{render_outputs, Format, Outputs};
use dicurve::output::fieldio::parse_field_table;
use dicurve::strain::{compute_strain, StrainField, UncertaintySummary};
use dicurve::synth::{
    add_noise, render_side_view, Axis, Component, Deformation, SideViewParams, SpeckleCase,
    SpeckleParams,
};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "dicurve",
    version,
    about = "Digital image correlation and side-view curvature for dielectric-elastomer actuators"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print size, bit depth, intensity statistics, saturation, texture and a view guess per frame.
    Info {
        /// Frames to inspect (TIFF, PNG, PGM/PPM, BMP, JPEG).
        #[arg(required = true)]
        images: Vec<PathBuf>,
        /// Bit depth: auto, N (as-is) or Nmsb (MSB-aligned), e.g. 14msb.
        #[arg(long, default_value = "auto")]
        bit_depth: String,
        /// Subset size for the texture measure (px).
        #[arg(long, default_value_t = 15)]
        subset: usize,
        /// Print one JSON object per frame instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Render analytic synthetic images with exact ground truth (truth.json).
    Synth(SynthArgs),
    /// Correlate a deformed frame against a reference: displacement field on a grid.
    Correlate(CorrelateArgs),
    /// Recompute strain from an existing field.csv; writes the exports to OUTDIR.
    Strain(StrainCmdArgs),
    /// Sample a field component along a line (CSV distance_px,value on stdout).
    Profile(ProfileArgs),
    /// Process a capture folder: DIC on front frames, curvature on side frames, model fit,
    /// FE comparison, summary.json and report.html.
    Process(ProcessArgs),
    /// Synthesise a realistic capture with known truth into DIR, then process it.
    Demo {
        /// Where to write the capture (the results go to DIR/out).
        #[arg(default_value = "dicurve-demo")]
        dir: PathBuf,
        /// A 400 x 300 px capture (quick).
        #[arg(long)]
        small: bool,
        /// Only synthesise, do not process.
        #[arg(long)]
        no_process: bool,
        #[command(flatten)]
        progress: ProgressArgs,
    },
    /// Join the outputs of `process --shard` runs into one summary and report.
    Merge {
        /// Shard output folders; the first receives the merged results.
        #[arg(required = true)]
        outputs: Vec<PathBuf>,
    },
    /// Run time versus error of the settings on analytic images: sweep.csv, charts, summary.md.
    ///
    /// The lists replace the levels of the chosen grid (the default grid, or --quick); each
    /// factor is varied one at a time around the defaults (subset 15 px, step 7 px, cubic,
    /// pre-filter 0.7 px, tolerance 1e-3 px, shape order 1, strain window 5, order 3), plus
    /// subset x step and window x order. The defaults row is always measured, listed or not; a
    /// level equal to the default adds no row, every other level adds one. The timing rounds
    /// correlate the 0.5 %-noise translation frame, which is rendered and timed even when
    /// --cases leaves `noise` out (its errors are then not reported). Metrics of cases not run
    /// are NaN in sweep.csv and get no column, front check or chart in summary.md and no PNG;
    /// with no strain case (strain, layer, sine) the strain window and order are not swept.
    Sweep(SweepArgs),
    /// Measure chord, dome height and curvature of the strip in side views; writes CSV.
    Curvature {
        /// Side-view frames.
        #[arg(required = true)]
        images: Vec<PathBuf>,
        /// Image scale (px per mm) for the mm columns.
        #[arg(long)]
        px_per_mm: Option<f64>,
        /// Output CSV file (default: stdout).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Segmentation threshold, fraction of full scale (default: Otsu).
        #[arg(long)]
        threshold: Option<f64>,
        /// Side of the image holding the clamped end: left, right, top or bottom.
        #[arg(long)]
        root_side: Option<dicurve::curvature::RootSide>,
        /// Directory for one overlay PNG per image.
        #[arg(long)]
        overlay: Option<PathBuf>,
    },
}

#[derive(clap::Args)]
struct SweepArgs {
    /// Output directory.
    #[arg(short, long, default_value = "sweep")]
    output: PathBuf,
    /// The reduced grid on 400 x 300 px frames (under a minute) instead of the default
    /// grid on 800 x 600 px frames.
    #[arg(long)]
    quick: bool,
    /// Render the cases from a speckle model fitted to this reference frame (blob size,
    /// coverage, intensities); the frame itself is not warped.
    #[arg(long)]
    like: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    #[arg(long, value_name = "PX,...", value_delimiter = ',',
          help = sweep_help("subsets", "Subset sizes (px, odd, 7..61)"))]
    subsets: Option<Vec<usize>>,
    #[arg(long, value_name = "PX,...", value_delimiter = ',',
          help = sweep_help("steps", "Grid steps (px, 1..1000)"))]
    steps: Option<Vec<usize>>,
    #[arg(long, value_name = "N,...", value_delimiter = ',',
          help = sweep_help("windows", "Strain windows (grid points, odd, 3..15)"))]
    windows: Option<Vec<usize>>,
    #[arg(long, value_name = "N,...", value_delimiter = ',',
          help = sweep_help("orders", "Strain fit orders (1, 2 or 3)"))]
    orders: Option<Vec<usize>>,
    #[arg(long, value_name = "NAME,...", value_delimiter = ',', value_parser = parse_kernel,
          help = sweep_help("kernels", "Interpolation kernels (bilinear, cubic, quintic; as correlate --interp)"))]
    kernels: Option<Vec<dicurve::image::interp::Kernel>>,
    #[arg(long, value_name = "PX,...", value_delimiter = ',', allow_hyphen_values = true,
          help = sweep_help("prefilters", "Gaussian pre-filter σ (px, 0..5; 0 = off)"))]
    prefilters: Option<Vec<f64>>,
    #[arg(long, value_name = "PX,...", value_delimiter = ',', allow_hyphen_values = true,
          help = sweep_help("tolerances", "Convergence tolerances (px, in (0, 1))"))]
    tolerances: Option<Vec<f64>>,
    #[arg(long, value_name = "N,...", value_delimiter = ',',
          help = sweep_help("shape-orders", "Shape-function orders (1 or 2)"))]
    shape_orders: Option<Vec<u8>>,
    #[arg(long, value_name = "PX,...", value_delimiter = ',', allow_hyphen_values = true,
          help = sweep_help("shifts", "Diagonal shifts (s, s) of the bias cases (px, -1..1)"))]
    shifts: Option<Vec<f64>>,
    #[arg(long, value_name = "PX,...", value_delimiter = ',', allow_hyphen_values = true,
          help = sweep_help("periods", "Periods of the sinusoid cases (px, >= 4)"))]
    periods: Option<Vec<f64>>,
    #[arg(long, value_name = "PX", allow_hyphen_values = true,
          help = sweep_help("band-width", "Band width of the boundary-layer case (px, > 0, below the frame height)"))]
    band_width: Option<f64>,
    #[arg(long, value_name = "WxH", value_parser = parse_size,
          help = sweep_help("size", "Frame size (px, 100..10000 a side)"))]
    size: Option<(usize, usize)>,
    #[arg(long, value_name = "N",
          help = sweep_help("rounds", "Interleaved timing rounds (the least time is kept, >= 1)"))]
    rounds: Option<usize>,
    #[arg(long, value_name = "NAME,...", value_delimiter = ',',
          help = sweep_help("cases", "Analytic cases: bias (sub-pixel shifts), noise (0.5 % and 2 % noise), strain (uniform), layer (boundary layer), sine (periods)"))]
    cases: Option<Vec<dicurve::sweep::CaseKind>>,
}

/// Help of a sweep option: `text` and the levels of both presets.
fn sweep_help(option: &str, text: &str) -> String {
    use dicurve::sweep::SweepGrid;
    let levels = |g: SweepGrid| {
        g.option_levels()
            .into_iter()
            .find(|(o, _)| *o == option)
            .map_or_else(String::new, |(_, v)| v)
    };
    format!(
        "{text} [default grid: {}; --quick: {}]",
        levels(SweepGrid::full()),
        levels(SweepGrid::quick())
    )
}

fn parse_kernel(s: &str) -> std::result::Result<dicurve::image::interp::Kernel, String> {
    dicurve::sweep::kernel_from_name(s.trim())
        .ok_or_else(|| format!("'{s}': expected cubic, quintic or bilinear"))
}

fn parse_size(s: &str) -> std::result::Result<(usize, usize), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("'{s}': expected WxH in px, e.g. 800x600"))?;
    let num = |t: &str| {
        t.trim()
            .parse::<usize>()
            .map_err(|_| format!("'{s}': expected WxH in px, e.g. 800x600"))
    };
    Ok((num(w)?, num(h)?))
}

#[derive(clap::Args)]
struct ProgressArgs {
    /// No progress on stderr.
    #[arg(long)]
    quiet: bool,
    /// Progress as one JSON object per line on stderr.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct ProcessArgs {
    /// The capture folder.
    dir: PathBuf,
    /// Output folder (default DIR/out).
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Recompute every frame, even when its outputs are up to date.
    #[arg(long)]
    force: bool,
    /// Process only share K of N (1-based), e.g. 2/8; join with `dicurve merge`.
    #[arg(long, value_parser = parse_shard)]
    shard: Option<(usize, usize)>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    #[command(flatten)]
    progress: ProgressArgs,
}

fn parse_shard(s: &str) -> std::result::Result<(usize, usize), String> {
    let (k, n) = s
        .split_once('/')
        .ok_or_else(|| format!("'{s}': expected K/N, e.g. 1/4"))?;
    let k: usize = k
        .trim()
        .parse()
        .map_err(|_| format!("'{s}': K is not a number"))?;
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| format!("'{s}': N is not a number"))?;
    if n == 0 || k == 0 || k > n {
        return Err(format!("'{s}': expected 1 <= K <= N"));
    }
    Ok((k, n))
}

#[derive(clap::Args)]
struct CorrelateArgs {
    /// Reference (undeformed) frame.
    reference: PathBuf,
    /// Deformed frame.
    deformed: PathBuf,
    /// Output directory (field.csv, field.json and the other exports are written there).
    #[arg(short, long)]
    output: PathBuf,
    /// Subset side (px, odd, 7..61).
    #[arg(long, default_value_t = 15)]
    subset: usize,
    /// Grid step (px).
    #[arg(long, default_value_t = 7)]
    step: usize,
    /// Region of interest X0,Y0,X1,Y1 (px, X1/Y1 exclusive).
    #[arg(long)]
    roi: Option<String>,
    /// Mask image (same size; pixels brighter than half scale are measured).
    #[arg(long)]
    mask: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Interpolation: cubic or quintic B-spline, or bilinear.
    #[arg(long, default_value = "cubic")]
    interp: String,
    /// Gaussian pre-filter σ applied to both frames (px; 0 = off).
    #[arg(long, default_value_t = 0.7)]
    prefilter: f64,
    /// Convergence tolerance: largest move of the subset edge by the last update (px).
    #[arg(long, default_value_t = 1e-3)]
    tolerance: f64,
    /// Fixed minimum ZNCC: points with a lower one are reported invalid. Default: each match
    /// is judged against the residual the frames' estimated noise predicts (at least ZNCC 0.9
    /// is always accepted).
    #[arg(long)]
    min_zncc: Option<f64>,
    /// Share of a subset's pixels that must remain once saturated pixels (either frame) are
    /// left out; below it the point is `saturated`.
    #[arg(long, default_value_t = 0.75)]
    min_valid_share: f64,
    /// Largest predicted σ of u or v (px) of a point reported ok; less precise points are
    /// `no-texture`.
    #[arg(long, default_value_t = 0.1)]
    max_sigma: f64,
    /// Shape function order: 1 (affine subsets) or 2 (adds second derivatives of the
    /// displacement, for curved fields; about 1.3x the correlation time with AVX-512).
    #[arg(long, default_value_t = 1)]
    shape_order: u8,
    /// Fixed texture threshold: subsets whose mean squared gradient in x or y is below it are
    /// `no-texture` ((full scale/px)²). Default: derived from the frames' estimated noise, so
    /// that a subset's predicted displacement σ stays below 0.1 px.
    #[arg(long)]
    min_texture: Option<f64>,
    /// Bit depth of both frames: auto, N or Nmsb.
    #[arg(long, default_value = "auto")]
    bit_depth: String,
    #[command(flatten)]
    strain: StrainArgs,
    /// Outputs to write: comma-separated csv, npy, vtk, png (the strain and status maps) or all.
    #[arg(long, default_value = "all")]
    formats: String,
    /// Image scale (px per mm): VSG in mm and a scale bar on the PNG maps.
    #[arg(long)]
    px_per_mm: Option<f64>,
}

#[derive(clap::Args)]
struct StrainArgs {
    /// Strain window side in grid points (odd, 3..15).
    #[arg(long, default_value_t = 5)]
    strain_window: usize,
    /// Order of the polynomial fitted over the window (1, 2 or 3).
    #[arg(long, default_value_t = 3)]
    strain_order: usize,
}

impl StrainArgs {
    fn options(&self) -> dicurve::strain::StrainOptions {
        dicurve::strain::StrainOptions {
            window: self.strain_window,
            order: self.strain_order,
        }
    }
}

#[derive(clap::Args)]
struct StrainCmdArgs {
    /// A field.csv written by `dicurve correlate`.
    field: PathBuf,
    /// Output directory.
    #[arg(short, long)]
    output: PathBuf,
    #[command(flatten)]
    strain: StrainArgs,
    /// Grid step (px): auto (inferred from the positions) or a number.
    #[arg(long, default_value = "auto")]
    step: String,
    /// Subset size used for the correlation (px; enters the reported VSG only).
    #[arg(long, default_value_t = 15)]
    subset: usize,
    /// Outputs: comma-separated csv, npy, vtk, png (strain and status maps; needs --reference).
    #[arg(long, default_value = "csv,npy,vtk")]
    formats: String,
    /// Reference image for the PNG maps.
    #[arg(long)]
    reference: Option<PathBuf>,
    /// Image scale (px per mm).
    #[arg(long)]
    px_per_mm: Option<f64>,
}

#[derive(clap::Args)]
struct ProfileArgs {
    /// A field.csv written by `dicurve correlate` or `dicurve strain`.
    field: PathBuf,
    /// Start point X0,Y0 (px).
    #[arg(long, value_parser = parse_pair, allow_hyphen_values = true)]
    from: (f64, f64),
    /// End point X1,Y1 (px).
    #[arg(long, value_parser = parse_pair, allow_hyphen_values = true)]
    to: (f64, f64),
    /// Band width across the line over which values are averaged (px).
    #[arg(long, default_value_t = 0.0)]
    width: f64,
    /// Component: u, v, exx, eyy, exy or zncc.
    #[arg(long, default_value = "eyy")]
    component: String,
    /// Image scale (px per mm): adds a distance_mm column.
    #[arg(long)]
    px_per_mm: Option<f64>,
}

#[derive(Clone, Copy, ValueEnum)]
enum Case {
    /// Rigid translation by --shift.
    Translation,
    /// Uniform stretch --strain SX,SY plus --shift.
    Strain,
    /// Rigid rotation by --rotation degrees about the centre, plus --shift.
    Rotation,
    /// Stiffener boundary layer (band along x at mid-height).
    Layer,
    /// Sinusoidal v(x) of --period and --amplitude.
    Sine,
    /// Side view of a bent strip with a clamp block.
    Side,
}

#[derive(clap::Args)]
struct SynthArgs {
    /// What to render.
    #[arg(long, value_enum, default_value = "translation")]
    case: Case,
    /// Output directory.
    #[arg(short, long, default_value = "synth")]
    output: PathBuf,
    #[arg(long, default_value_t = 1624)]
    width: usize,
    #[arg(long, default_value_t = 1224)]
    height: usize,
    /// Supersampling per axis (each pixel is the mean of N x N exact samples).
    #[arg(long, default_value_t = 4)]
    supersample: usize,
    /// Gaussian noise σ as a fraction of full scale, independent per image.
    #[arg(long, default_value_t = 0.0)]
    noise: f64,
    /// Output bit depth (8, 14 or 16).
    #[arg(long, default_value_t = 14)]
    bits: u8,
    /// Store codes MSB-aligned in 16-bit words (14-bit data x 4).
    #[arg(long)]
    msb: bool,
    /// Output container.
    #[arg(long, default_value = "tiff")]
    format: String,
    /// Random seed of the speckle pattern and noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Mean speckle blob σ (px).
    #[arg(long, default_value_t = 2.0)]
    sigma: f64,
    /// Mean optical density of the speckle (sets the blob count); with --dots the area
    /// fraction covered by dots (0 < coverage < 1).
    #[arg(long, default_value_t = 0.8)]
    coverage: f64,
    /// Speckle intensity where there is no blob (fraction of full scale): the background.
    #[arg(long, default_value_t = SpeckleParams::default().low, allow_hyphen_values = true)]
    low: f64,
    /// Intensity under dense blobs; the dot intensity with --dots (below --low: dark dots).
    #[arg(long, default_value_t = SpeckleParams::default().high, allow_hyphen_values = true)]
    high: f64,
    /// Sparse flat-topped dots (sprayed pattern) on a flat background instead of dense speckle.
    #[arg(long)]
    dots: bool,
    /// Bright saturating spots on the surface: the area fraction of saturated pixels (0 = none).
    #[arg(long, default_value_t = SpeckleParams::default().spots, allow_hyphen_values = true)]
    spots: f64,
    /// Spot σ (px).
    #[arg(long, default_value_t = SpeckleParams::default().spot_sigma, allow_hyphen_values = true)]
    spot_sigma: f64,
    /// Spot peak as a fraction of full scale (> 1; 2 = twice full scale).
    #[arg(long, default_value_t = SpeckleParams::default().spot_peak, allow_hyphen_values = true)]
    spot_peak: f64,
    /// Displacement U,V (px).
    #[arg(long, value_parser = parse_pair, default_value = "0.5,0.25", allow_hyphen_values = true)]
    shift: (f64, f64),
    /// Displacement gradients u_x,v_y of the strain case.
    #[arg(long, value_parser = parse_pair, default_value = "0.004,0.012", allow_hyphen_values = true)]
    strain: (f64, f64),
    /// Rotation angle (degrees) of the rotation case.
    #[arg(long, default_value_t = 2.0, allow_hyphen_values = true)]
    rotation: f64,
    /// Boundary layer: band width (px).
    #[arg(long, default_value_t = 165.0)]
    band_width: f64,
    /// Boundary layer: far-field E_yy.
    #[arg(long, default_value_t = 0.01)]
    e_far: f64,
    /// Boundary layer: peak-to-far ratio k.
    #[arg(long, default_value_t = 3.0)]
    peak_ratio: f64,
    /// Boundary layer: decay length δ (px).
    #[arg(long, default_value_t = 55.0)]
    decay: f64,
    /// Sine: period (px) and amplitude (px).
    #[arg(long, default_value_t = 100.0)]
    period: f64,
    #[arg(long, default_value_t = 0.5)]
    amplitude: f64,
    /// Side view: signed radius of curvature (px; positive bows toward the top; 0 = flat).
    #[arg(long, default_value_t = 2000.0, allow_hyphen_values = true)]
    radius: f64,
    /// Side view: curvature rate dκ/ds (1/px²) for a non-circular (clothoid) strip.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    curvature_rate: f64,
    /// Side view: strip thickness and arc length (px).
    #[arg(long, default_value_t = 22.0)]
    thickness: f64,
    #[arg(long, default_value_t = 1375.0)]
    arc_length: f64,
}

fn parse_pair(s: &str) -> std::result::Result<(f64, f64), String> {
    let parts: Vec<&str> = s.split(',').collect();
    match parts.as_slice() {
        [a, b] => Ok((
            a.trim()
                .parse()
                .map_err(|_| format!("'{a}' is not a number"))?,
            b.trim()
                .parse()
                .map_err(|_| format!("'{b}' is not a number"))?,
        )),
        _ => Err(format!("expected two comma-separated numbers, got '{s}'")),
    }
}

/// Asks glibc's allocator to keep 64 MB of slack at the top of its heaps instead of handing freed
/// memory back at once. The correlation allocates and frees frame-sized buffers (8–16 MB
/// each) in sequence; without the slack every one of them is faulted in afresh, which on this
/// kind of virtual machine costs about as much as the pre-filter itself (BENCHMARKS.md: 50k
/// against 30k page faults, 0.13 against 0.06 s of pre-filter per `correlate`). Resident
/// memory grows by what is reused, not by the slack.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn keep_heap_slack() {
    // SAFETY: mallopt only sets an allocator parameter; it is called before any other thread
    // exists. A refusal (return value 0) leaves the default, which is merely slower.
    unsafe {
        libc::mallopt(libc::M_TOP_PAD, 64 << 20);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn keep_heap_slack() {}

fn main() -> ExitCode {
    keep_heap_slack();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Info {
            images,
            bit_depth,
            subset,
            json,
        } => cmd_info(&images, &bit_depth, subset, json),
        Command::Synth(args) => cmd_synth(&args).map(|_| true),
        Command::Correlate(args) => with_threads(args.threads, || cmd_correlate(&args)),
        Command::Strain(args) => cmd_strain(&args),
        Command::Profile(args) => cmd_profile(&args),
        Command::Process(args) => with_threads(args.threads, || cmd_process(&args)),
        Command::Demo {
            dir,
            small,
            no_process,
            progress,
        } => cmd_demo(&dir, small, no_process, &progress),
        Command::Merge { outputs } => cmd_merge(&outputs),
        Command::Sweep(args) => with_threads(args.threads, || cmd_sweep(&args)),
        Command::Curvature {
            images,
            px_per_mm,
            output,
            threshold,
            root_side,
            overlay,
        } => cmd_curvature(
            &images,
            px_per_mm,
            output.as_deref(),
            threshold,
            root_side,
            overlay.as_deref(),
        ),
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {}", one_line(&e));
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

fn progress_printer(p: &ProgressArgs) -> impl FnMut(&dicurve::process::Progress) + '_ {
    move |e| {
        if p.quiet {
            return;
        }
        if p.json {
            if let Ok(s) = serde_json::to_string(e) {
                eprintln!("{s}");
            }
            return;
        }
        if e.stage == "finalise" {
            eprintln!("summary, curvature table and report ...");
            return;
        }
        let t = e
            .seconds
            .map(|s| format!(" ({s:.2} s)"))
            .unwrap_or_default();
        let m = e
            .message
            .as_deref()
            .map(|m| format!(": {m}"))
            .unwrap_or_default();
        eprintln!(
            "[{}/{}] {} {} {} {}{t}{m}",
            e.index,
            e.total,
            e.view.name(),
            e.file,
            e.stage,
            e.state
        );
    }
}

fn run_process(
    dir: &std::path::Path,
    o: &dicurve::process::ProcessOptions,
    p: &ProgressArgs,
) -> Result<bool> {
    let capture = dicurve::process::capture::resolve(dir)?;
    if !p.quiet && !p.json {
        for w in &capture.warnings {
            eprintln!("warning: {w}");
        }
    }
    let mut printer = progress_printer(p);
    let s = dicurve::process::process(&capture, o, &mut printer)?;
    println!(
        "{} frames ({} computed, {} failed) in {:.2} s; {}",
        s.frames,
        s.recomputed,
        s.failed,
        s.total_s,
        where_written(&s)
    );
    Ok(s.failed == 0)
}

fn cmd_process(a: &ProcessArgs) -> Result<bool> {
    let o = dicurve::process::ProcessOptions {
        out: a.output.clone().unwrap_or_else(|| a.dir.join("out")),
        force: a.force,
        shard: a.shard,
    };
    run_process(&a.dir, &o, &a.progress)
}

fn cmd_demo(
    dir: &std::path::Path,
    small: bool,
    no_process: bool,
    p: &ProgressArgs,
) -> Result<bool> {
    let opts = if small {
        dicurve::demo::DemoOptions::small()
    } else {
        dicurve::demo::DemoOptions::full()
    };
    let t0 = std::time::Instant::now();
    if !p.quiet {
        eprintln!(
            "synthesising a {} x {} capture into {} ...",
            opts.width,
            opts.height,
            dir.display()
        );
    }
    dicurve::demo::synthesise(dir, &opts)?;
    println!(
        "synthesised {} in {:.1} s",
        dir.display(),
        t0.elapsed().as_secs_f64()
    );
    if no_process {
        return Ok(true);
    }
    let o = dicurve::process::ProcessOptions {
        out: dir.join("out"),
        force: false,
        shard: None,
    };
    let ok = run_process(dir, &o, p)?;
    println!(
        "open {} in a browser",
        dir.join("out").join("report.html").display()
    );
    Ok(ok)
}

/// "summary PATH[, report PATH]" for a run's closing line.
fn where_written(s: &dicurve::process::RunSummary) -> String {
    let report = s
        .report
        .as_ref()
        .map(|r| format!(", report {}", r.display()))
        .unwrap_or_default();
    format!("summary {}{report}", s.summary.display())
}

fn cmd_merge(outputs: &[PathBuf]) -> Result<bool> {
    let s = dicurve::process::merge(&outputs[0], &outputs[1..])?;
    println!(
        "{} frames ({} failed); {}",
        s.frames,
        s.failed,
        where_written(&s)
    );
    Ok(s.failed == 0)
}

/// The sweep's grid: the preset with the levels given on the command line.
fn sweep_grid(a: &SweepArgs) -> dicurve::sweep::SweepGrid {
    let mut g = if a.quick {
        dicurve::sweep::SweepGrid::quick()
    } else {
        dicurve::sweep::SweepGrid::full()
    };
    fn set<T: Clone>(level: &Option<T>, field: &mut T) {
        if let Some(v) = level {
            *field = v.clone();
        }
    }
    set(&a.subsets, &mut g.subsets);
    set(&a.steps, &mut g.steps);
    set(&a.windows, &mut g.windows);
    set(&a.orders, &mut g.orders);
    set(&a.kernels, &mut g.kernels);
    set(&a.prefilters, &mut g.prefilters);
    set(&a.tolerances, &mut g.tolerances);
    set(&a.shape_orders, &mut g.shape_orders);
    set(&a.shifts, &mut g.shifts);
    set(&a.periods, &mut g.periods);
    set(&a.band_width, &mut g.band_width);
    set(&a.rounds, &mut g.timing_rounds);
    set(&a.cases, &mut g.cases);
    if let Some((w, h)) = a.size {
        (g.width, g.height) = (w, h);
    }
    g
}

fn cmd_sweep(a: &SweepArgs) -> Result<bool> {
    use dicurve::sweep;
    /// A grid error in the command line's words: the name of the grid field the message starts
    /// with (`width x height` for the frame size) becomes `sweep` and the option that sets it,
    /// `subsets: 11 is listed twice` -> `sweep --subsets: 11 is listed twice`.
    fn with_option(e: dicurve::Error) -> dicurve::Error {
        // (grid field, option)
        const OPTIONS: [(&str, &str); 15] = [
            ("subsets", "--subsets"),
            ("steps", "--steps"),
            ("windows", "--windows"),
            ("orders", "--orders"),
            ("kernels", "--kernels"),
            ("prefilters", "--prefilters"),
            ("tolerances", "--tolerances"),
            ("shape_orders", "--shape-orders"),
            ("shifts", "--shifts"),
            ("periods", "--periods"),
            ("band_width", "--band-width"),
            ("width", "--size"),
            ("height", "--size"),
            ("timing_rounds", "--rounds"),
            ("cases", "--cases"),
        ];
        if let dicurve::Error::InvalidParameter {
            key: Some(key),
            reason,
        } = &e
        {
            let name = match *key {
                "width" | "height" => "width x height",
                k => k,
            };
            let option = OPTIONS.iter().find(|o| o.0 == *key);
            if let (Some((_, option)), Some(rest)) = (option, reason.strip_prefix(name)) {
                return dicurve::Error::InvalidParameter {
                    key: Some(key),
                    reason: format!("sweep {option}{rest}"),
                };
            }
        }
        e
    }
    let dir = a.output.as_path();
    let mut grid = sweep_grid(a);
    grid.validate().map_err(with_option)?;
    if let Some(path) = &a.like {
        let frame = read_frame(path, DepthOverride::Auto)?.image;
        let fit = dicurve::synth::fit::fit_speckle(&frame)
            .with_context(|| format!("fitting a speckle model to {}", path.display()))?;
        let p = &fit.params;
        println!(
            "speckle fitted to {}: blob sigma {:.2} px, coverage {:.2}, low {:.3}, high {:.3}",
            path.display(),
            p.sigma,
            p.coverage,
            p.low,
            p.high
        );
        grid.speckle = fit.params;
    }
    // made before the long run, so that a folder that cannot be made fails at once
    create_dir(dir)?;
    let report = sweep::run_sweep(&grid, |line| eprintln!("{line}"))?;
    let summary = sweep::write_outputs(dir, &report)?;
    println!("{summary}");
    println!("wrote {}", dir.display());
    Ok(true)
}

fn cmd_info(images: &[PathBuf], bit_depth: &str, subset: usize, json: bool) -> Result<bool> {
    let depth: DepthOverride = bit_depth.parse()?;
    if !(3..=301).contains(&subset) {
        bail!("--subset {subset}: expected 3..301 px");
    }
    let mut all_ok = true;
    for path in images {
        let frame = match read_frame(path, depth) {
            Ok(f) => f,
            Err(e) => {
                eprintln!("error: {e}");
                all_ok = false;
                continue;
            }
        };
        let stats = frame_stats(&frame.image, subset);
        if json {
            let v = serde_json::json!({
                "file": path.display().to_string(),
                "frame": frame.info,
                "stats": stats,
            });
            println!("{v}");
            continue;
        }
        let i = &frame.info;
        println!("{}", path.display());
        println!(
            "  size            {} x {} px, {} {}-bit words",
            i.width,
            i.height,
            i.container.name(),
            i.word_bits
        );
        println!(
            "  bit depth       {} ({}, from {})",
            i.bit_depth,
            match i.storage {
                dicurve::image::Storage::AsIs => "as-is",
                dicurve::image::Storage::MsbAligned => "MSB-aligned",
            },
            match i.depth_source {
                dicurve::image::DepthSource::User => "--bit-depth",
                dicurve::image::DepthSource::Metadata => "file metadata",
                dicurve::image::DepthSource::Values => "pixel values",
                dicurve::image::DepthSource::WordSize => "word size",
            }
        );
        for n in &i.notes {
            println!("  note            {n}");
        }
        let fs = f64::from(i.max_code);
        println!(
            "  intensity       min {:.0}  max {:.0}  mean {:.1} (codes of {})",
            stats.min * fs,
            stats.max * fs,
            stats.mean * fs,
            i.max_code
        );
        println!(
            "  saturated       {:.4} % of pixels at code {}",
            100.0 * stats.saturated_fraction,
            i.max_code
        );
        println!(
            "  texture         mean squared gradient {:.3e} (full scale/px)^2; {:.1} % of {}x{} subsets below {:.1e} (noise-derived)",
            stats.mean_sq_gradient,
            100.0 * stats.low_texture_fraction,
            stats.tile,
            stats.tile,
            stats.texture_threshold
        );
        println!(
            "  noise           σ {:.4} % of full scale ({:.1} codes), from {} of {} blocks",
            100.0 * stats.noise.sigma,
            stats.noise.sigma * fs,
            stats.noise.blocks_used,
            stats.noise.blocks
        );
        println!(
            "  view guess      {}",
            match stats.view {
                dicurve::image::inspect::ViewGuess::Front => "front (speckle)",
                dicurve::image::inspect::ViewGuess::Side => "side (feature on plain background)",
                dicurve::image::inspect::ViewGuess::Unknown => "unclear",
            }
        );
    }
    Ok(all_ok)
}

/// Runs `f` in a rayon pool of `threads` workers (or the global pool).
fn with_threads(threads: Option<usize>, f: impl FnOnce() -> Result<bool> + Send) -> Result<bool> {
    match threads {
        None => f(),
        Some(0) => bail!("--threads 0: need at least one thread"),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .context("creating the thread pool")?
            .install(f),
    }
}

fn parse_roi(s: &str) -> Result<dicurve::correlate::Roi> {
    let v: Vec<usize> = s
        .split(',')
        .map(|t| t.trim().parse::<usize>())
        .collect::<std::result::Result<_, _>>()
        .with_context(|| format!("--roi '{s}': expected X0,Y0,X1,Y1 in px"))?;
    match v.as_slice() {
        [x0, y0, x1, y1] => Ok(dicurve::correlate::Roi {
            x0: *x0,
            y0: *y0,
            x1: *x1,
            y1: *y1,
        }),
        _ => bail!("--roi '{s}': expected four numbers X0,Y0,X1,Y1"),
    }
}

fn cmd_correlate(a: &CorrelateArgs) -> Result<bool> {
    use dicurve::correlate::{correlate, CorrelateOptions, Mask};
    let t0 = std::time::Instant::now();
    let depth: DepthOverride = a.bit_depth.parse()?;
    let opts = CorrelateOptions {
        subset: a.subset,
        step: a.step,
        roi: a.roi.as_deref().map(parse_roi).transpose()?,
        kernel: match dicurve::sweep::kernel_from_name(&a.interp) {
            Some(k) => k,
            None => bail!(
                "--interp '{}': expected cubic, quintic or bilinear",
                a.interp
            ),
        },
        tolerance: a.tolerance,
        min_zncc: a.min_zncc,
        min_valid_share: a.min_valid_share,
        max_sigma: a.max_sigma,
        min_texture: a.min_texture,
        shape_order: a.shape_order,
        prefilter_sigma: a.prefilter,
        ..Default::default()
    };
    opts.validate()?;
    let (r, d) = rayon::join(
        || read_frame(&a.reference, depth),
        || read_frame(&a.deformed, depth),
    );
    let (r, d) = (r?, d?);
    let mask = match &a.mask {
        Some(p) => Some(Mask::from_image(&read_frame(p, DepthOverride::Auto)?.image)),
        None => None,
    };
    let load_s = t0.elapsed().as_secs_f64();
    let c = correlate(&r.image, &d.image, &opts, mask.as_ref(), None).with_context(|| {
        format!(
            "correlating {} against {}",
            a.deformed.display(),
            a.reference.display()
        )
    })?;
    let formats = Format::parse_list(&a.formats)?;
    let sopts = a.strain.options();
    check_scale(a.px_per_mm)?;
    let t1 = std::time::Instant::now();
    let strain = compute_strain(&c.field, &sopts, a.subset)?;
    let strain_s = t1.elapsed().as_secs_f64();
    let t1 = std::time::Instant::now();
    create_dir(&a.output)?;
    write_outputs(
        &a.output,
        &Outputs {
            field: &c.field,
            strain: Some(&strain),
            reference: Some(&r.image),
            px_per_mm: a.px_per_mm,
            formats: &formats,
        },
    )?;
    let n = c.field.points.len();
    let valid = c.field.valid_count();
    let counts: serde_json::Map<String, serde_json::Value> = c
        .field
        .status_counts()
        .into_iter()
        .map(|(s, k)| (s.name().to_string(), k.into()))
        .collect();
    let write_s = t1.elapsed().as_secs_f64();
    let (ref_stats, def_stats) = rayon::join(
        || frame_stats(&r.image, a.subset),
        || frame_stats(&d.image, a.subset),
    );
    let sidecar = serde_json::json!({
        "dicurve_version": env!("CARGO_PKG_VERSION"),
        "reference": { "file": a.reference.display().to_string(), "frame": r.info,
                       "stats": ref_stats },
        "deformed": { "file": a.deformed.display().to_string(), "frame": d.info,
                      "stats": def_stats },
        "mask": a.mask.as_ref().map(|p| p.display().to_string()),
        "settings": opts,
        "frames": c.frames,
        "grid": c.field.grid,
        "units": { "positions": "px (reference frame)", "displacements": "px", "strain": "dimensionless Green-Lagrange (tensor shear)", "times": "s",
                   "uncertainty": "predicted standard deviations from the frames' estimated noise: sigma_u, sigma_v in px; strain sigmas dimensionless, assuming independent point noise",
                   "frames": "noise sigma as a fraction of full scale; min_texture in (full scale/px)^2; excluded_share of the reference's pixels" },
        "points": n,
        "valid": valid,
        "status_counts": counts,
        "strain": strain_json(&strain, a.px_per_mm),
        "uncertainty": UncertaintySummary::of(&c.field, &strain),
        "formats": formats,
        "solver": c.stats,
        "timings": { "load_s": load_s, "correlation": c.timings, "strain_s": strain_s, "write_s": write_s,
                     "points_per_s": n as f64 / c.timings.total_s.max(1e-12),
                     "threads": rayon::current_num_threads() },
    });
    write_atomic(
        &a.output.join("field.json"),
        serde_json::to_string_pretty(&sidecar)?.as_bytes(),
    )?;
    println!(
        "{} of {} points valid ({:.1} %); correlation {:.3} s ({:.0} points/s, {} threads); wrote {}",
        valid,
        n,
        100.0 * valid as f64 / n.max(1) as f64,
        c.timings.total_s,
        n as f64 / c.timings.total_s.max(1e-12),
        rayon::current_num_threads(),
        a.output.display()
    );
    Ok(true)
}

fn check_scale(px_per_mm: Option<f64>) -> Result<()> {
    if let Some(s) = px_per_mm {
        if !(s > 0.0 && s.is_finite()) {
            bail!("--px-per-mm {s}: expected a positive number");
        }
    }
    Ok(())
}

fn write_outputs(dir: &std::path::Path, o: &Outputs) -> Result<()> {
    for (name, bytes) in render_outputs(o)? {
        write_atomic(&dir.join(&name), &bytes).with_context(|| format!("writing {name}"))?;
    }
    Ok(())
}

fn strain_json(s: &StrainField, px_per_mm: Option<f64>) -> serde_json::Value {
    let counts: serde_json::Map<String, serde_json::Value> = s
        .status_counts()
        .into_iter()
        .map(|(st, k)| (st.name().to_string(), k.into()))
        .collect();
    serde_json::json!({
        "window": s.window, "order": s.order,
        "method": "least-squares polynomial over window x window grid points, derivative at the centre; Green-Lagrange",
        "vsg_px": s.vsg_px, "vsg_mm": px_per_mm.map(|p| s.vsg_px / p), "px_per_mm": px_per_mm,
        "status_counts": counts,
    })
}

fn cmd_strain(a: &StrainCmdArgs) -> Result<bool> {
    let step = match a.step.as_str() {
        "auto" => None,
        s => Some(
            s.parse::<usize>()
                .with_context(|| format!("--step '{s}': expected auto or a number of px"))?,
        ),
    };
    let formats = Format::parse_list(&a.formats)?;
    check_scale(a.px_per_mm)?;
    let text = std::fs::read_to_string(&a.field)
        .with_context(|| format!("reading {}", a.field.display()))?;
    let table =
        parse_field_table(&text, step).with_context(|| format!("parsing {}", a.field.display()))?;
    let strain = compute_strain(&table.field, &a.strain.options(), a.subset)?;
    let reference = match &a.reference {
        Some(p) => Some(read_frame(p, DepthOverride::Auto)?.image),
        None => None,
    };
    create_dir(&a.output)?;
    write_outputs(
        &a.output,
        &Outputs {
            field: &table.field,
            strain: Some(&strain),
            reference: reference.as_ref(),
            px_per_mm: a.px_per_mm,
            formats: &formats,
        },
    )?;
    let json = serde_json::json!({
        "dicurve_version": env!("CARGO_PKG_VERSION"),
        "field": a.field.display().to_string(),
        "grid": table.field.grid,
        "subset_px": a.subset,
        "strain": strain_json(&strain, a.px_per_mm),
        "uncertainty": UncertaintySummary::of(&table.field, &strain),
        "formats": formats,
    });
    write_atomic(
        &a.output.join("strain.json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    let ok = strain.status_counts()[0].1;
    println!(
        "strain at {ok} of {} points (window {}, order {}, VSG {:.0} px); wrote {}",
        strain.status.len(),
        strain.window,
        strain.order,
        strain.vsg_px,
        a.output.display()
    );
    Ok(true)
}

fn cmd_profile(a: &ProfileArgs) -> Result<bool> {
    use dicurve::strain::profile::{line_profile, ProfileComponent};
    check_scale(a.px_per_mm)?;
    let comp: ProfileComponent = a.component.parse()?;
    let text = std::fs::read_to_string(&a.field)
        .with_context(|| format!("reading {}", a.field.display()))?;
    let table =
        parse_field_table(&text, None).with_context(|| format!("parsing {}", a.field.display()))?;
    let values = comp.values(&table.field, &table.strain);
    let prof = line_profile(&table.field.grid, &values, a.from, a.to, a.width)?;
    let mut out = String::from(if a.px_per_mm.is_some() {
        "distance_px,distance_mm,value\n"
    } else {
        "distance_px,value\n"
    });
    for (d, v) in prof {
        let v = if v.is_finite() {
            format!("{v:.8}")
        } else {
            "NaN".into()
        };
        match a.px_per_mm {
            Some(s) => out.push_str(&format!("{d:.3},{:.5},{v}\n", d / s)),
            None => out.push_str(&format!("{d:.3},{v}\n")),
        }
    }
    print!("{out}");
    Ok(true)
}

/// Returns Ok(false) when some image could not be measured (its row carries the error).
fn cmd_curvature(
    images: &[PathBuf],
    px_per_mm: Option<f64>,
    output: Option<&std::path::Path>,
    threshold: Option<f64>,
    root_side: Option<dicurve::curvature::RootSide>,
    overlay: Option<&std::path::Path>,
) -> Result<bool> {
    use dicurve::curvature::{measure_side_view, overlay::overlay_png, CurvatureOptions};
    use dicurve::output::curvature_csv as report;
    if let Some(s) = px_per_mm {
        if !(s > 0.0 && s.is_finite()) {
            bail!("--px-per-mm {s}: expected a positive number");
        }
    }
    if let Some(dir) = overlay {
        create_dir(dir)?;
    }
    let opts = CurvatureOptions {
        threshold,
        root_side,
        ..Default::default()
    };
    let mut csv = format!("{}\n", report::HEADER);
    let mut all_ok = true;
    let mut used = std::collections::HashSet::new();
    for path in images {
        let name = path.display().to_string();
        let stem = path.file_stem().unwrap_or_default().to_string_lossy();
        let mut png = format!("{stem}.overlay.png");
        for k in 2.. {
            if used.insert(png.clone()) {
                break;
            }
            png = format!("{stem}-{k}.overlay.png");
        }
        let result = read_frame(path, DepthOverride::Auto).and_then(|f| {
            let m = measure_side_view(&f.image, &opts)?;
            if let Some(dir) = overlay {
                write_atomic(&dir.join(&png), &overlay_png(&f.image, &m)?)?;
            }
            Ok(m)
        });
        if let Err(e) = &result {
            eprintln!("error: {}", named(&name, e));
            all_ok = false;
        }
        let row = report::csv_row(&name, &result.map_err(|e| e.to_string()), px_per_mm);
        csv.push_str(&row);
        csv.push('\n');
    }
    match output {
        Some(p) => write_atomic(p, csv.as_bytes()).with_context(|| "writing the CSV")?,
        None => print!("{csv}"),
    }
    Ok(all_ok)
}

fn cmd_synth(a: &SynthArgs) -> Result<()> {
    if ![8u8, 14, 16].contains(&a.bits) {
        bail!("--bits {}: expected 8, 14 or 16", a.bits);
    }
    if a.msb && a.bits != 14 {
        bail!("--msb applies to 14-bit output only");
    }
    let format: OutputFormat = a.format.parse()?;
    let speckle = SpeckleParams {
        sigma: a.sigma,
        coverage: a.coverage,
        low: a.low,
        high: a.high,
        seed: a.seed,
        dots: a.dots,
        spots: a.spots,
        spot_sigma: a.spot_sigma,
        spot_peak: a.spot_peak,
        ..Default::default()
    };
    if let Case::Side = a.case {
        if a.dots || a.spots != 0.0 {
            bail!("--dots and --spots apply to the speckle cases, not to --case side");
        }
    } else {
        speckle.validate().with_context(|| {
            "speckle options (--sigma, --coverage, --low, --high, --dots, --spots, \
             --spot-sigma, --spot-peak)"
        })?;
    }
    create_dir(&a.output)?;
    let max_sample = (a.bits == 14 && !a.msb).then_some(16383u16);
    let save = |name: &str, img: &dicurve::image::Image| -> Result<PathBuf> {
        let stored = quantise(img, a.bits, a.msb)?;
        let bytes = dicurve::image::encode(&stored, format, max_sample)?;
        let path = a.output.join(format!("{name}.{}", format.extension()));
        write_atomic(&path, &bytes)?;
        Ok(path)
    };
    let truth = if let Case::Side = a.case {
        let p = SideViewParams {
            width: a.width,
            height: a.height,
            thickness: a.thickness,
            arc_length: a.arc_length,
            curvature: if a.radius == 0.0 { 0.0 } else { 1.0 / a.radius },
            curvature_rate: a.curvature_rate,
            supersample: a.supersample,
            ..Default::default()
        };
        let mut img = render_side_view(&p)?;
        add_noise(&mut img, a.noise, a.seed)?;
        let path = save("side", &img)?;
        println!("wrote {}", path.display());
        serde_json::json!({ "case": "side", "bits": a.bits, "msb_aligned": a.msb, "noise": a.noise,
            "params": p, "truth": p.truth()? })
    } else {
        let (cx, cy) = (0.5 * (a.width as f64 - 1.0), 0.5 * (a.height as f64 - 1.0));
        let shift = [a.shift.0, a.shift.1];
        let deformation = match a.case {
            Case::Translation => Deformation::translation(shift[0], shift[1]),
            Case::Strain => Deformation::uniform_strain(a.strain.0, a.strain.1, shift, [cx, cy]),
            Case::Rotation => Deformation::rotation(a.rotation, shift, [cx, cy]),
            Case::Layer => Deformation::BoundaryLayer {
                band_centre_y: cy,
                band_width: a.band_width,
                e_band: 0.0,
                e_far: a.e_far,
                peak_ratio: a.peak_ratio,
                decay_length: a.decay,
                e_xx: 0.0,
                cx,
            },
            Case::Sine => Deformation::Sinusoid {
                component: Component::V,
                along: Axis::X,
                amplitude: a.amplitude,
                period: a.period,
                phase: 0.0,
            },
            Case::Side => unreachable!("handled above"),
        };
        let case = SpeckleCase {
            width: a.width,
            height: a.height,
            supersample: a.supersample,
            speckle,
            deformation,
            noise: a.noise,
        };
        let t0 = std::time::Instant::now();
        let (reference, deformed) = case.render()?;
        let r = save("ref", &reference)?;
        let d = save("def", &deformed)?;
        println!(
            "wrote {} and {} ({:.2} s)",
            r.display(),
            d.display(),
            t0.elapsed().as_secs_f64()
        );
        let centre = case.deformation.strain(cx, cy);
        let [u, v] = case.deformation.displacement(cx, cy);
        serde_json::json!({ "case": case_name(a.case), "bits": a.bits, "msb_aligned": a.msb,
            "units": "px; strains dimensionless Green-Lagrange; noise fraction of full scale",
            "render": case, "at_centre": { "x": cx, "y": cy, "u": u, "v": v, "strain": centre } })
    };
    let path = a.output.join("truth.json");
    write_atomic(&path, serde_json::to_string_pretty(&truth)?.as_bytes())
        .with_context(|| "writing truth.json")?;
    println!("wrote {}", path.display());
    Ok(())
}

fn case_name(c: Case) -> &'static str {
    match c {
        Case::Translation => "translation",
        Case::Strain => "strain",
        Case::Rotation => "rotation",
        Case::Layer => "layer",
        Case::Sine => "sine",
        Case::Side => "side",
    }
}
