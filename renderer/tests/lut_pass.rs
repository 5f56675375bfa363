//! The GPU LUT pass against `lut-tools`' CPU apply of the same LUT on the same (sRGB-encoded)
//! values, on the machine's adapter (lavapipe here and in CI).

use lut_tools::apply::{apply_pixels, ApplyOptions};
use lut_tools::{bake, Interpolation, Recipe};
use renderer::{Gpu, LutMode, LutPass};

const WIDTH: u32 = 64;
const HEIGHT: u32 = 48;
/// Tetrahedral on the GPU must match the CPU within this (the bound).
const TETRAHEDRAL_TOLERANCE: f32 = 2e-4;
/// Hardware trilinear filtering. Measured on lavapipe with an Rgba32Float LUT: 9.2e-7 (its filter
/// weights are full floats). GPUs that quantise filter weights to 8 bits will exceed this; the
/// tetrahedral mode is the one that is exact everywhere.
const TRILINEAR_TOLERANCE: f32 = 1e-5;

fn hdr_image(seed: u64) -> Vec<[f32; 4]> {
    let mut rng = fastrand::Rng::with_seed(seed);
    let mut pixels: Vec<[f32; 4]> = (0..WIDTH * HEIGHT)
        .map(|_| [rng.f32() * 6.0, rng.f32() * 6.0, rng.f32() * 6.0, 1.0])
        .collect();
    let specials = [
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        -1.0,
        1e30,
        0.0,
        4.9538,
        1e-40,
    ];
    for (i, a) in specials.iter().enumerate() {
        for (j, b) in specials.iter().enumerate() {
            pixels[i * specials.len() + j] = [*a, *b, specials[(i + j) % specials.len()], 1.0];
        }
    }
    pixels
}

fn cpu_apply(
    lut: &lut_tools::Lut,
    pixels: &[[f32; 4]],
    interpolation: Interpolation,
) -> Vec<[f32; 3]> {
    let mut rgb: Vec<[f32; 3]> = pixels.iter().map(|p| [p[0], p[1], p[2]]).collect();
    let options = ApplyOptions {
        interpolation,
        encode_input_srgb: true,
        threads: 1,
    };
    apply_pixels(lut, &mut rgb, WIDTH as usize, options, &|_| {}).expect("cpu apply");
    rgb
}

/// The largest channel difference, and the pixel where it is.
fn max_difference(gpu: &[[f32; 4]], cpu: &[[f32; 3]]) -> (f32, usize) {
    let mut worst = (0.0f32, 0);
    for (i, (g, c)) in gpu.iter().zip(cpu).enumerate() {
        for k in 0..3 {
            let d = (g[k] - c[k]).abs();
            let d = if d.is_nan() { f32::INFINITY } else { d };
            if d > worst.0 {
                worst = (d, i);
            }
        }
    }
    worst
}

fn example_lut(size: usize) -> lut_tools::Lut {
    let recipe = Recipe::from_json(lut_tools::report::EXAMPLE_RECIPE, "example").expect("recipe");
    bake(&recipe, size).expect("bake").lut
}

#[test]
fn gpu_lut_pass_matches_the_cpu_apply() {
    let gpu = Gpu::new().expect("a GPU adapter (lavapipe: apt-get install mesa-vulkan-drivers)");
    let mut pass = LutPass::new(&gpu, wgpu::TextureFormat::Rgba32Float);
    let pixels = hdr_image(1);
    for size in [17, 33] {
        let lut = example_lut(size);
        pass.set_lut(&gpu, &lut).expect("upload");
        assert_matches_cpu(&gpu, &pass, &lut, &pixels, &format!("{size}³"));
    }
}

/// The pass with `lut` set against the CPU apply of `lut`, in both modes, within their bounds;
/// nothing non-finite reaches the output.
fn assert_matches_cpu(
    gpu: &Gpu,
    pass: &LutPass,
    lut: &lut_tools::Lut,
    pixels: &[[f32; 4]],
    name: &str,
) {
    for (mode, interpolation, tolerance) in [
        (
            LutMode::Tetrahedral,
            Interpolation::Tetrahedral,
            TETRAHEDRAL_TOLERANCE,
        ),
        (
            LutMode::Trilinear,
            Interpolation::Trilinear,
            TRILINEAR_TOLERANCE,
        ),
    ] {
        let out = pass
            .apply_image(gpu, pixels, WIDTH, HEIGHT, mode)
            .expect("gpu apply");
        let cpu = cpu_apply(lut, pixels, interpolation);
        let (worst, at) = max_difference(&out, &cpu);
        eprintln!(
            "{name} {mode:?}: max |GPU − CPU| = {worst:e} on {}",
            gpu.info.name
        );
        assert!(
            worst <= tolerance,
            "{name} {mode:?}: {worst:e} > {tolerance:e} at input {:?}: GPU {:?}, CPU {:?}",
            pixels[at],
            out[at],
            cpu[at]
        );
        assert!(
            out.iter().flatten().all(|v| v.is_finite()),
            "{name} {mode:?}: no NaN or Inf reaches the frame"
        );
    }
}

#[test]
fn swapping_luts_in_place_and_by_size_takes_effect() {
    let gpu = Gpu::new().expect("a GPU adapter");
    let mut pass = LutPass::new(&gpu, wgpu::TextureFormat::Rgba32Float);
    let pixels = hdr_image(2);
    let blog = bake(&Recipe::from_preset("uncharted2-blog"), 33)
        .expect("bake")
        .lut;
    let gdc = bake(&Recipe::from_preset("uncharted2-gdc"), 33)
        .expect("bake")
        .lut;
    let small = bake(&Recipe::from_preset("uncharted2-gdc"), 9)
        .expect("bake")
        .lut;
    for lut in [&blog, &gdc, &small, &blog] {
        pass.set_lut(&gpu, lut).expect("upload");
        let out = pass
            .apply_image(&gpu, &pixels, WIDTH, HEIGHT, LutMode::Tetrahedral)
            .expect("gpu apply");
        let (worst, _) = max_difference(&out, &cpu_apply(lut, &pixels, Interpolation::Tetrahedral));
        assert!(
            worst <= TETRAHEDRAL_TOLERANCE,
            "after a swap to {}³: {worst:e}",
            lut.cube.size()
        );
    }
}

#[test]
fn a_half_float_lut_texture_is_within_half_precision_of_the_cpu() {
    let gpu = Gpu::new().expect("a GPU adapter");
    let mut pass = LutPass::with_lut_format(
        &gpu,
        wgpu::TextureFormat::Rgba32Float,
        wgpu::TextureFormat::Rgba16Float,
    );
    let pixels = hdr_image(3);
    let lut = example_lut(33);
    pass.set_lut(&gpu, &lut).expect("upload");
    for (mode, interpolation) in [
        (LutMode::Tetrahedral, Interpolation::Tetrahedral),
        (LutMode::Trilinear, Interpolation::Trilinear),
    ] {
        let out = pass
            .apply_image(&gpu, &pixels, WIDTH, HEIGHT, mode)
            .expect("gpu apply");
        let (worst, _) = max_difference(&out, &cpu_apply(&lut, &pixels, interpolation));
        eprintln!("33³ {mode:?}, Rgba16Float LUT: max |GPU − CPU| = {worst:e}");
        // Half floats keep 11 significant bits: 2^-11 of a value up to 1.
        assert!(worst <= 5e-4, "{mode:?}: {worst:e}");
    }
}

/// LUTs with a 1D shaper: a recipe baked on a log2 domain, and a cube behind a shaper long
/// enough to take several rows of the shaper texture. Then a LUT without one again.
#[test]
fn lut_pass_with_a_shaper_matches_the_cpu_apply() {
    let gpu = Gpu::new().expect("a GPU adapter (lavapipe: apt-get install mesa-vulkan-drivers)");
    let mut pass = LutPass::new(&gpu, wgpu::TextureFormat::Rgba32Float);
    let pixels = hdr_image(3);
    let log2 = lut_tools::report::EXAMPLE_RECIPE.replace("\"srgb\", \"max\"", "\"log2\", \"max\"");
    assert_ne!(
        log2,
        lut_tools::report::EXAMPLE_RECIPE,
        "the example's domain moved"
    );
    let recipe = Recipe::from_json(&log2, "log2 example").expect("recipe");
    let log2_lut = bake(&recipe, 33).expect("bake").lut;
    assert!(log2_lut.shaper.is_some(), "a log2 domain bakes a shaper");
    let mut long = example_lut(17);
    let nodes = 10_001;
    let curve = (0..nodes)
        .map(|i| [(i as f32 / (nodes - 1) as f32).sqrt() * 2.0; 3])
        .collect();
    long.shaper = Some(lut_tools::lut::Shaper::new([0.0; 3], [2.0; 3], curve).expect("shaper"));
    for (name, lut) in [
        ("log2 33³", &log2_lut),
        ("10 001-node shaper", &long),
        ("no shaper", &example_lut(17)),
    ] {
        pass.set_lut(&gpu, lut).expect("upload");
        assert_matches_cpu(&gpu, &pass, lut, &pixels, name);
    }
}
