//! Command-line arguments and exit codes.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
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
    Bake {
        /// A tonemap preset (uncharted2-blog, uncharted2-gdc, uncharted4-talk, piecewise-default, …).
        #[arg(long, conflicts_with_all = ["recipe", "cdl"], value_parser = parse_preset)]
        preset: Option<String>,
        /// A recipe JSON file.
        #[arg(long, conflicts_with = "cdl")]
        recipe: Option<PathBuf>,
        /// An ASC CDL file (.cc, .ccc, .cdl), applied to the input values as they are, over 0–1
        /// (--input-max widens it), with linear output: what OpenColorIO applies for the file.
        #[arg(long)]
        cdl: Option<PathBuf>,
        /// Which ColorCorrection of a .ccc or .cdl (its id; default: the first).
        #[arg(long)]
        cccid: Option<String>,
        /// Lattice points per axis, 2..=129.
        #[arg(long, default_value_t = DEFAULT_SIZE, value_parser = parse_size)]
        size: usize,
        /// Top of the input range (overrides the recipe's domain.max).
        #[arg(long)]
        input_max: Option<f64>,
        #[arg(short, long)]
        output: PathBuf,
        /// Write EXR strips as half floats.
        #[arg(long)]
        half: bool,
        /// .3dl integer bits: 10, 12 or 16 (default), or 32 for floats (which OpenColorIO cannot read).
        #[arg(long = "3dl-bits")]
        threedl_bits: Option<u8>,
    },
    /// Apply a LUT to an EXR or PNG image.
    Apply {
        lut: PathBuf,
        input: PathBuf,
        output: PathBuf,
        #[arg(long, value_enum, default_value_t = Interpolation::Tetrahedral)]
        interp: Interpolation,
        /// The image is linear: sRGB-encode it before the lookup.
        #[arg(long, value_enum)]
        encode_input: Option<InputEncoding>,
        /// Worker threads; 0 means all cores.
        #[arg(long, default_value_t = 0)]
        threads: usize,
    },
    /// Convert a LUT between formats (by extension), optionally resampled to another size.
    Convert {
        input: PathBuf,
        output: PathBuf,
        /// Resample to this many lattice points per axis, 2..=129 (a shaper is folded in).
        #[arg(long, value_parser = parse_size)]
        size: Option<usize>,
        /// How the resampling interpolates the input LUT.
        #[arg(long, value_enum, default_value_t = Interpolation::Tetrahedral)]
        interp: Interpolation,
        #[arg(long)]
        half: bool,
        #[arg(long = "3dl-bits")]
        threedl_bits: Option<u8>,
    },
    /// Describe a LUT.
    Info {
        lut: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Write the identity lattice as an image strip to grade in an external tool.
    Identity {
        #[arg(long, value_parser = parse_size)]
        size: usize,
        #[arg(long, default_value_t = DEFAULT_INPUT_MAX)]
        input_max: f64,
        #[arg(short, long)]
        output: PathBuf,
        #[arg(long)]
        half: bool,
    },
    /// Measure a LUT's error against a reference LUT or a recipe (.json); exit 1 over thresholds.
    Check {
        lut: PathBuf,
        /// A LUT file, or the unbaked transform: a recipe (.json) or an ASC CDL (.cc, .ccc, .cdl).
        #[arg(long)]
        against: PathBuf,
        /// Which ColorCorrection of a .ccc or .cdl REF (its id; default: the first).
        #[arg(long)]
        cccid: Option<String>,
        #[arg(long, default_value_t = 100_000)]
        samples: usize,
        /// Fail when the largest ΔE2000 exceeds this.
        #[arg(long)]
        max_delta_e: Option<f64>,
        /// Fail when the largest absolute code-value error exceeds this.
        #[arg(long)]
        max_abs: Option<f64>,
        #[arg(long)]
        json: bool,
        #[arg(long, value_enum, default_value_t = Interpolation::Tetrahedral)]
        interp: Interpolation,
        /// Write every sample (input, ours, reference, ΔE) as JSON.
        #[arg(long)]
        dump_samples: Option<PathBuf>,
    },
    /// Error against run time over sizes × interpolation × lattice spacing.
    Report {
        #[arg(long, value_delimiter = ',', default_values_t = lut_tools::report::REPORT_SIZES, value_parser = parse_size)]
        sizes: Vec<usize>,
        #[arg(long, default_value = "lut-report")]
        out: PathBuf,
    },
    /// Time a bake, a .cube parse and an apply to a 1920×1080 image (medians).
    Bench {
        #[arg(long)]
        recipe: Option<PathBuf>,
        #[arg(long, default_value_t = DEFAULT_SIZE, value_parser = parse_size)]
        size: usize,
        #[arg(long, value_enum, default_value_t = Interpolation::Tetrahedral)]
        interp: Interpolation,
        /// Apply to a linear image (values up to the domain's top, decoded), sRGB-encoding it
        /// first as `lut apply --encode-input srgb` does.
        #[arg(long, value_enum)]
        encode_input: Option<InputEncoding>,
        #[arg(long, default_value_t = 0)]
        threads: usize,
        #[arg(long)]
        json: bool,
        /// Runs per measurement; the median is reported.
        #[arg(long, default_value_t = 7)]
        runs: usize,
    },
}
