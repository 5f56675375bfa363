//! Whole frames on the machine's adapter (lavapipe here and in CI): the LUT pass equals
//! lut-tools' CPU apply of the HDR frame from the same render, the built-in scenes match their
//! golden images under FLIP, each feature changes only the pixels it should, and LUT swaps
//! between frames take effect.
//!
//! Goldens are re-blessed only on request: `KILN_BLESS=1 cargo test -p renderer --test frame`.

use std::path::PathBuf;
use std::sync::Arc;

use glam::{Mat4, Vec3};
use lut_tools::apply::{apply_pixels, ApplyOptions};
use lut_tools::{bake, Interpolation, Lut, Recipe};
use renderer::gpu_scene::camera_view_proj;
use renderer::{Feature, FeatureSet, Gpu, Grading, LutMode, RenderOptions, Renderer, Scene};

const WIDTH: u32 = 320;
const HEIGHT: u32 = 180;
/// Mean FLIP error a golden may differ by: renders on one adapter are deterministic (0.0), so
/// this leaves room only for another driver version's rounding (a one-tap-shadow change
/// scored 0.016).
const FLIP_MEAN_LIMIT: f32 = 0.005;

fn preset_lut() -> Lut {
    bake(&Recipe::from_preset("uncharted2-blog"), 33)
        .expect("bake")
        .lut
}

struct Frame {
    final_: Arc<Vec<[u8; 4]>>,
    hdr: Vec<[f32; 4]>,
    ids: Vec<u8>,
}

fn render(scene: &Scene, disabled: FeatureSet, lut: &Lut) -> (Frame, FeatureSet) {
    let gpu = Gpu::new().expect("a GPU adapter (lavapipe: apt install mesa-vulkan-drivers)");
    let options = RenderOptions {
        width: WIDTH,
        height: HEIGHT,
        lut_mode: LutMode::Tetrahedral,
        disabled,
        grading: Grading::Gpu,
    };
    let mut r = Renderer::new(gpu, scene, options).expect("renderer");
    r.set_lut(lut).expect("lut");
    r.render().expect("frame");
    let frame = Frame {
        final_: r.read_final().expect("final"),
        hdr: r.read_hdr().expect("hdr"),
        ids: r.read_material_ids().expect("ids"),
    };
    (frame, r.features())
}

#[test]
fn the_final_frame_is_the_cpu_apply_of_the_hdr_frame() {
    let scene = Scene::load("default").expect("scene");
    let lut = preset_lut();
    let (frame, _) = render(&scene, FeatureSet::default(), &lut);
    assert!(
        frame.hdr.iter().all(|p| p.iter().all(|c| c.is_finite())),
        "non-finite HDR pixel"
    );
    let worst = final_vs_cpu(&frame.final_, &frame.hdr, &lut);
    // The 8-bit target rounds to the nearest code: half a step, plus the LUT pass's 2e-4.
    assert!(
        worst <= 0.5 / 255.0 + 2e-4,
        "largest difference {worst} ({} codes)",
        worst * 255.0
    );
}

fn golden_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(format!("{name}.png"))
}

fn rgb8(pixels: &[[u8; 4]]) -> Vec<u8> {
    pixels.iter().flat_map(|p| [p[0], p[1], p[2]]).collect()
}

fn read_png(path: &PathBuf) -> Option<(u32, u32, Vec<u8>)> {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).ok()?));
    let mut reader = decoder.read_info().ok()?;
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).ok()?;
    buf.truncate(info.buffer_size());
    (info.color_type == png::ColorType::Rgb).then_some((info.width, info.height, buf))
}

fn write_png(path: &PathBuf, rgb: &[u8]) {
    let file = std::fs::File::create(path).expect("create golden");
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), WIDTH, HEIGHT);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder
        .write_header()
        .expect("header")
        .write_image_data(rgb)
        .expect("write golden");
}

#[test]
fn built_in_scenes_match_their_goldens() {
    let bless = std::env::var_os("KILN_BLESS").is_some();
    let lut = preset_lut();
    for name in ["default", "minimal"] {
        let scene = Scene::load(name).expect("scene");
        let (frame, _) = render(&scene, FeatureSet::default(), &lut);
        let test = rgb8(&frame.final_);
        let path = golden_path(name);
        if bless {
            write_png(&path, &test);
            eprintln!("blessed {}", path.display());
            continue;
        }
        let Some((w, h, golden)) = read_png(&path) else {
            panic!(
                "no golden at {} (an RGB8 PNG); render it and look at it, then bless with \
                 KILN_BLESS=1 cargo test -p renderer --test frame",
                path.display()
            );
        };
        assert_eq!((w, h), (WIDTH, HEIGHT), "{name}: golden size");
        let error = nv_flip::flip(
            nv_flip::FlipImageRgb8::with_data(WIDTH, HEIGHT, &golden),
            nv_flip::FlipImageRgb8::with_data(WIDTH, HEIGHT, &test),
            nv_flip::DEFAULT_PIXELS_PER_DEGREE,
        );
        let mean = nv_flip::FlipPool::from_image(&error).mean();
        eprintln!("{name}: mean FLIP {mean:.5} against the golden");
        if mean > FLIP_MEAN_LIMIT {
            let out = std::env::temp_dir().join(format!("kiln-{name}-actual.png"));
            write_png(&out, &test);
            panic!(
                "{name}: mean FLIP {mean} over {FLIP_MEAN_LIMIT}; this render is at {}",
                out.display()
            );
        }
    }
}

/// Pixels covered by the screen-space bounding rectangle of each object whose material
/// `pick`s (glass is drawn forward and is not in the material-index buffer).
fn object_rects(scene: &Scene, pick: impl Fn(&renderer::scene::Material) -> bool) -> Vec<bool> {
    let view_proj: Mat4 = camera_view_proj(&scene.camera, WIDTH as f32 / HEIGHT as f32);
    let mut mask = vec![false; (WIDTH * HEIGHT) as usize];
    for o in &scene.objects {
        if !pick(&scene.materials[&o.material]) {
            continue;
        }
        let mesh = renderer::scene::Mesh::build(&o.mesh, &scene.base_dir, "mesh").expect("mesh");
        let model = o.transform.matrix();
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for v in &mesh.vertices {
            let p = view_proj.project_point3(model.transform_point3(Vec3::from(v.position)));
            lo = lo.min(p);
            hi = hi.max(p);
        }
        // NDC to pixels, one pixel of slack for rasterisation.
        let x0 = (((lo.x + 1.0) * 0.5 * WIDTH as f32) - 1.0).max(0.0) as u32;
        let x1 = (((hi.x + 1.0) * 0.5 * WIDTH as f32) + 1.0).min(WIDTH as f32 - 1.0) as u32;
        let y0 = (((1.0 - hi.y) * 0.5 * HEIGHT as f32) - 1.0).max(0.0) as u32;
        let y1 = (((1.0 - lo.y) * 0.5 * HEIGHT as f32) + 1.0).min(HEIGHT as f32 - 1.0) as u32;
        for y in y0..=y1 {
            for x in x0..=x1 {
                mask[(y * WIDTH + x) as usize] = true;
            }
        }
    }
    mask
}

fn changed(a: &[f32; 4], b: &[f32; 4]) -> bool {
    (0..3).any(|k| (a[k] - b[k]).abs() > 1e-3 * (1.0 + a[k].abs()))
}

/// Material indices (in the scene's sorted material table) of materials `pick` selects.
fn material_ids(scene: &Scene, pick: impl Fn(&renderer::scene::Material) -> bool) -> Vec<u8> {
    scene
        .materials
        .values()
        .enumerate()
        .filter(|(_, m)| pick(m))
        .map(|(i, _)| i as u8)
        .collect()
}

#[test]
fn each_feature_changes_only_the_pixels_it_should() {
    let scene = Scene::load("default").expect("scene");
    let lut = preset_lut();
    let (full, features) = render(&scene, FeatureSet::default(), &lut);
    let glass = object_rects(&scene, |m| m.glass.is_some());
    let has_ao = |m: &renderer::scene::Material| {
        m.glass.is_none() && (m.ao < 1.0 || m.detail.as_ref().is_some_and(|d| d.ao > 0.0))
    };
    for feature in features.iter() {
        let (off, off_features) = render(&scene, FeatureSet::default().with(feature), &lut);
        assert!(
            !off_features.contains(feature),
            "{} still compiled",
            feature.name()
        );
        // Where the feature may act, by material index (255: the sky) or by screen rectangle.
        let (ids, rects): (Vec<u8>, Vec<bool>) = match feature {
            Feature::Moss => (material_ids(&scene, |m| m.moss.is_some()), glass.clone()),
            Feature::Wetness => (material_ids(&scene, |m| m.wetness.is_some()), glass.clone()),
            Feature::Detail => (material_ids(&scene, |m| m.detail.is_some()), glass.clone()),
            Feature::MicroShadow | Feature::AoFresnel => {
                (material_ids(&scene, has_ao), glass.clone())
            }
            Feature::Fog | Feature::Shadows => {
                (material_ids(&scene, |m| m.glass.is_none()), glass.clone())
            }
            Feature::GlassWindow => (
                vec![],
                object_rects(&scene, |m| {
                    m.glass
                        .as_ref()
                        .is_some_and(|g| g.kind == renderer::scene::GlassKind::Window)
                }),
            ),
            Feature::GlassRefraction => (
                vec![],
                object_rects(&scene, |m| {
                    m.glass
                        .as_ref()
                        .is_some_and(|g| g.kind != renderer::scene::GlassKind::Window)
                }),
            ),
        };
        let mut touched = 0;
        for i in 0..full.hdr.len() {
            if !changed(&full.hdr[i], &off.hdr[i]) {
                continue;
            }
            touched += 1;
            assert!(
                ids.contains(&full.ids[i]) || rects[i],
                "{}: pixel ({}, {}) of material {} changed",
                feature.name(),
                i as u32 % WIDTH,
                i as u32 / WIDTH,
                full.ids[i]
            );
        }
        assert!(
            touched > 50,
            "{}: only {touched} pixels changed",
            feature.name()
        );
        // Direction checks where the feature's sign is known.
        let outside_glass = |i: usize| !glass[i];
        match feature {
            Feature::Shadows => {
                for i in (0..full.hdr.len()).filter(|&i| outside_glass(i)) {
                    for k in 0..3 {
                        assert!(
                            off.hdr[i][k] >= full.hdr[i][k] - 1e-3,
                            "removing shadows darkened pixel {i}"
                        );
                    }
                }
            }
            Feature::AoFresnel => {
                for i in (0..full.hdr.len()).filter(|&i| outside_glass(i)) {
                    for k in 0..3 {
                        assert!(
                            off.hdr[i][k] <= full.hdr[i][k] + 1e-3,
                            "AO Fresnel off brightened pixel {i}"
                        );
                    }
                }
            }
            Feature::Fog => {
                // Fog is heavier far away: the far pillars change more than the near ground.
                let far = material_ids(&scene, |m| m.glass.is_none() && m.detail.is_none());
                let mean_change = |pick: &dyn Fn(usize) -> bool| {
                    let (sum, n) = (0..full.hdr.len())
                        .filter(|&i| outside_glass(i) && pick(i))
                        .fold((0.0, 0), |(s, n), i| {
                            (
                                s + (full.hdr[i][1] - off.hdr[i][1]).abs()
                                    / (off.hdr[i][1].abs() + 1e-3),
                                n + 1,
                            )
                        });
                    sum / n.max(1) as f32
                };
                let far_change = mean_change(&|i| far.contains(&full.ids[i]));
                let near_change =
                    mean_change(&|i| i as u32 / WIDTH > HEIGHT * 3 / 4 && full.ids[i] != 255);
                assert!(
                    far_change > 2.0 * near_change,
                    "fog: far {far_change} vs near {near_change}"
                );
            }
            _ => {}
        }
    }
}

/// `minimal` at the test size, no LUT set yet.
fn minimal_renderer() -> Renderer {
    scene_renderer("minimal", Grading::Auto)
}

/// A built-in scene at the test size, no LUT set yet, grading LUT-only frames where told.
fn scene_renderer(name: &str, grading: Grading) -> Renderer {
    let scene = Scene::load(name).expect("scene");
    let gpu = Gpu::new().expect("adapter");
    let options = RenderOptions {
        width: WIDTH,
        height: HEIGHT,
        grading,
        ..Default::default()
    };
    Renderer::new(gpu, &scene, options).expect("renderer")
}

fn gdc_lut(size: usize) -> Lut {
    bake(&Recipe::from_preset("uncharted2-gdc"), size)
        .expect("bake")
        .lut
}

#[test]
fn a_lut_swapped_between_frames_takes_effect() {
    let mut r = minimal_renderer();
    let (a, b) = (preset_lut(), gdc_lut(33));
    let c = gdc_lut(17);
    let mut frames = Vec::new();
    for lut in [&a, &b, &c, &a] {
        r.set_lut(lut).expect("swap");
        r.render().expect("frame");
        frames.push(r.read_final().expect("final"));
    }
    assert_ne!(frames[0], frames[1], "a same-size swap changed nothing");
    assert_ne!(frames[1], frames[2], "a new-size swap changed nothing");
    assert_eq!(
        frames[0], frames[3],
        "swapping back did not restore the first frame"
    );
}

#[test]
fn thin_shell_and_solid_glass_bend_the_background_differently() {
    let scene_with = |kind: &str| {
        let json = format!(
            r#"{{
  "camera": {{"position": [0, 1, 4], "target": [0, 1, 0]}},
  "sun": {{"direction": [0.3, 0.8, 0.5], "intensity": 3}},
  "materials": {{
    "wall": {{"base_color": [0.6, 0.5, 0.4], "detail": {{"scale": 3, "ao": 0.8}}}},
    "glass": {{"base_color": [1, 1, 1], "roughness": 0.05, "glass": {{"kind": "{kind}", "ior": 1.5, "thickness": 0.2}}}}
  }},
  "objects": [
    {{"mesh": {{"primitive": "box", "size": [8, 6, 0.2]}}, "material": "wall", "transform": {{"translation": [0, 1, -2]}}}},
    {{"mesh": {{"primitive": "sphere", "radius": 0.8}}, "material": "glass", "transform": {{"translation": [0, 1, 0]}}}}
  ]
}}"#
        );
        Scene::from_json(&json, "glass.json", ".").expect("scene")
    };
    let lut = preset_lut();
    let thin = scene_with("thin_shell");
    let (with_glass, features) = render(&thin, FeatureSet::default(), &lut);
    assert!(features.contains(Feature::GlassRefraction));
    let (without, _) = render(
        &thin,
        FeatureSet::default().with(Feature::GlassRefraction),
        &lut,
    );
    let (solid, _) = render(&scene_with("solid"), FeatureSet::default(), &lut);
    let sphere = object_rects(&thin, |m| m.glass.is_some());
    let (mut thin_changed, mut solid_vs_thin) = (0, 0);
    for i in 0..with_glass.hdr.len() {
        if changed(&with_glass.hdr[i], &without.hdr[i]) {
            assert!(sphere[i], "thin shell changed pixel {i} outside the sphere");
            thin_changed += 1;
        }
        if changed(&with_glass.hdr[i], &solid.hdr[i]) {
            assert!(
                sphere[i],
                "solid and thin shell differ outside the sphere at {i}"
            );
            solid_vs_thin += 1;
        }
    }
    let area = sphere.iter().filter(|&&m| m).count();
    assert!(
        thin_changed > area / 4,
        "thin shell changed {thin_changed} of {area} pixels"
    );
    // A solid ball bends the view through its whole depth, a shell only by its thickness.
    assert!(
        solid_vs_thin > area / 4,
        "solid and thin shell differ in {solid_vs_thin} of {area}"
    );
}

/// Largest channel difference between a final frame and the CPU apply of `lut` to `hdr`.
fn final_vs_cpu(final_: &[[u8; 4]], hdr: &[[f32; 4]], lut: &Lut) -> f32 {
    let mut rgb: Vec<[f32; 3]> = hdr.iter().map(|p| [p[0], p[1], p[2]]).collect();
    let options = ApplyOptions {
        interpolation: Interpolation::Tetrahedral,
        encode_input_srgb: true,
        threads: 1,
    };
    apply_pixels(lut, &mut rgb, WIDTH as usize, options, &|_| {}).expect("cpu apply");
    final_
        .iter()
        .zip(&rgb)
        .flat_map(|(g, c)| (0..3).map(move |k| (f32::from(g[k]) / 255.0 - c[k]).abs()))
        .fold(0.0, f32::max)
}

#[test]
fn a_lut_only_frame_regrades_the_last_complete_frame_even_mid_frame() {
    for grading in [Grading::Gpu, Grading::Cpu] {
        lut_only_frames_regrade_the_last_complete_frame(grading);
    }
}

fn lut_only_frames_regrade_the_last_complete_frame(grading: Grading) {
    let mut r = scene_renderer("minimal", grading);
    assert_eq!(r.grades_on_cpu(), grading == Grading::Cpu);
    let (a, b) = (preset_lut(), gdc_lut(33));
    r.set_lut(&a).expect("lut");
    r.render().expect("frame");
    let first_hdr = r.read_hdr().expect("hdr");
    let limit = 0.5 / 255.0 + 2e-4;

    r.set_lut(&b).expect("swap");
    r.render_lut_only().expect("lut-only frame");
    let worst = final_vs_cpu(&r.read_final().expect("final"), &first_hdr, &b);
    assert!(
        worst <= limit,
        "{grading:?}: LUT-only frame vs CPU: {worst}"
    );

    // A new frame from another camera; between its passes the last complete frame (the first
    // camera's) is re-graded, not the half-drawn new one.
    let mut camera = r.camera();
    camera.position[0] += 1.5;
    r.set_camera(camera);
    let mut mid_frames = Vec::new();
    let mut passes_left = Vec::new();
    r.render_interleaved(|r, left| {
        r.set_lut(&a).expect("swap");
        r.render_lut_only().expect("mid-frame LUT-only frame");
        mid_frames.push(r.read_final().expect("final"));
        passes_left.push(left);
    })
    .expect("frame");
    // After each scene pass, and where the CPU grades also while one runs (that pass counted
    // as left): never increasing, every count from the first pass's down to 0.
    let scene_passes = r.passes().len() - 1;
    assert!(
        passes_left.windows(2).all(|w| w[0] >= w[1]),
        "{passes_left:?}"
    );
    let mut counts = passes_left.clone();
    counts.dedup();
    let after_each: Vec<usize> = (0..scene_passes).rev().collect();
    if grading == Grading::Cpu {
        let while_the_first_ran = counts[0] == scene_passes && counts[1..] == after_each[..];
        assert!(
            counts == after_each || while_the_first_ran,
            "{passes_left:?}"
        );
    } else {
        assert_eq!(passes_left, after_each, "scene passes left after each");
    }
    for (i, mid) in mid_frames.iter().enumerate() {
        let worst = final_vs_cpu(mid, &first_hdr, &a);
        assert!(worst <= limit, "{grading:?}: after scene pass {i}: {worst}");
    }
    let new_hdr = r.read_hdr().expect("hdr");
    assert!(
        new_hdr.iter().zip(&first_hdr).any(|(n, o)| n != o),
        "the camera move changed nothing"
    );
    let worst = final_vs_cpu(&r.read_final().expect("final"), &new_hdr, &a);
    assert!(worst <= limit, "{grading:?}: the new frame vs CPU: {worst}");
}

/// Frames graded on the CPU equal the GPU's LUT pass over the same HDR frame within one code
/// (rounding), scene frames and LUT-only frames, in both modes, for LUTs of two sizes and one
/// with a 1D shaper.
#[test]
fn cpu_grading_matches_the_gpu_lut_pass() {
    let mut on_gpu = scene_renderer("default", Grading::Gpu);
    let mut on_cpu = scene_renderer("default", Grading::Cpu);
    assert!(on_cpu.grades_on_cpu() && !on_gpu.grades_on_cpu());
    let (a, b, c) = (preset_lut(), gdc_lut(33), gdc_lut(17));
    let log2 = Recipe::from_json(
        r#"{"domain": {"shaper": "log2", "max": 2.0}, "ops": [{"op": "tonemap", "preset": "uncharted2-gdc"}]}"#,
        "log2",
    )
    .expect("recipe");
    let shaped = bake(&log2, 33).expect("bake").lut;
    assert!(shaped.shaper.is_some());
    // Runs `f` on both and returns their final frames.
    fn both(r: [&mut Renderer; 2], f: &mut dyn FnMut(&mut Renderer)) -> [Arc<Vec<[u8; 4]>>; 2] {
        r.map(|r| {
            f(r);
            r.read_final().expect("final")
        })
    }
    for mode in [LutMode::Tetrahedral, LutMode::Trilinear] {
        for lut in [&b, &c, &shaped] {
            let label = format!("{mode:?} {}³", lut.cube.size());
            let scene = both([&mut on_gpu, &mut on_cpu], &mut |r| {
                r.set_lut_mode(mode);
                r.set_lut(lut).expect("lut");
                r.render().expect("frame");
            });
            assert_eq!(
                on_gpu.read_hdr().expect("hdr"),
                on_cpu.read_hdr().expect("hdr"),
                "{label}: the two renderers drew different HDR frames"
            );
            assert_within_a_code(&scene, &format!("{label}, scene frame"));
            let other = both([&mut on_gpu, &mut on_cpu], &mut |r| {
                r.set_lut(&a).expect("lut");
                r.render_lut_only().expect("lut-only frame");
            });
            assert_ne!(
                other[1], scene[1],
                "{label}: the LUT-only frame changed nothing"
            );
            assert_within_a_code(&other, &format!("{label}, LUT-only frame"));
            let back = both([&mut on_gpu, &mut on_cpu], &mut |r| {
                r.set_lut(lut).expect("lut");
                r.render_lut_only().expect("lut-only frame");
            });
            assert_eq!(
                back[1], scene[1],
                "{label}: a LUT-only frame is not the scene frame's grade"
            );
        }
    }
}

/// Every channel of the CPU-graded frame `[1]` within one code of the GPU's `[0]`, and at most
/// 1% of them off by one.
fn assert_within_a_code([gpu, cpu]: &[Arc<Vec<[u8; 4]>>; 2], label: &str) {
    let mut differ = 0;
    for (g, c) in gpu.iter().zip(cpu.iter()) {
        for k in 0..4 {
            let d = g[k].abs_diff(c[k]);
            assert!(d <= 1, "{label}: GPU {g:?} vs CPU {c:?}");
            differ += usize::from(d > 0);
        }
    }
    // Rounding differs only where a value sits within float error of a half code.
    assert!(
        differ * 100 <= gpu.len() * 4,
        "{label}: {differ} channels of {} differ by a code",
        gpu.len() * 4
    );
}

/// A capture from another engine: linear RGB from black past display white, with channels
/// that differ so that the grade's saturation shows.
fn capture_ramp() -> Vec<[f32; 3]> {
    (0..HEIGHT)
        .flat_map(|y| {
            (0..WIDTH).map(move |x| {
                let t = x as f32 / (WIDTH - 1) as f32;
                let v = 4.0 * t * t;
                [v, v * (0.3 + 0.7 * y as f32 / HEIGHT as f32), 0.5 * v]
            })
        })
        .collect()
}

#[test]
fn a_capture_is_graded_as_lut_tools_applies_it_within_a_code() {
    let lut = gdc_lut(33);
    let capture = capture_ramp();
    for grading in [Grading::Gpu, Grading::Cpu] {
        let mut r = scene_renderer("minimal", grading);
        r.set_lut(&lut).expect("lut");
        r.show_capture(&capture).expect("capture");
        r.render_lut_only().expect("graded");
        let final_ = r.read_final().expect("final");
        // The HDR target holds halves: the CPU reference applies the same rounded values.
        let hdr: Vec<[f32; 4]> = capture
            .iter()
            .map(|p| [p[0], p[1], p[2], 1.0].map(|v| half::f16::from_f32(v).to_f32()))
            .collect();
        let worst = final_vs_cpu(&final_, &hdr, &lut);
        assert!(
            worst <= 1.0 / 255.0 + 1e-6,
            "{grading:?}: {worst} from lut-tools' apply"
        );
        // Another capture replaces it; the HDR frame read back is the capture.
        let dimmer: Vec<[f32; 3]> = capture.iter().map(|p| p.map(|v| v * 0.25)).collect();
        r.show_capture(&dimmer).expect("capture");
        r.render_lut_only().expect("graded");
        let read = r.read_hdr().expect("hdr");
        let i = (HEIGHT / 2 * WIDTH + WIDTH - 1) as usize;
        assert!(
            (read[i][0] - dimmer[i][0]).abs() <= dimmer[i][0] * 1e-3,
            "{:?}",
            read[i]
        );
        assert_ne!(*r.read_final().expect("final"), *final_);
    }
    let mut r = minimal_renderer();
    assert!(
        r.show_capture(&capture[1..]).is_err(),
        "a wrong pixel count is refused"
    );
}
