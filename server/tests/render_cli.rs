//! `kiln render` end to end: the files it writes, its report, and its refusals.

use std::process::Command;

fn kiln() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_kiln"));
    c.env("NODEVICE_SELECT", "1");
    c
}

/// Runs `command` and expects it to succeed.
fn run_ok(command: &mut Command) {
    let out = command.output().expect("run kiln");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn read_json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("report")).expect("json")
}

#[test]
fn render_writes_the_frame_the_hdr_frame_and_a_report() {
    let dir = tempfile::tempdir().expect("tmp");
    let png = dir.path().join("frame.png");
    let exr = dir.path().join("frame.exr");
    let report = dir.path().join("report.json");
    run_ok(
        kiln()
            .args([
                "render",
                "--scene",
                "minimal",
                "--size",
                "160x90",
                "--frames",
                "2",
                "--grading",
                "cpu",
                "-o",
            ])
            .arg(&png)
            .arg("--hdr")
            .arg(&exr)
            .arg("--report")
            .arg(&report),
    );
    let frame = lut_tools::image_io::read_image(&png).expect("png");
    assert_eq!((frame.width, frame.height), (160, 90));
    let hdr = lut_tools::image_io::read_image(&exr).expect("exr");
    assert_eq!((hdr.width, hdr.height), (160, 90));
    // The sun makes some of the HDR frame brighter than display white could hold.
    assert!(
        hdr.pixels.iter().any(|p| p[0] > 1.0),
        "no HDR values above 1"
    );
    let report = read_json(&report);
    assert_eq!(
        report["passes"],
        serde_json::json!(["shadow", "gbuffer", "lighting", "lut"])
    );
    assert_eq!(report["features"], serde_json::json!(["shadows"]));
    assert!(report["adapter"]["name"]
        .as_str()
        .is_some_and(|n| !n.is_empty()));
    assert!(report["frame_ms"].as_f64().is_some_and(|t| t > 0.0));
    let passes = report["pass_ms"].as_array().expect("pass_ms");
    assert_eq!(passes.len(), 4);
    assert!(passes
        .iter()
        .all(|p| p["ms"].as_f64().is_some_and(|t| t >= 0.0)));
    // Graded on the CPU, the LUT pass is timed there, and takes some time.
    assert_eq!(report["grading"], "cpu");
    assert_eq!(passes[3]["name"], "lut");
    assert!(
        passes[3]["ms"].as_f64().is_some_and(|t| t > 0.0),
        "{report}"
    );
}

/// The GL backend (the fallback where Vulkan is missing) renders `default` as Vulkan does: it
/// lights sky and surfaces in one draw, because GL cannot sample a depth buffer it also tests.
/// Both run the LUT shader (`--grading gpu`), which GL compiles from its own translation.
#[test]
fn the_gl_backend_renders_the_same_frame() {
    let dir = tempfile::tempdir().expect("tmp");
    let render = |backend: &str| {
        let png = dir.path().join(format!("{backend}.png"));
        let report = dir.path().join(format!("{backend}.json"));
        run_ok(
            kiln()
                .env("WGPU_BACKEND", backend)
                .args([
                    "render",
                    "--scene",
                    "default",
                    "--size",
                    "160x90",
                    "--frames",
                    "1",
                    "--grading",
                    "gpu",
                ])
                .arg("-o")
                .arg(&png)
                .arg("--report")
                .arg(&report),
        );
        let report = read_json(&report);
        assert_eq!(report["grading"], "gpu");
        let frame = lut_tools::image_io::read_image(&png).expect("png");
        (report["adapter"]["backend"].clone(), frame.pixels)
    };
    let (vulkan_backend, vulkan) = render("vulkan");
    let (gl_backend, gl) = render("gl");
    assert_eq!(vulkan_backend, "Vulkan");
    assert_eq!(gl_backend, "Gl");
    let mean = vulkan
        .iter()
        .zip(&gl)
        .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).abs()).sum::<f32>() / 3.0)
        .sum::<f32>()
        / vulkan.len() as f32;
    assert!(mean < 0.01, "mean difference {mean}");
}

fn refusal(args: &[&str]) -> String {
    let out = kiln().args(args).output().expect("run kiln");
    assert_eq!(
        out.status.code(),
        Some(2),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn bad_input_is_refused_with_exit_2() {
    let dir = tempfile::tempdir().expect("tmp");
    let scene = dir.path().join("bad.json");
    std::fs::write(
        &scene,
        "{\"camera\": {\"position\": [0, 1, 5], \"target\": [0, 0, 0], \"fov\": 3}}",
    )
    .expect("write");
    let png = dir.path().join("x.png");
    let png = png.to_str().expect("utf-8");
    let e = refusal(&[
        "render",
        "--scene",
        scene.to_str().expect("utf-8"),
        "-o",
        png,
    ]);
    assert!(
        e.contains("bad.json:1:") && e.contains("camera") && e.contains("fov"),
        "{e}"
    );
    let e = refusal(&["render", "--scene", "nowhere.json", "-o", png]);
    assert!(e.contains("nowhere.json"), "{e}");
    let e = refusal(&["render", "--size", "0x10", "-o", png]);
    assert!(e.contains("0×10"), "{e}");
    let e = refusal(&["render", "--disable", "bloom", "-o", png]);
    assert!(e.contains("bloom") && e.contains("micro_shadow"), "{e}");
    let lut = dir.path().join("bad.cube");
    std::fs::write(&lut, "LUT_3D_SIZE 2\n0 0 0\n").expect("write");
    let e = refusal(&["render", "--lut", lut.to_str().expect("utf-8"), "-o", png]);
    assert!(e.contains("bad.cube"), "{e}");
    let e = refusal(&["serve", "--grading", "fpga"]);
    assert!(
        e.contains("--grading") && e.contains("auto, gpu or cpu"),
        "{e}"
    );
}

/// `kiln render --image`: a capture from another engine graded as `lut apply --encode-input
/// srgb` grades the same pixels (rounded to halves, as the HDR target holds them), within a
/// code; a capture that is not finite, or not an EXR, is refused with exit 2.
#[test]
fn render_grades_a_capture_as_lut_apply_does() {
    use lut_tools::apply::{apply_pixels, ApplyOptions, Interpolation};
    use lut_tools::image_io::{read_image, write_image, RgbImage};
    let dir = tempfile::tempdir().expect("tmp");
    let (w, h) = (96usize, 40usize);
    let pixels: Vec<[f32; 3]> = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f32 / w as f32, (i / w) as f32 / h as f32);
            [6.0 * x * x, 2.0 * x * y, 0.05 + y]
        })
        .collect();
    let capture = dir.path().join("capture.exr");
    let image = |pixels: Vec<[f32; 3]>| RgbImage {
        width: w,
        height: h,
        pixels,
        alpha: None,
    };
    write_image(&capture, &image(pixels.clone())).expect("capture");
    let lut_path = dir.path().join("grade.cube");
    let lut = lut_tools::bake(&lut_tools::Recipe::from_preset("uncharted4-talk"), 33)
        .expect("bake")
        .lut;
    lut_tools::formats::write_file(&lut, &lut_path, Default::default()).expect("cube");
    for grading in ["cpu", "gpu"] {
        let out = dir.path().join(format!("graded-{grading}.png"));
        run_ok(
            kiln()
                .args(["render", "--grading", grading, "--image"])
                .arg(&capture)
                .arg("--lut")
                .arg(&lut_path)
                .arg("-o")
                .arg(&out),
        );
        let graded = read_image(&out).expect("png");
        assert_eq!((graded.width, graded.height), (w, h));
        let mut want: Vec<[f32; 3]> = pixels
            .iter()
            .map(|p| p.map(|v| half::f16::from_f32(v).to_f32()))
            .collect();
        let options = ApplyOptions {
            interpolation: Interpolation::Tetrahedral,
            encode_input_srgb: true,
            threads: 1,
        };
        apply_pixels(&lut, &mut want, w, options, &|_| {}).expect("apply");
        let worst = graded
            .pixels
            .iter()
            .zip(&want)
            .flat_map(|(g, r)| (0..3).map(move |k| (g[k] - r[k]).abs()))
            .fold(0.0f32, f32::max);
        assert!(worst <= 1.0 / 255.0 + 1e-4, "{grading}: {worst}");
    }

    let mut bad = pixels;
    bad[w + 3][2] = f32::NAN;
    let nan = dir.path().join("nan.exr");
    write_image(&nan, &image(bad)).expect("nan capture");
    for (input, says) in [
        (&nan, "pixel (3, 1) is not finite"),
        (&lut_path, "scene-referred .exr"),
    ] {
        let out = kiln()
            .args(["render", "--image"])
            .arg(input)
            .arg("-o")
            .arg(dir.path().join("never.png"))
            .output()
            .expect("run kiln");
        assert_eq!(out.status.code(), Some(2));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(says), "{stderr}");
    }
}
