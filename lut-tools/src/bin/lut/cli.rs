//! Command-line arguments and exit codes.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};
use lut_tools::apply::ApplyOptions;
use lut_tools::bake::DEFAULT_SIZE;
use lut_tools::recipe::DEFAULT_INPUT_MAX;
use lut_tools::Interpolation;

/// Exit codes with documented meanings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    Ok = 0,
    /// `lut check` found errors over its thresholds.
    OverThreshold = 1,
    /// Bad usage or bad input (clap also exits 2 on bad arguments).
    BadInput = 2,
}

impl From<Exit> for ExitCode {
    fn from(e: Exit) -> Self {
        ExitCode::from(e as u8)
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum InputEncoding {
    Srgb,
}

fn parse_preset(s: &str) -> Result<String, String> {
    let known: Vec<&str> = lut_tools::recipe::preset_names()
        .into_iter()
        .map(|(name, _)| name)
        .collect();
    if known.contains(&s) {
        Ok(s.to_string())
    } else {
        Err(format!("unknown preset; known: {}", known.join(", ")))
    }
}

fn parse_size(s: &str) -> Result<usize, String> {
    let n: usize = s.parse().map_err(|_| format!("`{s}` is not a size"))?;
    if (2..=lut_tools::lut::MAX_BAKE_SIZE).contains(&n) {
        Ok(n)
    } else {
        Err(format!(
            "{n} is outside 2..={}",
            lut_tools::lut::MAX_BAKE_SIZE
        ))
    }
}

/// Kiln's LUT tool: bake Hable tonemaps and grades into 0–2 sRGB-input 3D LUTs, apply, convert
/// and check them.
#[derive(Debug, Parser)]
#[command(name = "lut", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Bake a preset, a recipe or an ASC CDL into a LUT; OUT's extension picks the format.
    Bake(BakeArgs),
    /// Apply a LUT to an image: EXR, PNG, TIFF or JPEG.
    Apply(ApplyArgs),
    /// Convert a LUT between formats (by extension), optionally resampled to another size.
    Convert(ConvertArgs),
    /// Describe a LUT.
    Info(InfoArgs),
    /// Write the identity lattice as an image strip to grade in an external tool.
    Identity(IdentityArgs),
    /// Measure a LUT's error against a reference LUT or a recipe (.json); exit 1 over thresholds.
    Check(CheckArgs),
    /// Error against run time over sizes × interpolation × lattice spacing.
    Report(ReportArgs),
    /// Time a bake, a .cube parse and an apply to a 1920×1080 image (medians).
    Bench(BenchArgs),
}

#[derive(Debug, Args)]
pub struct BakeArgs {
    /// A tonemap preset (uncharted2-blog, uncharted2-gdc, uncharted4-talk, piecewise-default, …).
    #[arg(long, conflicts_with_all = ["recipe", "cdl"], value_parser = parse_preset)]
    pub preset: Option<String>,
    /// A recipe JSON file.
    #[arg(long, conflicts_with = "cdl")]
    pub recipe: Option<PathBuf>,
    /// An ASC CDL file (.cc, .ccc, .cdl), applied to the input values as they are, over 0–1
    /// (--input-max widens it), with linear output: what OpenColorIO applies for the file.
    #[arg(long)]
    pub cdl: Option<PathBuf>,
    /// Which ColorCorrection of a .ccc or .cdl (its id; default: the first).
    #[arg(long)]
    pub cccid: Option<String>,
    /// Lattice points per axis, 2..=129.
    #[arg(long, default_value_t = DEFAULT_SIZE, value_parser = parse_size)]
    pub size: usize,
    /// Top of the input range (overrides the recipe's domain.max).
    #[arg(long)]
    pub input_max: Option<f64>,
    #[arg(short, long)]
    pub output: PathBuf,
    /// Write EXR strips as half floats.
    #[arg(long)]
    pub half: bool,
    /// .3dl integer bits: 10, 12 or 16 (default), or 32 for floats (which OpenColorIO cannot read).
    #[arg(long = "3dl-bits")]
    pub threedl_bits: Option<u8>,
}

/// How `apply` and `bench` run a LUT over an image.
#[derive(Debug, Args)]
pub struct ApplyFlags {
    #[arg(long, value_enum, default_value_t = Interpolation::Tetrahedral)]
    pub interp: Interpolation,
    /// The image is linear: sRGB-encode it before the lookup.
    #[arg(long, value_enum)]
    pub encode_input: Option<InputEncoding>,
    /// Worker threads; 0 means all cores.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
}

impl ApplyFlags {
    pub fn options(&self) -> ApplyOptions {
        ApplyOptions {
            interpolation: self.interp,
            encode_input_srgb: self.encode_input.is_some(),
            threads: self.threads,
        }
    }
}

#[derive(Debug, Args)]
pub struct ApplyArgs {
    pub lut: PathBuf,
    pub input: PathBuf,
    pub output: PathBuf,
    #[command(flatten)]
    pub apply: ApplyFlags,
}

#[derive(Debug, Args)]
pub struct ConvertArgs {
    pub input: PathBuf,
    pub output: PathBuf,
    /// Resample to this many lattice points per axis, 2..=129 (a shaper is folded in).
    #[arg(long, value_parser = parse_size)]
    pub size: Option<usize>,
    /// How the resampling interpolates the input LUT.
    #[arg(long, value_enum, default_value_t = Interpolation::Tetrahedral)]
    pub interp: Interpolation,
    #[arg(long)]
    pub half: bool,
    #[arg(long = "3dl-bits")]
    pub threedl_bits: Option<u8>,
}

#[derive(Debug, Args)]
pub struct InfoArgs {
    pub lut: PathBuf,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct IdentityArgs {
    #[arg(long, value_parser = parse_size)]
    pub size: usize,
    #[arg(long, default_value_t = DEFAULT_INPUT_MAX)]
    pub input_max: f64,
    #[arg(short, long)]
    pub output: PathBuf,
    #[arg(long)]
    pub half: bool,
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    pub lut: PathBuf,
    /// A LUT file, or the unbaked transform: a recipe (.json) or an ASC CDL (.cc, .ccc, .cdl).
    #[arg(long)]
    pub against: PathBuf,
    /// Which ColorCorrection of a .ccc or .cdl REF (its id; default: the first).
    #[arg(long)]
    pub cccid: Option<String>,
    #[arg(long, default_value_t = 100_000)]
    pub samples: usize,
    /// Fail when the largest ΔE2000 exceeds this.
    #[arg(long)]
    pub max_delta_e: Option<f64>,
    /// Fail when the largest absolute code-value error exceeds this.
    #[arg(long)]
    pub max_abs: Option<f64>,
    #[arg(long)]
    pub json: bool,
    #[arg(long, value_enum, default_value_t = Interpolation::Tetrahedral)]
    pub interp: Interpolation,
    /// Write every sample (input, ours, reference, ΔE) as JSON.
    #[arg(long)]
    pub dump_samples: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct ReportArgs {
    #[arg(long, value_delimiter = ',', default_values_t = lut_tools::report::REPORT_SIZES, value_parser = parse_size)]
    pub sizes: Vec<usize>,
    #[arg(long, default_value = "lut-report")]
    pub out: PathBuf,
}

/// With `--encode-input srgb` the image is linear (values up to the domain's top, decoded) and
/// is sRGB-encoded first, as `lut apply --encode-input srgb` does.
#[derive(Debug, Args)]
pub struct BenchArgs {
    #[arg(long)]
    pub recipe: Option<PathBuf>,
    #[arg(long, default_value_t = DEFAULT_SIZE, value_parser = parse_size)]
    pub size: usize,
    #[command(flatten)]
    pub apply: ApplyFlags,
    #[arg(long)]
    pub json: bool,
    /// Runs per measurement; the median is reported.
    #[arg(long, default_value_t = 7)]
    pub runs: usize,
}
