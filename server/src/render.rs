//! `kiln render`: one scene, one LUT, N timed frames, the final frame as PNG, the HDR frame as
//! float EXR, and a JSON report of the passes, the features and their times.

use std::path::{Path, PathBuf};

use clap::Args;
use lut_tools::bake::DEFAULT_SIZE;
use lut_tools::image_io::{write_image, RgbImage};
use lut_tools::{bake, formats, stats, Lut, Recipe};
use renderer::{Feature, FeatureSet, Gpu, Grading, LutMode, RenderOptions, Renderer, Scene};
use serde::Serialize;

use crate::KilnError;

#[derive(Args)]
pub struct RenderArgs {
    /// `default`, `minimal`, or a scene JSON file.
    #[arg(long, default_value = "default")]
    scene: String,
    /// Grade a capture from your own engine instead of the scene: a linear, scene-referred
    /// `.exr`. The output is its size, and equals `lut apply --encode-input srgb` of its pixels
    /// (held as half floats, as a rendered HDR frame is) within one code.
    #[arg(long, conflicts_with_all = ["scene", "size", "disable", "report", "frames"])]
    image: Option<PathBuf>,
    /// A LUT file in any format lut-tools reads.
    #[arg(long, conflicts_with = "recipe")]
    lut: Option<PathBuf>,
    /// A recipe JSON, baked at 33³ (without --lut or --recipe: the uncharted2-blog preset).
    #[arg(long)]
    recipe: Option<PathBuf>,
    /// Frame size, WxH.
    #[arg(long, default_value = "960x540", value_parser = parse_size)]
    size: (u32, u32),
    #[arg(long, value_enum, default_value_t = Interp::Tetrahedral)]
    interp: Interp,
    /// Frames to time after a warm-up frame.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=10000))]
    frames: u32,
    /// Leave out a feature the scene uses (repeatable): shadows, detail, micro_shadow,
    /// ao_fresnel, moss, wetness, fog, glass_window, glass_refraction.
    #[arg(long = "disable", value_parser = parse_feature)]
    disable: Vec<Feature>,
    /// The final display-sRGB frame (PNG).
    #[arg(short = 'o', long = "output")]
    output: PathBuf,
    /// The HDR linear frame before the LUT (float EXR).
    #[arg(long)]
    hdr: Option<PathBuf>,
    /// A JSON report: adapter, passes, features, frame and per-pass times.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Where the LUT pass runs: `auto` grades on the CPU on a software adapter (lavapipe),
    /// where lut-tools' apply costs half the rasteriser's LUT pass, and on the GPU otherwise.
    #[arg(long, default_value = "auto")]
    grading: Grading,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum Interp {
    Tetrahedral,
    Trilinear,
}

pub fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let (w, h) = text
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("`{text}` is not WxH (e.g. 960x540)"))?;
    let parse = |s: &str| {
        s.trim()
            .parse::<u32>()
            .map_err(|_| format!("`{text}` is not WxH (e.g. 960x540)"))
    };
    let size = (parse(w)?, parse(h)?);
    renderer::renderer::check_size(size.0, size.1).map_err(|e| e.to_string())?;
    Ok(size)
}

fn parse_feature(text: &str) -> Result<Feature, String> {
    Feature::from_name(text).ok_or_else(|| {
        let names: Vec<&str> = Feature::ALL.iter().map(|f| f.name()).collect();
        format!("unknown feature `{text}`; one of {}", names.join(", "))
    })
}

#[derive(Serialize)]
struct Report {
    adapter: Adapter,
    scene: String,
    size: [u32; 2],
    interp: &'static str,
    passes: Vec<&'static str>,
    features: Vec<&'static str>,
    frames: u32,
    /// Median wall time of a whole frame (record, submit, wait).
    frame_ms: f64,
    /// Median per-pass GPU time.
    pass_ms: Vec<PassMs>,
    pass_timing: &'static str,
    /// Where the LUT pass ran: `gpu`, or `cpu` (its time is then wall time on the CPU,
    /// reading the HDR frame back included).
    grading: &'static str,
}

#[derive(Serialize)]
struct Adapter {
    name: String,
    backend: String,
}

#[derive(Serialize)]
struct PassMs {
    name: &'static str,
    ms: f64,
}

fn median(values: &mut [f64]) -> f64 {
    stats::median(stats::sort(values)).unwrap_or(0.0)
}

pub fn load_lut(lut: Option<&Path>, recipe: Option<&Path>) -> Result<Lut, KilnError> {
    Ok(match (lut, recipe) {
        (Some(path), _) => formats::read_file(path)?,
        (None, Some(path)) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| KilnError::Input(format!("{}: {e}", path.display())))?;
            bake(
                &Recipe::from_json(&text, &path.display().to_string())?,
                DEFAULT_SIZE,
            )?
            .lut
        }
        (None, None) => bake(&Recipe::from_preset("uncharted2-blog"), DEFAULT_SIZE)?.lut,
    })
}

pub fn run(args: &RenderArgs) -> Result<(), KilnError> {
    let lut = load_lut(args.lut.as_deref(), args.recipe.as_deref())?;
    if let Some(image) = &args.image {
        return render_capture(args, image, &lut);
    }
    let scene = Scene::load(&args.scene).map_err(|e| KilnError::Input(e.to_string()))?;
    let gpu = Gpu::new()?;
    let adapter = Adapter {
        name: gpu.info.name.clone(),
        backend: format!("{:?}", gpu.info.backend),
    };
    let disabled = args
        .disable
        .iter()
        .fold(FeatureSet::default(), |s, f| s.with(*f));
    let options = RenderOptions {
        width: args.size.0,
        height: args.size.1,
        lut_mode: lut_mode(args.interp),
        disabled,
        grading: args.grading,
    };
    let mut renderer = Renderer::new(gpu, &scene, options)?;
    renderer.set_lut(&lut)?;
    // Warm-up: the first frame pays shader compilation.
    renderer.render()?;
    let mut frame_ms = Vec::new();
    for _ in 0..args.frames {
        let start = std::time::Instant::now();
        renderer.render()?;
        frame_ms.push(start.elapsed().as_secs_f64() * 1e3);
    }
    let mut per_pass: Vec<Vec<f64>> = vec![Vec::new(); renderer.passes().len()];
    let timed_frames = args.frames.min(10);
    for _ in 0..timed_frames {
        for (slot, t) in per_pass.iter_mut().zip(renderer.render_timed()?) {
            slot.push(t.ms);
        }
    }
    // The images come from one more plain frame, so they match what was timed.
    renderer.render()?;
    write_png(&args.output, &renderer)?;
    if let Some(path) = &args.hdr {
        write_hdr(path, &renderer)?;
    }
    if let Some(path) = &args.report {
        let report = Report {
            adapter,
            scene: args.scene.clone(),
            size: [args.size.0, args.size.1],
            interp: match args.interp {
                Interp::Tetrahedral => "tetrahedral",
                Interp::Trilinear => "trilinear",
            },
            passes: renderer.passes().iter().map(|p| p.name()).collect(),
            features: renderer.features().names(),
            frames: args.frames,
            frame_ms: median(&mut frame_ms),
            pass_ms: renderer
                .passes()
                .iter()
                .zip(per_pass.iter_mut())
                .map(|(p, times)| PassMs {
                    name: p.name(),
                    ms: median(times),
                })
                .collect(),
            pass_timing: if renderer.timestamps() {
                "gpu-timestamps"
            } else {
                "cpu-submit-wait"
            },
            grading: if renderer.grades_on_cpu() {
                "cpu"
            } else {
                "gpu"
            },
        };
        let text =
            serde_json::to_string_pretty(&report).map_err(|e| KilnError::Input(e.to_string()))?;
        lut_tools::atomic::write(path, (text + "\n").as_bytes())?;
    }
    Ok(())
}

/// `kiln render --image`: the LUT pass over a capture, written as the final PNG (and the HDR
/// frame, if asked for, as the renderer holds it).
fn render_capture(args: &RenderArgs, image: &Path, lut: &Lut) -> Result<(), KilnError> {
    let frame = crate::capture::load(image)?;
    let scene = Scene::load("minimal").map_err(|e| KilnError::Input(e.to_string()))?;
    let options = RenderOptions {
        width: frame.width,
        height: frame.height,
        lut_mode: lut_mode(args.interp),
        disabled: FeatureSet::default(),
        grading: args.grading,
    };
    let mut renderer = Renderer::new(Gpu::new()?, &scene, options)?;
    renderer.set_lut(lut)?;
    renderer.show_capture(&frame.pixels)?;
    renderer.render_lut_only()?;
    write_png(&args.output, &renderer)?;
    if let Some(path) = &args.hdr {
        write_hdr(path, &renderer)?;
    }
    Ok(())
}

fn lut_mode(interp: Interp) -> LutMode {
    match interp {
        Interp::Tetrahedral => LutMode::Tetrahedral,
        Interp::Trilinear => LutMode::Trilinear,
    }
}

/// The HDR frame before the LUT, as float EXR.
fn write_hdr(path: &Path, renderer: &Renderer) -> Result<(), KilnError> {
    let (w, h) = renderer.size();
    let hdr = renderer.read_hdr()?;
    let image = RgbImage {
        width: w as usize,
        height: h as usize,
        pixels: hdr.iter().map(|p| [p[0], p[1], p[2]]).collect(),
        alpha: None,
    };
    Ok(write_image(path, &image)?)
}

fn write_png(path: &Path, renderer: &Renderer) -> Result<(), KilnError> {
    let (w, h) = renderer.size();
    let pixels = renderer.read_final()?;
    let bytes = encode_png(w, h, &pixels, png::Compression::Default)
        .map_err(|e| KilnError::Input(format!("{}: {e}", path.display())))?;
    Ok(lut_tools::atomic::write(path, &bytes)?)
}

/// An RGB8 PNG of display-sRGB pixels (alpha dropped). `Fast` compression is about twenty times
/// quicker than `Default` for a file 40% larger: the choice for live frames.
pub fn encode_png(
    width: u32,
    height: u32,
    pixels: &[[u8; 4]],
    compression: png::Compression,
) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, width, height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        encoder.set_compression(compression);
        let mut writer = encoder.write_header()?;
        let rgb: Vec<u8> = pixels.iter().flat_map(|p| [p[0], p[1], p[2]]).collect();
        writer.write_image_data(&rgb)?;
    }
    Ok(out)
}
