//! `cargo bench -p renderer`: the LUT pass on this machine's adapter. Median of several runs of
//! each, after a warm-up (the first frame pays shader compilation):
//! - a LUT swap: same size (re-upload in place) and new size (new texture), with submit and wait;
//! - the pass alone at 960×540 and 1920×1080, tetrahedral and trilinear, submit and wait;
//! - a LUT-only frame of `default` at 960×540 graded on the GPU and on the CPU (LUT swap,
//!   grade, final read-back), alone and as the first after a scene frame (which adds the HDR
//!   read-back on the CPU path).

use std::time::Instant;

use lut_tools::{bake, stats, Recipe};
use renderer::{Gpu, Grading, LutMode, LutPass, RenderOptions, Renderer, Scene};

fn median_ms(runs: usize, mut f: impl FnMut()) -> f64 {
    f();
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    stats::median(stats::sort(&mut times)).unwrap_or(f64::NAN)
}

fn wait(gpu: &Gpu) {
    let _ = gpu.device.poll(wgpu::PollType::wait_indefinitely());
}

fn main() {
    let gpu = Gpu::new().expect("a GPU adapter");
    println!("adapter: {} ({:?})", gpu.info.name, gpu.info.backend);
    let mut pass = LutPass::new(&gpu, wgpu::TextureFormat::Rgba16Float);
    let blog = |size| {
        bake(&Recipe::from_preset("uncharted2-blog"), size)
            .expect("bake")
            .lut
    };
    let (l33, l65, l65b) = (
        blog(33),
        blog(65),
        bake(&Recipe::from_preset("uncharted2-gdc"), 65)
            .expect("bake")
            .lut,
    );
    for (name, a, b) in [
        ("33³ in place", &l33, &l33),
        ("65³ in place", &l65, &l65b),
        ("33³ ↔ 65³ (new texture)", &l33, &l65),
    ] {
        let mut flip = false;
        let ms = median_ms(21, || {
            flip = !flip;
            pass.set_lut(&gpu, if flip { a } else { b })
                .expect("upload");
            gpu.queue.submit([]);
            wait(&gpu);
        });
        println!("swap {name}: {ms:.2} ms");
    }
    pass.set_lut(&gpu, &l33).expect("upload");
    for (width, height) in [(960u32, 540u32), (1920, 1080)] {
        let extent = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let texture = |usage| {
            gpu.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("bench"),
                size: extent,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba16Float,
                usage,
                view_formats: &[],
            })
        };
        let hdr = texture(wgpu::TextureUsages::TEXTURE_BINDING).create_view(&Default::default());
        let target =
            texture(wgpu::TextureUsages::RENDER_ATTACHMENT).create_view(&Default::default());
        for mode in [LutMode::Tetrahedral, LutMode::Trilinear] {
            let ms = median_ms(11, || {
                let mut encoder = gpu.device.create_command_encoder(&Default::default());
                pass.encode(&gpu, &mut encoder, &hdr, &target, mode)
                    .expect("encode");
                gpu.queue.submit([encoder.finish()]);
                wait(&gpu);
            });
            println!("LUT pass {width}×{height} {mode:?}: {ms:.2} ms");
        }
    }
    lut_only_frames(&l33, &blog(17));
}

fn lut_only_frames(a: &lut_tools::Lut, b: &lut_tools::Lut) {
    let scene = Scene::load("default").expect("scene");
    for grading in [Grading::Gpu, Grading::Cpu] {
        let options = RenderOptions {
            grading,
            ..Default::default()
        };
        let gpu = Gpu::new().expect("a GPU adapter");
        let mut r = Renderer::new(gpu, &scene, options).expect("renderer");
        r.set_lut(a).expect("lut");
        r.render().expect("frame");
        let mut flip = false;
        let mut frame = |r: &mut Renderer| {
            flip = !flip;
            r.set_lut(if flip { a } else { b }).expect("lut");
            r.render_lut_only().expect("LUT-only frame");
            std::hint::black_box(r.read_final().expect("final"));
        };
        let alone = median_ms(21, || frame(&mut r));
        let mut after_scene = Vec::new();
        for _ in 0..11 {
            r.render().expect("frame");
            let start = Instant::now();
            frame(&mut r);
            after_scene.push(start.elapsed().as_secs_f64() * 1e3);
        }
        let after_scene = stats::median(stats::sort(&mut after_scene)).unwrap_or(f64::NAN);
        println!(
            "LUT-only frame 960×540 on the {grading:?} (swap, grade, read-back): {alone:.2} ms; first after a scene frame: {after_scene:.2} ms"
        );
    }
}
