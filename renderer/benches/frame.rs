//! `cargo bench -p renderer --bench frame`: the built-in scenes at 960×540 and 1920×1080 on
//! this machine's adapter. For each, the median frame time (record, submit, wait) over 15
//! frames after a warm-up, and the median time of each pass (GPU timestamps where the adapter
//! has them), printed as a Markdown table. Where frames are graded on the CPU (`auto` on a
//! software adapter), each scene also runs with the LUT pass on the GPU, for comparison; the
//! CPU's LUT pass time includes reading the HDR frame back.

use std::time::Instant;

use lut_tools::bake::DEFAULT_SIZE;
use lut_tools::{bake, stats, Recipe};
use renderer::{Gpu, Grading, RenderOptions, Renderer, Scene};

const FRAMES: usize = 15;

/// The median ([`stats::median`]); NaN when there are no values.
fn median(mut v: Vec<f64>) -> f64 {
    stats::median(stats::sort(&mut v)).unwrap_or(f64::NAN)
}

fn main() {
    let lut = bake(&Recipe::from_preset("uncharted2-blog"), DEFAULT_SIZE)
        .expect("bake")
        .lut;
    let mut header_done = false;
    let auto_on_cpu = Grading::Auto.on_cpu(Gpu::new().expect("a GPU adapter").info.device_type);
    let gradings: &[Grading] = if auto_on_cpu {
        &[Grading::Cpu, Grading::Gpu]
    } else {
        &[Grading::Gpu]
    };
    for (width, height) in [(960, 540), (1920, 1080)] {
        for (name, &grading) in ["default", "minimal"]
            .into_iter()
            .flat_map(|n| gradings.iter().map(move |g| (n, g)))
        {
            let scene = Scene::load(name).expect("scene");
            let gpu = Gpu::new().expect("a GPU adapter");
            let adapter = format!("{} ({:?})", gpu.info.name, gpu.info.backend);
            let options = RenderOptions {
                width,
                height,
                grading,
                ..Default::default()
            };
            let mut r = Renderer::new(gpu, &scene, options).expect("renderer");
            r.set_lut(&lut).expect("lut");
            r.render().expect("warm-up");
            let frame_ms = median(
                (0..FRAMES)
                    .map(|_| {
                        let start = Instant::now();
                        r.render().expect("frame");
                        start.elapsed().as_secs_f64() * 1e3
                    })
                    .collect(),
            );
            let mut per_pass = vec![Vec::new(); r.passes().len()];
            for _ in 0..FRAMES {
                for (slot, t) in per_pass
                    .iter_mut()
                    .zip(r.render_timed().expect("timed frame"))
                {
                    slot.push(t.ms);
                }
            }
            if !header_done {
                println!(
                    "adapter: {adapter}; pass times from {}",
                    if r.timestamps() {
                        "GPU timestamps"
                    } else {
                        "CPU submit-and-wait"
                    }
                );
                println!("| scene | size | LUT pass on | frame ms | per pass ms | LUT share |");
                println!("|---|---|---|---|---|---|");
                header_done = true;
            }
            let passes: Vec<(String, f64)> = r
                .passes()
                .iter()
                .zip(per_pass)
                .map(|(p, t)| (p.name().to_string(), median(t)))
                .collect();
            let lut_ms = passes.iter().find(|(n, _)| n == "lut").map_or(0.0, |p| p.1);
            let list: Vec<String> = passes.iter().map(|(n, t)| format!("{n} {t:.1}")).collect();
            println!(
                "| {name} | {width}×{height} | {} | {frame_ms:.1} | {} | {:.0}% |",
                if r.grades_on_cpu() { "CPU" } else { "GPU" },
                list.join(", "),
                100.0 * lut_ms / frame_ms
            );
        }
    }
}
