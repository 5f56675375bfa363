//! `lut`: bake, apply, convert, inspect and check 3D LUTs.
//!
//! Exit codes: 0 success, 1 `check` over its thresholds, 2 bad usage or bad input.

mod cli;

use std::io::IsTerminal;
use std::path::Path;
use std::process::ExitCode;

use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use lut_tools::apply::{apply_pixels, resample, ApplyOptions};
use lut_tools::bake::bake;
use lut_tools::check::{check, sample_domain, Reference};
use lut_tools::formats::{self, Format, WriteOptions};
use lut_tools::image_io;
use lut_tools::lut::Lut;
use lut_tools::recipe::Recipe;
use lut_tools::{bench, report, Error, Result, Sampler};

use cli::{Cli, Command, Exit};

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
            eprintln!("lut: error: {e}");
            Exit::BadInput.into()
        }
    }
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
        Command::Bake {
            preset,
            recipe,
            cdl,
            cccid,
            size,
            input_max,
            output,
            half,
            threedl_bits,
        } => {
            if cccid.is_some() && cdl.is_none() {
                return Err(Error::Usage(
                    "--cccid picks a correction of a --cdl file".into(),
                ));
            }
            let mut recipe = match (preset, recipe, cdl) {
                (Some(name), None, None) => Recipe::from_preset(&name),
                (None, Some(path), None) => load_recipe(&path)?,
                (None, None, Some(path)) => load_cdl(&path, cccid.as_deref())?,
                _ => {
                    return Err(Error::Usage(
                        "give exactly one of --preset, --recipe or --cdl".into(),
                    ))
                }
            };
            if let Some(max) = input_max {
                recipe.domain.max = max;
            }
            let format = Format::from_path(&output)?;
            let baked = bake(&recipe, size)?;
            for warning in &baked.warnings {
                eprintln!("lut: warning: {warning}");
            }
            let bytes = format.write(&baked.lut, write_options(half, threedl_bits)?)?;
            lut_tools::atomic::write(&output, &bytes)?;
        }
        Command::Apply {
            lut,
            input,
            output,
            interp,
            encode_input,
            threads,
        } => {
            let lut = formats::read_file(&lut)?;
            let mut image = image_io::read_image(&input)?;
            let bar = progress_bar(image.height as u64, "apply");
            let options = ApplyOptions {
                interpolation: interp,
                encode_input_srgb: encode_input.is_some(),
                threads,
            };
            apply_pixels(&lut, &mut image.pixels, image.width, options, &|rows| {
                bar.inc(rows as u64)
            })?;
            bar.finish_and_clear();
            image_io::write_image(&output, &image)?;
        }
        Command::Convert {
            input,
            output,
            size,
            interp,
            half,
            threedl_bits,
        } => {
            let mut lut = formats::read_file(&input)?;
            if let Some(size) = size {
                lut = resample(&lut, size, interp)?;
            }
            formats::write_file(&lut, &output, write_options(half, threedl_bits)?)?;
        }
        Command::Info { lut, json } => {
            let bytes = std::fs::read(&lut).map_err(|e| Error::io(&lut, e))?;
            let format = formats::format_of(&lut, &bytes)?;
            let value = info(&format.read(&bytes, &lut.display().to_string())?, format);
            if json {
                outln!(
                    "{}",
                    serde_json::to_string_pretty(&value).unwrap_or_default()
                );
            } else {
                print_info(&value)?;
            }
        }
        Command::Identity {
            size,
            input_max,
            output,
            half,
        } => {
            if !(2..=lut_tools::lut::MAX_BAKE_SIZE).contains(&size) {
                return Err(Error::Usage(format!(
                    "--size {size} is outside 2..={}",
                    lut_tools::lut::MAX_BAKE_SIZE
                )));
            }
            let format = Format::from_path(&output)?;
            let lut = format.grading_identity(size, input_max as f32)?;
            let bytes = format.write(&lut, write_options(half, None)?)?;
            lut_tools::atomic::write(&output, &bytes)?;
        }
        Command::Check {
            lut,
            against,
            cccid,
            samples,
            max_delta_e,
            max_abs,
            json,
            interp,
            dump_samples,
        } => {
            let ours = formats::read_file(&lut)?;
            let ext = against
                .extension()
                .and_then(|e| e.to_str())
                .unwrap_or("")
                .to_ascii_lowercase();
            if cccid.is_some() && !CDL_EXTENSIONS.contains(&ext.as_str()) {
                return Err(Error::Usage(
                    "--cccid picks a correction of a .cc, .ccc or .cdl REF".into(),
                ));
            }
            let reference_lut;
            let compiled;
            let reference = if ext == "json" {
                compiled = load_recipe(&against)?.compile()?;
                Reference::Recipe(&compiled)
            } else if CDL_EXTENSIONS.contains(&ext.as_str()) {
                compiled = load_cdl(&against, cccid.as_deref())?.compile()?;
                Reference::Recipe(&compiled)
            } else {
                reference_lut = formats::read_file(&against)?;
                Reference::Lut(Sampler::new(&reference_lut, interp))
            };
            let (lo, hi) = ours.input_domain();
            let inputs = sample_domain(lo, hi, samples, 2016);
            let (result, kept) = check(&ours, &reference, &inputs, interp, dump_samples.is_some());
            if let Some(path) = dump_samples {
                let text = serde_json::to_string(&serde_json::json!({ "samples": kept }))
                    .unwrap_or_default();
                lut_tools::atomic::write(&path, text.as_bytes())?;
            }
            let over_de = max_delta_e.is_some_and(|t| result.delta_e_2000.max > t);
            let over_abs = max_abs.is_some_and(|t| result.abs.max > t);
            let pass = !(over_de || over_abs);
            if json {
                let mut value = serde_json::to_value(&result).unwrap_or_default();
                value["pass"] = pass.into();
                outln!(
                    "{}",
                    serde_json::to_string_pretty(&value).unwrap_or_default()
                );
            } else {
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
            }
            if !pass {
                return Ok(Exit::OverThreshold);
            }
        }
        Command::Report { sizes, out } => {
            let recipe = report::example_recipe()?;
            let total = (sizes.len() * 4) as u64;
            let bar = progress_bar(total, "report");
            let result = report::run(&recipe, &sizes, &|done, _| bar.set_position(done as u64))?;
            bar.finish_and_clear();
            report::write(&result, &out)?;
            write_stdout(&report::markdown(&result))?;
            eprintln!("wrote {}/report.json, report.md, report.svg", out.display());
        }
        Command::Bench {
            recipe,
            size,
            interp,
            encode_input,
            threads,
            json,
            runs,
        } => {
            let recipe = match recipe {
                Some(path) => load_recipe(&path)?,
                None => Recipe::from_preset("uncharted2-blog"),
            };
            let options = ApplyOptions {
                interpolation: interp,
                encode_input_srgb: encode_input.is_some(),
                threads,
            };
            let result = bench::run(&recipe, size, options, runs)?;
            if json {
                outln!("{}", serde_json::to_string(&result).unwrap_or_default());
            } else {
                outln!(
                    "{}³ {}, {} threads: bake {:.2} ms, parse .cube {:.2} ms, apply {:.1} Mpix/s (1920×1080; one thread only reading and writing it: {:.1} Mpix/s)",
                    result.size, result.interpolation, result.threads, result.bake_ms, result.parse_ms, result.apply_mpix_s, result.memory_floor_mpix_s
                );
            }
        }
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
