//! The command line: clap definitions of every command and option, and the parsers of
//! option values (sizes, pairs, shards, ROI).

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use dicurve::correlate::CorrelateOptions;
use dicurve::strain::StrainOptions;
use dicurve::synth::{SideViewParams, SpeckleParams};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "dicurve",
    version,
    about = "Digital image correlation and side-view curvature for dielectric-elastomer actuators"
)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
    /// The largest frame any command decodes or makes, in megapixels (checked from the file's
    /// header before decoding; correlating takes about 60 bytes per pixel).
    #[arg(long, global = true, value_name = "MP",
          default_value_t = dicurve::image::limits::DEFAULT_MAX_MEGAPIXELS)]
    pub(crate) max_megapixels: f64,
}

#[derive(Subcommand)]
pub(crate) enum Command {
    /// Print size, bit depth, intensity statistics, saturation, texture and a view guess per frame.
    Info {
        /// Frames to inspect (TIFF, PNG, PGM/PPM, BMP, JPEG).
        #[arg(required = true)]
        images: Vec<PathBuf>,
        /// Bit depth: auto, N (as-is) or Nmsb (MSB-aligned), e.g. 14msb.
        #[arg(long, default_value = "auto")]
        bit_depth: String,
        /// Subset size for the texture measure (px).
        #[arg(long, default_value_t = CorrelateOptions::DEFAULT.subset)]
        subset: usize,
        /// Print one JSON object per frame instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Render analytic synthetic images with exact ground truth (truth.json).
    Synth(SynthArgs),
    /// Correlate a deformed frame against a reference: displacement field on a grid.
    Correlate(CorrelateArgs),
    /// The noise floor of a setup from still frames of the unloaded specimen: the systematic
    /// (mean) and random (std) parts of u, v and the strains against their predicted σ;
    /// noise.json.
    Noise(NoiseArgs),
    /// Spatial resolution ℓ10 %, noise and MEI of the settings from a star pair (`synth --case
    /// star`), as the DIC Challenge 2.0 reports them; resolution.json, .csv and .svg.
    Resolution(ResolutionArgs),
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
    Curvature(CurvatureArgs),
}

#[derive(clap::Args)]
pub(crate) struct CurvatureArgs {
    /// Side-view frames.
    #[arg(required = true)]
    pub(crate) images: Vec<PathBuf>,
    /// Image scale (px per mm) for the mm columns.
    #[arg(long)]
    pub(crate) px_per_mm: Option<f64>,
    /// Output CSV file (default: stdout).
    #[arg(short, long)]
    pub(crate) output: Option<PathBuf>,
    /// Segmentation threshold, fraction of full scale (default: Otsu).
    #[arg(long)]
    pub(crate) threshold: Option<f64>,
    /// Side of the image holding the clamped end: left, right, top or bottom.
    #[arg(long)]
    pub(crate) root_side: Option<dicurve::curvature::RootSide>,
    /// Directory for one overlay PNG per image (centre line, chord, dome, curvature comb).
    #[arg(long)]
    pub(crate) overlay: Option<PathBuf>,
    /// Directory for one curvature-along-the-arc CSV per image (`STEM.kappa_profile.csv`:
    /// s, x, y, κ(s)).
    #[arg(long)]
    pub(crate) profiles: Option<PathBuf>,
    /// Smoothing length of κ(s): the window of arc length of its local fit (px).
    #[arg(long, default_value_t = dicurve::curvature::DEFAULT_KAPPA_WINDOW_PX)]
    pub(crate) kappa_window: f64,
    /// Stiffener segments as arc lengths from the clamp face in px, `START:END,START:END`; the
    /// mean curvature of each and of the strip between them goes to --segments.
    #[arg(long, requires = "segments", conflicts_with = "stiffeners_mm")]
    pub(crate) stiffeners: Option<String>,
    /// Stiffener segments as for --stiffeners, in mm (needs --px-per-mm).
    #[arg(long, requires_all = ["segments", "px_per_mm"])]
    pub(crate) stiffeners_mm: Option<String>,
    /// Output CSV of the segment means (one row per segment of each image).
    #[arg(long)]
    pub(crate) segments: Option<PathBuf>,
    /// Write the --overlay and --profiles files into non-empty folders that are not dicurve
    /// output folders.
    #[arg(long)]
    pub(crate) force: bool,
}

/// `START:END,START:END` as pairs.
pub(crate) fn parse_spans(s: &str) -> Result<Vec<[f64; 2]>> {
    s.split(',')
        .filter(|t| !t.trim().is_empty())
        .map(|t| {
            let (a, b) = t
                .split_once(':')
                .with_context(|| format!("stiffener '{t}': expected START:END"))?;
            let num = |v: &str| {
                v.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .with_context(|| format!("stiffener '{t}': '{v}' is not a number"))
            };
            Ok([num(a)?, num(b)?])
        })
        .collect()
}

#[derive(clap::Args)]
pub(crate) struct SweepArgs {
    /// Output directory.
    #[arg(short, long, default_value = "sweep")]
    pub(crate) output: PathBuf,
    /// Write into a non-empty folder that is not a dicurve output folder.
    #[arg(long)]
    pub(crate) force: bool,
    /// The reduced grid on 400 x 300 px frames (under a minute) instead of the default
    /// grid on 800 x 600 px frames.
    #[arg(long)]
    pub(crate) quick: bool,
    /// Render the cases from a speckle model fitted to this reference frame (blob size,
    /// coverage, intensities); the frame itself is not warped.
    #[arg(long)]
    pub(crate) like: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    #[arg(long, value_name = "PX,...", value_delimiter = ',',
          help = sweep_help("subsets", "Subset sizes (px, odd, 7..61)"))]
    pub(crate) subsets: Option<Vec<usize>>,
    #[arg(long, value_name = "PX,...", value_delimiter = ',',
          help = sweep_help("steps", "Grid steps (px, 1..1000)"))]
    pub(crate) steps: Option<Vec<usize>>,
    #[arg(long, value_name = "N,...", value_delimiter = ',',
          help = sweep_help("windows", "Strain windows (grid points, odd, 3..15)"))]
    pub(crate) windows: Option<Vec<usize>>,
    #[arg(long, value_name = "N,...", value_delimiter = ',',
          help = sweep_help("orders", "Strain fit orders (1, 2 or 3)"))]
    pub(crate) orders: Option<Vec<usize>>,
    #[arg(long, value_name = "NAME,...", value_delimiter = ',', value_parser = parse_kernel,
          help = sweep_help("kernels", "Interpolation kernels (bilinear, cubic, quintic; as correlate --interp)"))]
    pub(crate) kernels: Option<Vec<dicurve::image::interp::Kernel>>,
    #[arg(long, value_name = "PX,...", value_delimiter = ',', allow_hyphen_values = true,
          help = sweep_help("prefilters", "Gaussian pre-filter σ (px, 0..5; 0 = off)"))]
    pub(crate) prefilters: Option<Vec<f64>>,
    #[arg(long, value_name = "PX,...", value_delimiter = ',', allow_hyphen_values = true,
          help = sweep_help("tolerances", "Convergence tolerances (px, in (0, 1))"))]
    pub(crate) tolerances: Option<Vec<f64>>,
    #[arg(long, value_name = "N,...", value_delimiter = ',',
          help = sweep_help("shape-orders", "Shape-function orders (1 to 4)"))]
    pub(crate) shape_orders: Option<Vec<u8>>,
    #[arg(long, value_name = "PX,...", value_delimiter = ',', allow_hyphen_values = true,
          help = sweep_help("shifts", "Diagonal shifts (s, s) of the bias cases (px, -1..1)"))]
    pub(crate) shifts: Option<Vec<f64>>,
    #[arg(long, value_name = "PX,...", value_delimiter = ',', allow_hyphen_values = true,
          help = sweep_help("periods", "Periods of the sinusoid cases (px, >= 4)"))]
    pub(crate) periods: Option<Vec<f64>>,
    #[arg(long, value_name = "PX", allow_hyphen_values = true,
          help = sweep_help("band-width", "Band width of the boundary-layer case (px, > 0, below the frame height)"))]
    pub(crate) band_width: Option<f64>,
    #[arg(long, value_name = "WxH", value_parser = parse_size,
          help = sweep_help("size", "Frame size (px, 100..10000 a side)"))]
    pub(crate) size: Option<(usize, usize)>,
    #[arg(long, value_name = "N",
          help = sweep_help("rounds", "Interleaved timing rounds (the least time is kept, >= 1)"))]
    pub(crate) rounds: Option<usize>,
    #[arg(long, value_name = "NAME,...", value_delimiter = ',',
          help = sweep_help("cases", "Analytic cases: bias (sub-pixel shifts), noise (0.5 % and 2 % noise), strain (uniform), layer (boundary layer), sine (periods)"))]
    pub(crate) cases: Option<Vec<dicurve::sweep::CaseKind>>,
}

/// Help of a sweep option: `text` and the levels of both presets.
pub(crate) fn sweep_help(option: &str, text: &str) -> String {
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

pub(crate) fn parse_kernel(s: &str) -> std::result::Result<dicurve::image::interp::Kernel, String> {
    s.trim().parse().map_err(|e| format!("'{s}': {e}"))
}

pub(crate) fn parse_size(s: &str) -> std::result::Result<(usize, usize), String> {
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
pub(crate) struct ProgressArgs {
    /// No progress on stderr.
    #[arg(long)]
    pub(crate) quiet: bool,
    /// Progress as one JSON object per line on stderr.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(clap::Args)]
pub(crate) struct ProcessArgs {
    /// The capture folder.
    pub(crate) dir: PathBuf,
    /// Output folder (default DIR/out).
    #[arg(short, long)]
    pub(crate) output: Option<PathBuf>,
    /// Recompute every frame, even when its outputs are up to date, and write into a non-empty
    /// folder that is not a dicurve output folder.
    #[arg(long)]
    pub(crate) force: bool,
    /// The reference front frame (a path inside the capture folder, e.g. front/ref.tif), over
    /// a `reference = true` in capture.toml or a frame at 0 V.
    #[arg(long, value_name = "FILE")]
    pub(crate) reference: Option<PathBuf>,
    /// The image scale (px per mm), over capture.toml's scale_px_per_mm (its source is
    /// recorded as --px-per-mm).
    #[arg(long, value_name = "X")]
    pub(crate) px_per_mm: Option<f64>,
    /// Process only share K of N (1-based), e.g. 2/8; join with `dicurve merge`.
    #[arg(long, value_parser = parse_shard)]
    pub(crate) shard: Option<(usize, usize)>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    #[command(flatten)]
    pub(crate) progress: ProgressArgs,
}

pub(crate) fn parse_shard(s: &str) -> std::result::Result<(usize, usize), String> {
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
pub(crate) struct CorrelateArgs {
    /// Reference (undeformed) frame.
    pub(crate) reference: PathBuf,
    /// Deformed frame.
    pub(crate) deformed: PathBuf,
    /// Output directory (field.csv, field.json and the other exports are written there).
    #[arg(short, long)]
    pub(crate) output: PathBuf,
    /// Write into a non-empty folder that is not a dicurve output folder.
    #[arg(long)]
    pub(crate) force: bool,
    #[command(flatten)]
    pub(crate) dic: DicArgs,
    #[command(flatten)]
    pub(crate) input: InputArgs,
    #[command(flatten)]
    pub(crate) strain: StrainArgs,
    /// Outputs to write: comma-separated csv, npy, vtk, png (the strain and status maps), all,
    /// or default (field.csv; the others on request).
    #[arg(long, default_value = "default")]
    pub(crate) formats: String,
    /// The frame the PNG strain maps are drawn over: reference (at the grid points) or deformed
    /// (at the points' deformed positions).
    #[arg(long, default_value = "reference")]
    pub(crate) maps_on: dicurve::output::export::MapsOn,
    /// Columns of field.csv, comma-separated: `default` (the standard set), `all`, or names
    /// (x_mm, y_mm, u_mm, v_mm with --px-per-mm; ux, uy, vx, vy; e1, e2, angle_deg, max_shear,
    /// eq_strain, rotation_deg; the standard ones), e.g. `default,e1,e2,rotation_deg`.
    #[arg(long)]
    pub(crate) fields: Option<String>,
    /// Image scale (px per mm): VSG in mm and a scale bar on the PNG maps.
    #[arg(long)]
    pub(crate) px_per_mm: Option<f64>,
}

/// The mask, threads and bit depth of `correlate` and `noise`.
#[derive(clap::Args)]
pub(crate) struct InputArgs {
    /// Mask image (same size; pixels brighter than half scale are measured).
    #[arg(long)]
    pub(crate) mask: Option<PathBuf>,
    /// ROI shapes: a TOML file of `[[shapes]]` tables (shape = rectangle, polygon or circle;
    /// mode = add or cut; unit = px or mm; rect, points, centre, radius), applied in order
    /// and combined with --mask.
    #[arg(long)]
    pub(crate) roi_file: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    /// Bit depth of every frame: auto, N or Nmsb.
    #[arg(long, default_value = "auto")]
    pub(crate) bit_depth: String,
}

/// The correlation settings of `correlate` and `noise`.
#[derive(clap::Args)]
pub(crate) struct DicArgs {
    /// Subset side (px, odd, 7..61), or auto: each point's subset the smallest (from 9 px, in
    /// steps of 2 px) whose predicted σ of u and v meets --target-sigma (each point's side in
    /// field.csv, subset_px).
    #[arg(long, value_name = "auto|N", default_value_t = CorrelateOptions::DEFAULT.subset.to_string())]
    pub(crate) subset: String,
    /// Grid step (px).
    #[arg(long, default_value_t = CorrelateOptions::DEFAULT.step)]
    pub(crate) step: usize,
    /// Region of interest X0,Y0,X1,Y1 (px, X1/Y1 exclusive).
    #[arg(long)]
    pub(crate) roi: Option<String>,
    /// Instruction set of the vector kernels: auto (the fastest this CPU runs), avx512, avx2,
    /// neon or scalar. Every variant gives the same numbers; `dicurve info` lists those this
    /// CPU runs.
    #[arg(long, default_value = "auto")]
    pub(crate) simd: String,
    /// Interpolation: cubic or quintic B-spline, or bilinear.
    #[arg(long, default_value = "cubic")]
    pub(crate) interp: String,
    /// Gaussian pre-filter σ applied to both frames (px, 0..5; 0 = off; default 0.7), or auto:
    /// the σ with the least displacement error predicted from the reference frame's spectrum
    /// and noise (recorded in field.json; `dicurve info` prints the suggestion).
    #[arg(long = "prefilter", value_name = "auto|σ")]
    pub(crate) prefilter: Option<String>,
    /// Convergence tolerance: largest move of the subset edge by the last update (px).
    #[arg(long, default_value_t = CorrelateOptions::DEFAULT.tolerance)]
    pub(crate) tolerance: f64,
    /// Fixed minimum ZNCC: points with a lower one are reported invalid. Default: each match
    /// is judged against the residual the frames' estimated noise predicts (at least ZNCC 0.9
    /// is always accepted).
    #[arg(long)]
    pub(crate) min_zncc: Option<f64>,
    /// Share of a subset's pixels that must remain once saturated pixels (either frame) are
    /// left out; below it the point is `saturated`.
    #[arg(long, default_value_t = CorrelateOptions::DEFAULT.min_valid_share)]
    pub(crate) min_valid_share: f64,
    /// Largest predicted σ of u or v (px) of a point reported ok; less precise points are
    /// `no-texture`. With --subset auto, the target σ each point's subset is chosen for
    /// (--target-sigma is the same option).
    #[arg(long, visible_alias = "target-sigma", default_value_t = CorrelateOptions::DEFAULT.max_sigma)]
    pub(crate) max_sigma: f64,
    /// Largest subset side (px, odd) a point's subset may grow to where the --subset square
    /// holds too little texture for --max-sigma (the gaps of a sparse pattern); each point's
    /// side is in field.csv (`subset_px`). Default: 6 × the subset, at most 81; equal to
    /// --subset: no growth.
    #[arg(long)]
    pub(crate) max_subset: Option<usize>,
    /// Shape function order: 1 (affine subsets), 2 (adds second derivatives of the
    /// displacement, for curved fields; about 1.35x the correlation time, BENCHMARKS.md), 3 or
    /// 4 (polynomials of that degree: strongly curved fields and resolution measurements; a
    /// scalar path, several times slower).
    #[arg(long, default_value_t = CorrelateOptions::DEFAULT.shape_order)]
    pub(crate) shape_order: u8,
    /// Fixed texture threshold: subsets whose mean squared gradient in x or y is below it are
    /// `no-texture` ((full scale/px)²). Default: derived from the frames' estimated noise, so
    /// that a subset's predicted displacement σ stays below 0.1 px.
    #[arg(long)]
    pub(crate) min_texture: Option<f64>,
}

impl DicArgs {
    /// The correlation options these arguments give (checked).
    pub(crate) fn options(&self) -> anyhow::Result<CorrelateOptions> {
        let subset = dicurve::correlate::parse_subset(&self.subset)
            .map_err(|e| anyhow::anyhow!("--subset: {e}"))?;
        let base = CorrelateOptions::for_subset(subset, self.max_sigma);
        let opts = CorrelateOptions {
            step: self.step,
            roi: self.roi.as_deref().map(parse_roi).transpose()?,
            kernel: match self.interp.parse::<dicurve::image::interp::Kernel>() {
                Ok(k) => k,
                Err(e) => anyhow::bail!("--interp '{}': {e}", self.interp),
            },
            tolerance: self.tolerance,
            min_zncc: self.min_zncc,
            min_valid_share: self.min_valid_share,
            max_sigma: self.max_sigma,
            max_subset: self.max_subset,
            min_texture: self.min_texture,
            shape_order: self.shape_order,
            prefilter_sigma: match &self.prefilter {
                Some(p) => dicurve::correlate::parse_prefilter(p)
                    .map_err(|e| anyhow::anyhow!("--prefilter: {e}"))?,
                None => CorrelateOptions::DEFAULT.prefilter_sigma,
            },
            simd: match self.simd.as_str() {
                "auto" => None,
                name => match name.parse() {
                    Ok(isa) => Some(isa),
                    Err(e) => anyhow::bail!("--simd '{name}': {e}, or auto"),
                },
            },
            ..base
        };
        opts.validate()?;
        Ok(opts)
    }
}

/// `dicurve noise`: the noise floor from still frames.
#[derive(clap::Args)]
pub(crate) struct NoiseArgs {
    /// Two or more still frames of the unloaded specimen; each is correlated against the first.
    #[arg(required = true, num_args = 2..)]
    pub(crate) frames: Vec<PathBuf>,
    /// Output directory (noise.json).
    #[arg(short, long)]
    pub(crate) output: PathBuf,
    /// Write into a non-empty folder that is not a dicurve output folder.
    #[arg(long)]
    pub(crate) force: bool,
    #[command(flatten)]
    pub(crate) dic: DicArgs,
    #[command(flatten)]
    pub(crate) input: InputArgs,
    #[command(flatten)]
    pub(crate) strain: StrainArgs,
    /// Image scale (px per mm): displacements also in mm.
    #[arg(long)]
    pub(crate) px_per_mm: Option<f64>,
}

/// `dicurve resolution`: ℓ10 %, n and MEI from a star pair.
#[derive(clap::Args)]
pub(crate) struct ResolutionArgs {
    /// Reference frame of the star.
    pub(crate) reference: PathBuf,
    /// Deformed frame of the star.
    pub(crate) deformed: PathBuf,
    /// The star's truth.json (from `synth --case star`) [default: truth.json beside REFERENCE].
    #[arg(long)]
    pub(crate) truth: Option<PathBuf>,
    /// Output directory (resolution.json, resolution.csv, resolution.svg).
    #[arg(short, long)]
    pub(crate) output: PathBuf,
    /// Write into a non-empty folder that is not a dicurve output folder.
    #[arg(long)]
    pub(crate) force: bool,
    #[command(flatten)]
    pub(crate) dic: DicArgs,
    #[command(flatten)]
    pub(crate) input: InputArgs,
    #[command(flatten)]
    pub(crate) strain: StrainArgs,
}

#[derive(clap::Args)]
pub(crate) struct StrainArgs {
    /// Strain window side in grid points (odd, 3..15), or auto: the smallest window whose
    /// median predicted strain σ (each of E_xx, E_yy, E_xy) meets --target-strain-noise
    /// (recorded in field.json; correlate, strain and process).
    #[arg(long, value_name = "auto|N", default_value_t = StrainOptions::DEFAULT.window.to_string())]
    pub(crate) strain_window: String,
    /// The strain noise (dimensionless σ) --strain-window auto chooses the window for.
    #[arg(long, default_value_t = dicurve::strain::window_choice::DEFAULT_TARGET_STRAIN_NOISE)]
    pub(crate) target_strain_noise: f64,
    /// Order of the polynomial fitted over the window (1, 2 or 3).
    #[arg(long, default_value_t = StrainOptions::DEFAULT.order)]
    pub(crate) strain_order: usize,
    /// Strain measure of the exx, eyy, exy columns: green (Green–Lagrange), engineering (Biot,
    /// U − I), log (Hencky, ln U) or almansi (Euler–Almansi, on the deformed axes).
    #[arg(long, default_value = "green")]
    pub(crate) strain_measure: dicurve::strain::StrainMeasure,
}

impl StrainArgs {
    /// The window given, `None` for auto.
    fn window(&self) -> anyhow::Result<Option<usize>> {
        match dicurve::correlate::parse_auto_size(&self.strain_window) {
            Some(w) => Ok(w),
            None => anyhow::bail!(
                "--strain-window '{}': expected auto or an odd number of grid points, 3..15",
                self.strain_window.trim()
            ),
        }
    }

    /// The strain options these arguments give (checked; with `--strain-window auto` the
    /// window is the default until it is chosen, [`StrainArgs::target`]).
    pub(crate) fn options(&self) -> anyhow::Result<StrainOptions> {
        let o = StrainOptions {
            window: self.window()?.unwrap_or(StrainOptions::DEFAULT.window),
            order: self.strain_order,
            measure: self.strain_measure,
        };
        o.validate()?;
        Ok(o)
    }

    /// The target strain noise with `--strain-window auto` (checked), else `None`.
    pub(crate) fn target(&self) -> anyhow::Result<Option<f64>> {
        let t = self.target_strain_noise;
        dicurve::strain::window_choice::check_target(t)
            .map_err(|e| anyhow::anyhow!("--target-strain-noise: {e}"))?;
        Ok(self.window()?.is_none().then_some(t))
    }

    /// [`StrainArgs::options`] for a command that takes a fixed window only.
    pub(crate) fn fixed(&self, command: &str) -> anyhow::Result<StrainOptions> {
        if self.window()?.is_none() {
            anyhow::bail!(
                "--strain-window auto: {command} takes a fixed window (auto is for correlate, strain and process)"
            );
        }
        self.options()
    }
}

#[derive(clap::Args)]
pub(crate) struct StrainCmdArgs {
    /// A field.csv written by `dicurve correlate`.
    pub(crate) field: PathBuf,
    /// Output directory.
    #[arg(short, long)]
    pub(crate) output: PathBuf,
    /// Write into a non-empty folder that is not a dicurve output folder.
    #[arg(long)]
    pub(crate) force: bool,
    #[command(flatten)]
    pub(crate) strain: StrainArgs,
    /// Grid step (px): auto (inferred from the positions) or a number.
    #[arg(long, default_value = "auto")]
    pub(crate) step: String,
    /// Subset size used for the correlation (px; enters the reported VSG only).
    #[arg(long, default_value_t = CorrelateOptions::DEFAULT.subset)]
    pub(crate) subset: usize,
    /// Outputs: comma-separated csv, npy, vtk, png (strain and status maps; needs --reference).
    #[arg(long, default_value = "csv,npy,vtk")]
    pub(crate) formats: String,
    /// Columns of field.csv, comma-separated: `default` (the standard set), `all`, or names
    /// (x_mm, y_mm, u_mm, v_mm with --px-per-mm; ux, uy, vx, vy; e1, e2, angle_deg, max_shear,
    /// eq_strain, rotation_deg; the standard ones), e.g. `default,e1,e2,rotation_deg`.
    #[arg(long)]
    pub(crate) fields: Option<String>,
    /// Reference image for the PNG maps.
    #[arg(long)]
    pub(crate) reference: Option<PathBuf>,
    /// Image scale (px per mm).
    #[arg(long)]
    pub(crate) px_per_mm: Option<f64>,
}

#[derive(clap::Args)]
pub(crate) struct ProfileArgs {
    /// A field.csv written by `dicurve correlate` or `dicurve strain`.
    pub(crate) field: PathBuf,
    /// Start point X0,Y0 (px).
    #[arg(long, value_parser = parse_pair, allow_hyphen_values = true)]
    pub(crate) from: (f64, f64),
    /// End point X1,Y1 (px).
    #[arg(long, value_parser = parse_pair, allow_hyphen_values = true)]
    pub(crate) to: (f64, f64),
    /// Band width across the line over which values are averaged (px).
    #[arg(long, default_value_t = 0.0)]
    pub(crate) width: f64,
    /// Component: u, v, exx, eyy, exy or zncc.
    #[arg(long, default_value = "eyy")]
    pub(crate) component: String,
    /// Image scale (px per mm): adds a distance_mm column.
    #[arg(long)]
    pub(crate) px_per_mm: Option<f64>,
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum Case {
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
    /// DIC Challenge 2.0 star: v = A·cos(2π(y − y_c)/p(x)), p growing linearly across the
    /// width over --periods (default size 2000 x 501); with --star-strain, the strain variant.
    Star,
}

#[derive(clap::Args)]
pub(crate) struct SynthArgs {
    /// What to render.
    #[arg(long, value_enum, default_value = "translation")]
    pub(crate) case: Case,
    /// Output directory.
    #[arg(short, long, default_value = "synth")]
    pub(crate) output: PathBuf,
    /// Write into a non-empty folder that is not a dicurve output folder.
    #[arg(long)]
    pub(crate) force: bool,
    /// Frame width (px) [default: 1624; 2000 for --case star].
    #[arg(long)]
    pub(crate) width: Option<usize>,
    /// Frame height (px) [default: 1224; 501 for --case star].
    #[arg(long)]
    pub(crate) height: Option<usize>,
    /// Supersampling per axis (each pixel is the mean of N x N exact samples).
    #[arg(long, default_value_t = 4)]
    pub(crate) supersample: usize,
    /// Gaussian noise σ as a fraction of full scale, independent per image.
    #[arg(long, default_value_t = 0.0)]
    pub(crate) noise: f64,
    /// Output bit depth (8, 14 or 16).
    #[arg(long, default_value_t = 14)]
    pub(crate) bits: u8,
    /// Store codes MSB-aligned in 16-bit words (14-bit data x 4).
    #[arg(long)]
    pub(crate) msb: bool,
    /// Output container.
    #[arg(long, default_value = "tiff")]
    pub(crate) format: String,
    /// Random seed of the speckle pattern and noise.
    #[arg(long, default_value_t = SpeckleParams::default().seed)]
    pub(crate) seed: u64,
    /// Mean speckle blob σ (px).
    #[arg(long, default_value_t = SpeckleParams::default().sigma)]
    pub(crate) sigma: f64,
    /// Mean optical density of the speckle (sets the blob count); with --dots the area
    /// fraction covered by dots (0 < coverage < 1).
    #[arg(long, default_value_t = SpeckleParams::default().coverage)]
    pub(crate) coverage: f64,
    /// Speckle intensity where there is no blob (fraction of full scale): the background.
    #[arg(long, default_value_t = SpeckleParams::default().low, allow_hyphen_values = true)]
    pub(crate) low: f64,
    /// Intensity under dense blobs; the dot intensity with --dots (below --low: dark dots).
    #[arg(long, default_value_t = SpeckleParams::default().high, allow_hyphen_values = true)]
    pub(crate) high: f64,
    /// Sparse flat-topped dots (sprayed pattern) on a flat background instead of dense speckle.
    #[arg(long)]
    pub(crate) dots: bool,
    /// Bright saturating spots on the surface: the area fraction of saturated pixels (0 = none).
    #[arg(long, default_value_t = SpeckleParams::default().spots, allow_hyphen_values = true)]
    pub(crate) spots: f64,
    /// Spot σ (px).
    #[arg(long, default_value_t = SpeckleParams::default().spot_sigma, allow_hyphen_values = true)]
    pub(crate) spot_sigma: f64,
    /// Spot peak as a fraction of full scale (> 1; 2 = twice full scale).
    #[arg(long, default_value_t = SpeckleParams::default().spot_peak, allow_hyphen_values = true)]
    pub(crate) spot_peak: f64,
    /// Displacement U,V (px).
    #[arg(long, value_parser = parse_pair, default_value = "0.5,0.25", allow_hyphen_values = true)]
    pub(crate) shift: (f64, f64),
    /// Displacement gradients u_x,v_y of the strain case.
    #[arg(long, value_parser = parse_pair, default_value = "0.004,0.012", allow_hyphen_values = true)]
    pub(crate) strain: (f64, f64),
    /// Rotation angle (degrees) of the rotation case.
    #[arg(long, default_value_t = 2.0, allow_hyphen_values = true)]
    pub(crate) rotation: f64,
    /// Boundary layer: band width (px).
    #[arg(long, default_value_t = 165.0)]
    pub(crate) band_width: f64,
    /// Boundary layer: far-field E_yy.
    #[arg(long, default_value_t = 0.01)]
    pub(crate) e_far: f64,
    /// Boundary layer: peak-to-far ratio k.
    #[arg(long, default_value_t = 3.0)]
    pub(crate) peak_ratio: f64,
    /// Boundary layer: decay length δ (px).
    #[arg(long, default_value_t = 55.0)]
    pub(crate) decay: f64,
    /// Sine: period (px) and amplitude (px); the star's amplitude too.
    #[arg(long, default_value_t = 100.0)]
    pub(crate) period: f64,
    #[arg(long, default_value_t = 0.5)]
    pub(crate) amplitude: f64,
    /// Star: the period (px) at the left and at the right edge.
    #[arg(long, value_parser = parse_pair, default_value = "10,150")]
    pub(crate) periods: (f64, f64),
    /// Star: the strain variant, v = (ε·p/2π)·sin(2π(y − y_c)/p), with this ε on the centre
    /// line (e.g. 0.05) instead of the displacement amplitude.
    #[arg(long)]
    pub(crate) star_strain: Option<f64>,
    /// Side view: signed radius of curvature (px; positive bows toward the top; 0 = flat).
    #[arg(long, default_value_t = 2000.0, allow_hyphen_values = true)]
    pub(crate) radius: f64,
    /// Side view: curvature rate dκ/ds (1/px²) for a non-circular (clothoid) strip.
    #[arg(long, default_value_t = SideViewParams::default().curvature_rate, allow_hyphen_values = true)]
    pub(crate) curvature_rate: f64,
    /// Side view: strip thickness and arc length (px).
    #[arg(long, default_value_t = SideViewParams::default().thickness)]
    pub(crate) thickness: f64,
    #[arg(long, default_value_t = SideViewParams::default().arc_length)]
    pub(crate) arc_length: f64,
    /// Side view: piecewise-linear curvature from the root instead of --radius, as
    /// `LENGTH:KAPPA` or `LENGTH:KAPPA_START:KAPPA_END` pieces (px, 1/px), comma-separated; the
    /// lengths add up to the arc length (e.g. stiffeners: `250:0.002,200:0,300:0.003,...`).
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) pieces: Option<String>,
    /// A capture folder instead of a pair: N front frames of one pattern at voltages ramped
    /// from 0 to --max-kv, the case's deformation scaled by (V/V_max)² (not --case side or
    /// star), with capture.toml and truth.json.
    #[arg(long, value_name = "N")]
    pub(crate) frames: Option<usize>,
    /// With --frames: the voltage of the last frame (kV).
    #[arg(long, default_value_t = dicurve::synth_capture::DEFAULT_MAX_KV)]
    pub(crate) max_kv: f64,
    /// With --frames: a side view at every loaded voltage too, bent to --radius at --max-kv
    /// and to a curvature growing with the voltage squared below it.
    #[arg(long)]
    pub(crate) side_views: bool,
}

/// `LENGTH:KAPPA[:KAPPA_END],...` as curvature pieces.
pub(crate) fn parse_pieces(s: &str) -> Result<Vec<dicurve::synth::KappaPiece>> {
    s.split(',')
        .filter(|t| !t.trim().is_empty())
        .map(|t| {
            let v: Vec<f64> = t
                .split(':')
                .map(|x| x.trim().parse::<f64>())
                .collect::<std::result::Result<_, _>>()
                .with_context(|| format!("--pieces '{t}': expected numbers"))?;
            match v.as_slice() {
                [l, k] => Ok(dicurve::synth::KappaPiece {
                    length: *l,
                    kappa_start: *k,
                    kappa_end: *k,
                }),
                [l, k0, k1] => Ok(dicurve::synth::KappaPiece {
                    length: *l,
                    kappa_start: *k0,
                    kappa_end: *k1,
                }),
                _ => bail!("--pieces '{t}': expected LENGTH:KAPPA or LENGTH:KAPPA_START:KAPPA_END"),
            }
        })
        .collect()
}

pub(crate) fn parse_pair(s: &str) -> std::result::Result<(f64, f64), String> {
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

pub(crate) fn parse_roi(s: &str) -> Result<dicurve::correlate::Roi> {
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
