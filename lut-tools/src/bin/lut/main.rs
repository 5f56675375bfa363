//! `lut`: bake, apply, convert, inspect and check 3D LUTs.
//!
//! Exit codes: 0 success, 1 `check` over its thresholds, 2 bad usage or bad input.

mod cli;

use std::io::IsTerminal;
use std::path::Path;
use std::process::ExitCode;

use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use lut_tools::apply::{apply_pixels, resample};
use lut_tools::bake::bake;
use lut_tools::check::{check, sample_domain, CheckReport, Reference};
use lut_tools::formats::{self, Format, WriteOptions};
use lut_tools::image_io;
use lut_tools::lut::Lut;
use lut_tools::recipe::Recipe;
use lut_tools::{bench, report, Error, Result, Sampler};

use cli::{
    ApplyArgs, BakeArgs, BenchArgs, CheckArgs, Cli, Command, ConvertArgs, Exit, IdentityArgs,
    InfoArgs, ReportArgs,
};

/// `println!` for the program's output: a reader that has gone (`lut info x.cube | head -1`)
/// ends the program quietly instead of panicking; any other write error is reported.
macro_rules! outln {
    ($($arg:tt)*) => {
        write_stdout(&format!("{}\n", format_args!($($arg)*)))?
    };
}

fn write_stdout(text: &str) -> Result<()> {
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => std::process::exit(0),
        result => result.map_err(|e| Error::io(Path::new("<stdout>"), e)),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli.command) {
        Ok(exit) => exit.into(),
        Err(e) => {
            eprintln!("lut: error: {}", with_flags(&e));
            Exit::BadInput.into()
        }
    }
}

/// What the library's messages suggest setting, by field, and the flag that sets it here.
/// The library names fields, not flags: its messages also reach the server's HTTP bodies.
const FIELD_FLAGS: [(&str, &str); 2] = [("to size ", "--size"), ("domain.max ", "--input-max")];

/// The error's message, with the flag after each suggestion of a field: "convert it to size
/// 25 or 36 (--size)".
fn with_flags(e: &Error) -> String {
    let mut message = e.to_string();
    for (field, flag) in FIELD_FLAGS {
        let Some(at) = message.find(field) else {
            continue;
        };
        // The suggestion runs to the end of the message or to a closing parenthesis.
        let end = message[at..].find(')').map_or(message.len(), |i| at + i);
        message.insert_str(end, &format!(" ({flag})"));
    }
    message
}

fn progress_bar(len: u64, what: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template("{msg} {bar:40} {pos}/{len} {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_message(what.to_string());
    bar
}

fn load_recipe(path: &Path) -> Result<Recipe> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    Recipe::from_json(&text, &path.display().to_string())
}

/// The extensions of ASC CDL files, which `check --against` takes as the unbaked transform.
const CDL_EXTENSIONS: [&str; 3] = ["cc", "ccc", "cdl"];

/// The ColorCorrection `id` (the first when `None`) of an ASC CDL file, as a recipe.
fn load_cdl(path: &Path, id: Option<&str>) -> Result<Recipe> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    lut_tools::recipe::asc_cdl::read(&text, id)
        .map_err(|e| e.in_source(&path.display().to_string()))
}

fn write_options(half: bool, threedl_bits: Option<u8>) -> Result<WriteOptions> {
    let threedl_depth = match threedl_bits {
        None => formats::ThreeDlDepth::default(),
        Some(32) => formats::ThreeDlDepth::Float,
        Some(bits @ (10 | 12 | 16)) => formats::ThreeDlDepth::Integer(bits),
        Some(other) => {
            return Err(Error::Usage(format!(
                "--3dl-bits {other}: use 10, 12 or 16 (integer) or 32 (float)"
            )))
        }
    };
    Ok(WriteOptions {
        exr_half: half,
        threedl_depth,
    })
}

fn run(command: Command) -> Result<Exit> {
    match command {
        Command::Bake(args) => bake_lut(args),
        Command::Apply(args) => apply_lut(args),
        Command::Convert(args) => convert(args),
        Command::Info(args) => describe(args),
        Command::Identity(args) => identity(args),
        Command::Check(args) => check_lut(args),
        Command::Report(args) => write_report(args),
        Command::Bench(args) => time_bench(args),
    }
}

fn bake_lut(args: BakeArgs) -> Result<Exit> {
    if args.cccid.is_some() && args.cdl.is_none() {
        return Err(Error::Usage(
            "--cccid picks a correction of a --cdl file".into(),
        ));
    }
    let mut recipe = match (args.preset, args.recipe, args.cdl) {
        (Some(name), None, None) => Recipe::from_preset(&name),
        (None, Some(path), None) => load_recipe(&path)?,
        (None, None, Some(path)) => load_cdl(&path, args.cccid.as_deref())?,
        _ => {
            return Err(Error::Usage(
                "give exactly one of --preset, --recipe or --cdl".into(),
            ))
        }
    };
    if let Some(max) = args.input_max {
        recipe.domain.max = max;
    }
    let format = Format::from_path(&args.output)?;
    let baked = bake(&recipe, args.size)?;
    for warning in &baked.warnings {
        eprintln!("lut: warning: {warning}");
    }
    let bytes = format.write(&baked.lut, write_options(args.half, args.threedl_bits)?)?;
    lut_tools::atomic::write(&args.output, &bytes)?;
    Ok(Exit::Ok)
}

fn apply_lut(args: ApplyArgs) -> Result<Exit> {
    let lut = formats::read_file(&args.lut)?;
    let mut image = image_io::read_image(&args.input)?;
    let bar = progress_bar(image.height as u64, "apply");
    apply_pixels(
        &lut,
        &mut image.pixels,
        image.width,
        args.apply.options(),
        &|rows| bar.inc(rows as u64),
    )?;
    bar.finish_and_clear();
    image_io::write_image(&args.output, &image)?;
    Ok(Exit::Ok)
}

fn convert(args: ConvertArgs) -> Result<Exit> {
    let mut lut = formats::read_file(&args.input)?;
    if let Some(size) = args.size {
        lut = resample(&lut, size, args.interp)?;
    }
    let options = write_options(args.half, args.threedl_bits)?;
    formats::write_file(&lut, &args.output, options)?;
    Ok(Exit::Ok)
}

fn describe(args: InfoArgs) -> Result<Exit> {
    let path = &args.lut;
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let format = formats::format_of(path, &bytes)?;
    let value = info(&format.read(&bytes, &path.display().to_string())?, format);
    if args.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&value).unwrap_or_default()
        );
    } else {
        print_info(&value)?;
    }
    Ok(Exit::Ok)
}

fn identity(args: IdentityArgs) -> Result<Exit> {
    // `args.size` is already within 2..=MAX_BAKE_SIZE: its parser checks.
    let format = Format::from_path(&args.output)?;
    let lut = format.grading_identity(args.size, args.input_max as f32)?;
    let bytes = format.write(&lut, write_options(args.half, None)?)?;
    lut_tools::atomic::write(&args.output, &bytes)?;
    Ok(Exit::Ok)
}

fn check_lut(args: CheckArgs) -> Result<Exit> {
    let ours = formats::read_file(&args.lut)?;
    let ext = args
        .against
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if args.cccid.is_some() && !CDL_EXTENSIONS.contains(&ext.as_str()) {
        return Err(Error::Usage(
            "--cccid picks a correction of a .cc, .ccc or .cdl REF".into(),
        ));
    }
    let reference_lut;
    let compiled;
    let reference = if ext == "json" {
        compiled = load_recipe(&args.against)?.compile()?;
        Reference::Recipe(&compiled)
    } else if CDL_EXTENSIONS.contains(&ext.as_str()) {
        compiled = load_cdl(&args.against, args.cccid.as_deref())?.compile()?;
        Reference::Recipe(&compiled)
    } else {
        reference_lut = formats::read_file(&args.against)?;
        Reference::Lut(Sampler::new(&reference_lut, args.interp))
    };
    let (lo, hi) = ours.input_domain();
    let inputs = sample_domain(lo, hi, args.samples, 2016);
    let keep = args.dump_samples.is_some();
    let (result, kept) = check(&ours, &reference, &inputs, args.interp, keep);
    if let Some(path) = &args.dump_samples {
        let text =
            serde_json::to_string(&serde_json::json!({ "samples": kept })).unwrap_or_default();
        lut_tools::atomic::write(path, text.as_bytes())?;
    }
    let over_de = args
        .max_delta_e
        .is_some_and(|t| result.delta_e_2000.max > t);
    let over_abs = args.max_abs.is_some_and(|t| result.abs.max > t);
    let pass = !(over_de || over_abs);
    if args.json {
        let mut value = serde_json::to_value(&result).unwrap_or_default();
        value["pass"] = pass.into();
        outln!(
            "{}",
            serde_json::to_string_pretty(&value).unwrap_or_default()
        );
    } else {
        print_check(&result, pass)?;
    }
    Ok(if pass { Exit::Ok } else { Exit::OverThreshold })
}

fn print_check(result: &CheckReport, pass: bool) -> Result<()> {
    outln!(
        "{} samples, {} interpolation",
        result.samples,
        result.interpolation
    );
    outln!(
        "abs code value  max {:.3e}  mean {:.3e}  p99 {:.3e}",
        result.abs.max,
        result.abs.mean,
        result.abs.p99
    );
    outln!(
        "ΔE2000          max {:.4}  mean {:.4}  p99 {:.4}",
        result.delta_e_2000.max,
        result.delta_e_2000.mean,
        result.delta_e_2000.p99
    );
    outln!(
        "ΔE ITP          max {:.4}  mean {:.4}  p99 {:.4}",
        result.delta_e_itp.max,
        result.delta_e_itp.mean,
        result.delta_e_itp.p99
    );
    outln!("worst input     {:?}", result.worst_input);
    outln!("{}", if pass { "PASS" } else { "FAIL: over threshold" });
    Ok(())
}

fn write_report(args: ReportArgs) -> Result<Exit> {
    let recipe = report::example_recipe()?;
    let total = (args.sizes.len() * 4) as u64;
    let bar = progress_bar(total, "report");
    let result = report::run(&recipe, &args.sizes, &|done, _| {
        bar.set_position(done as u64)
    })?;
    bar.finish_and_clear();
    report::write(&result, &args.out)?;
    write_stdout(&report::markdown(&result))?;
    eprintln!(
        "wrote {}/report.json, report.md, report.svg",
        args.out.display()
    );
    Ok(Exit::Ok)
}

fn time_bench(args: BenchArgs) -> Result<Exit> {
    let recipe = match &args.recipe {
        Some(path) => load_recipe(path)?,
        None => Recipe::from_preset("uncharted2-blog"),
    };
    let result = bench::run(&recipe, args.size, args.apply.options(), args.runs)?;
    if args.json {
        outln!("{}", serde_json::to_string(&result).unwrap_or_default());
    } else {
        outln!(
            "{}³ {}, {} threads: bake {:.2} ms, parse .cube {:.2} ms, apply {:.1} Mpix/s (1920×1080; one thread only reading and writing it: {:.1} Mpix/s)",
            result.size, result.interpolation, result.threads, result.bake_ms, result.parse_ms, result.apply_mpix_s, result.memory_floor_mpix_s
        );
    }
    Ok(Exit::Ok)
}

fn info(lut: &Lut, format: Format) -> serde_json::Value {
    let data = lut.cube.data();
    let out_min = [0, 1, 2].map(|c| data.iter().map(|v| v[c]).fold(f32::INFINITY, f32::min));
    let out_max = [0, 1, 2].map(|c| data.iter().map(|v| v[c]).fold(f32::NEG_INFINITY, f32::max));
    let (lo, hi) = lut.input_domain();
    serde_json::json!({
        "format": format.name(),
        "title": lut.title,
        "size": lut.cube.size(),
        "domain": {"min": lo, "max": hi},
        "cube_domain": {"min": lut.cube.domain_min, "max": lut.cube.domain_max},
        "shaper_size": lut.shaper.as_ref().map(|s| s.size()),
        "one_dimensional": lut.as_one_dimensional().is_some(),
        "output_range": {"min": out_min, "max": out_max},
    })
}

fn print_info(v: &serde_json::Value) -> Result<()> {
    outln!("format        {}", v["format"].as_str().unwrap_or(""));
    if let Some(title) = v["title"].as_str() {
        outln!("title         {title}");
    }
    if v["one_dimensional"].as_bool() == Some(true) {
        outln!("size          1D, {} entries", v["shaper_size"]);
    } else {
        outln!("size          {}³", v["size"]);
    }
    outln!(
        "input domain  {} – {}",
        v["domain"]["min"],
        v["domain"]["max"]
    );
    if !v["shaper_size"].is_null() && v["one_dimensional"].as_bool() != Some(true) {
        outln!("1D shaper     {} entries", v["shaper_size"]);
    }
    outln!(
        "output range  {} – {}",
        v["output_range"]["min"],
        v["output_range"]["max"]
    );
    Ok(())
}
