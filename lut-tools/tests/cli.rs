//! The `lut` binary end to end: exit codes, error messages and the round trips a user relies on.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn lut(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lut"))
        .args(args)
        .output()
        .expect("run lut")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn path(dir: &Path, name: &str) -> String {
    dir.join(name).display().to_string()
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p: PathBuf = dir.join(name);
    std::fs::write(&p, text).expect("write");
    p.display().to_string()
}

#[test]
fn bake_info_convert_round_trip() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cube = path(dir.path(), "a.cube");
    assert!(lut(&["bake", "--preset", "uncharted2-blog", "-o", &cube])
        .status
        .success());
    let info = lut(&["info", &cube, "--json"]);
    assert!(info.status.success());
    let v: serde_json::Value = serde_json::from_slice(&info.stdout).expect("json");
    assert_eq!(v["size"], 33);
    assert_eq!(v["domain"]["max"][0], 2.0);
    let clf = path(dir.path(), "a.clf");
    let back = path(dir.path(), "b.cube");
    assert!(lut(&["convert", &cube, &clf]).status.success());
    assert!(lut(&["convert", &clf, &back]).status.success());
    let a = std::fs::read_to_string(&cube).expect("a");
    let b = std::fs::read_to_string(&back).expect("b");
    assert!(a == b, "cube → clf → cube must be exact");
}

/// Runs `lut` expecting exit code 2 and every one of `needles` in its error message.
fn expect_refusal(args: &[&str], needles: &[&str]) {
    let out = lut(args);
    let message = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {message}");
    for needle in needles {
        assert!(
            message.contains(needle),
            "{args:?}: `{message}` lacks `{needle}`"
        );
    }
}

#[test]
fn usage_and_input_errors_exit_2_and_say_where() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = path(dir.path(), "x.cube");
    expect_refusal(
        &[
            "bake",
            "--preset",
            "uncharted2-blog",
            "--size",
            "200",
            "-o",
            &out,
        ],
        &["200"],
    );
    expect_refusal(
        &["bake", "--preset", "nope", "-o", &out],
        &[
            "'nope' for '--preset",
            "unknown preset; known: uncharted2-blog",
        ],
    );
    let bad_op = write(
        dir.path(),
        "r.json",
        "{\n  \"ops\": [\n    {\"op\": \"blur\"}\n  ]\n}\n",
    );
    expect_refusal(
        &["bake", "--recipe", &bad_op, "-o", &out],
        &["r.json:3", "blur"],
    );
    let negative = write(
        dir.path(),
        "w.json",
        r#"{"ops": [{"op": "tonemap", "preset": "uncharted2-gdc", "white_point": -1}]}"#,
    );
    expect_refusal(
        &["bake", "--recipe", &negative, "-o", &out],
        &["ops[0].white_point"],
    );
    let huge = write(
        dir.path(),
        "huge.cube",
        "TITLE \"x\"\nLUT_3D_SIZE 100000\n0 0 0\n",
    );
    expect_refusal(&["info", &huge], &["huge.cube:2", "100000"]);
    expect_refusal(
        &["info", &path(dir.path(), "missing.cube")],
        &["missing.cube"],
    );
    assert!(!Path::new(&out).exists(), "nothing is written on failure");
}

#[test]
fn the_talks_preset_bakes_with_a_warning() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = lut(&[
        "bake",
        "--preset",
        "uncharted4-talk",
        "-o",
        &path(dir.path(), "t.cube"),
    ]);
    assert!(out.status.success());
    assert!(
        stderr(&out).contains("warning") && stderr(&out).contains("not monotonic"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn check_exits_1_over_its_threshold_and_0_under() {
    let dir = tempfile::tempdir().expect("tempdir");
    let recipe = write(dir.path(), "r.json", lut_tools::report::EXAMPLE_RECIPE);
    let small = path(dir.path(), "small.cube");
    let large = path(dir.path(), "large.cube");
    assert!(
        lut(&["bake", "--recipe", &recipe, "--size", "5", "-o", &small])
            .status
            .success()
    );
    assert!(
        lut(&["bake", "--recipe", &recipe, "--size", "65", "-o", &large])
            .status
            .success()
    );
    // Max ΔE2000 of the example recipe is set by the output clamp's kinks: about 1 at 65³.
    let fail = lut(&[
        "check",
        &small,
        "--against",
        &recipe,
        "--samples",
        "20000",
        "--max-delta-e",
        "2",
    ]);
    assert_eq!(
        fail.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&fail.stdout)
    );
    let pass = lut(&[
        "check",
        &large,
        "--against",
        &recipe,
        "--samples",
        "20000",
        "--max-delta-e",
        "2",
        "--json",
    ]);
    assert_eq!(pass.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&pass.stdout).expect("json");
    assert_eq!(v["pass"], true);
    assert!(v["delta_e_2000"]["max"].as_f64().expect("max") < 2.0);
    assert!(v["delta_e_2000"]["p99"].as_f64().expect("p99") < 0.2);
    // The same LUT against itself is exact.
    let same = lut(&[
        "check",
        &large,
        "--against",
        &large,
        "--max-abs",
        "0",
        "--json",
    ]);
    assert_eq!(same.status.code(), Some(0));
}

#[test]
fn identity_strip_applied_to_an_image_changes_nothing_inside_the_domain() {
    let dir = tempfile::tempdir().expect("tempdir");
    let identity = path(dir.path(), "id.exr");
    assert!(lut(&["identity", "--size", "17", "-o", &identity])
        .status
        .success());
    let pixels: Vec<[f32; 3]> = (0..64)
        .map(|i| [i as f32 / 32.0, 2.0 - i as f32 / 32.0, (i % 7) as f32 / 3.5])
        .collect();
    let back = apply_to_8x8(dir.path(), &identity, &pixels);
    for (a, b) in back.iter().zip(&pixels) {
        for c in 0..3 {
            assert!((a[c] - b[c]).abs() < 1e-6, "{a:?} vs {b:?}");
        }
    }
}

/// A graded still as Photoshop or Resolve saves it: a 16-bit TIFF in, a 16-bit TIFF out (and
/// a JPEG preview), through an identity LUT.
#[test]
fn apply_reads_and_writes_tiff_and_jpeg() {
    let dir = tempfile::tempdir().expect("tempdir");
    let identity = path(dir.path(), "id.cube");
    assert!(lut(&[
        "identity",
        "--size",
        "17",
        "--input-max",
        "1",
        "-o",
        &identity
    ])
    .status
    .success());
    let pixels: Vec<[f32; 3]> = (0..64)
        .map(|i| [i as f32 / 63.0, 1.0 - i as f32 / 63.0, (i % 5) as f32 / 4.0])
        .collect();
    let image = lut_tools::image_io::RgbImage {
        width: 8,
        height: 8,
        pixels: pixels.clone(),
        alpha: None,
    };
    let input = dir.path().join("still.tif");
    lut_tools::image_io::write_image(&input, &image).expect("write");
    // 16-bit TIFF to the code; JPEG (8 bits, chroma subsampled) close on average.
    for (name, max_error, mean_error) in [
        ("out.tiff", 0.51 / 65535.0, 0.51 / 65535.0),
        ("out.jpg", 32.0 / 255.0, 4.0 / 255.0),
    ] {
        let output = path(dir.path(), name);
        let run = lut(&["apply", &identity, &input.display().to_string(), &output]);
        assert!(run.status.success(), "{}", stderr(&run));
        let back = lut_tools::image_io::read_image(Path::new(&output)).expect("read");
        assert_eq!((back.width, back.height), (8, 8));
        let errors: Vec<f32> = back
            .pixels
            .iter()
            .zip(&pixels)
            .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs()))
            .collect();
        let max = errors.iter().copied().fold(0.0, f32::max);
        let mean = errors.iter().sum::<f32>() / errors.len() as f32;
        assert!(
            max <= max_error && mean <= mean_error,
            "{name}: max {max}, mean {mean}"
        );
    }
    let run = lut(&[
        "apply",
        &identity,
        &input.display().to_string(),
        &path(dir.path(), "out.bmp"),
    ]);
    assert_eq!(run.status.code(), Some(2));
    assert!(stderr(&run).contains(".tif/.tiff"), "{}", stderr(&run));
}

/// `lut apply LUT` on an 8×8 EXR of `pixels`, in `dir`; the output's pixels.
fn apply_to_8x8(dir: &Path, lut_path: &str, pixels: &[[f32; 3]]) -> Vec<[f32; 3]> {
    let image = lut_tools::image_io::RgbImage {
        width: 8,
        height: 8,
        pixels: pixels.to_vec(),
        alpha: None,
    };
    let input = dir.join("in.exr");
    lut_tools::image_io::write_image(&input, &image).expect("write");
    let output = path(dir, "out.exr");
    let run = lut(&["apply", lut_path, &input.display().to_string(), &output]);
    assert!(run.status.success(), "{}", stderr(&run));
    lut_tools::image_io::read_image(Path::new(&output))
        .expect("read")
        .pixels
}

#[test]
fn apply_turns_non_finite_pixels_into_finite_ones() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cube = path(dir.path(), "a.cube");
    assert!(lut(&[
        "bake",
        "--preset",
        "uncharted2-gdc",
        "--size",
        "17",
        "-o",
        &cube
    ])
    .status
    .success());
    let pixels = vec![
        [f32::NAN, f32::INFINITY, f32::NEG_INFINITY],
        [-5.0, 1e30, f32::MIN_POSITIVE / 4.0],
        [0.5, 1.0, 2.0],
        [0.0, 0.0, 0.0],
    ];
    let image = lut_tools::image_io::RgbImage {
        width: 2,
        height: 2,
        pixels,
        alpha: Some(vec![0.25; 4]),
    };
    let input = dir.path().join("in.exr");
    lut_tools::image_io::write_image(&input, &image).expect("write");
    let output = path(dir.path(), "out.exr");
    assert!(lut(&[
        "apply",
        &cube,
        &input.display().to_string(),
        &output,
        "--threads",
        "1"
    ])
    .status
    .success());
    let back = lut_tools::image_io::read_image(Path::new(&output)).expect("read");
    assert!(
        back.pixels
            .iter()
            .flatten()
            .all(|v| v.is_finite() && (0.0..=1.0).contains(v)),
        "{:?}",
        back.pixels
    );
    assert_eq!(
        back.pixels[0][0], 0.0,
        "NaN maps to the domain minimum, which maps to black"
    );
    assert_eq!(
        back.pixels[0][1], back.pixels[1][1],
        "+Inf and 1e30 both clamp to the domain maximum"
    );
    assert_eq!(back.alpha, Some(vec![0.25; 4]), "alpha passes through");
}

#[test]
fn formats_that_cannot_hold_the_domain_say_which_can() {
    let dir = tempfile::tempdir().expect("tempdir");
    expect_refusal(
        &[
            "bake",
            "--preset",
            "uncharted2-blog",
            "-o",
            &path(dir.path(), "x.spi3d"),
        ],
        &["0–1", ".cube"],
    );
    let unit = lut(&[
        "bake",
        "--preset",
        "uncharted2-blog",
        "--input-max",
        "1",
        "-o",
        &path(dir.path(), "x.spi3d"),
    ]);
    assert!(unit.status.success());
}

#[test]
fn a_hald_identity_applies_as_identity_and_reads_under_any_png_name() {
    let dir = tempfile::tempdir().expect("tempdir");
    let hald = path(dir.path(), "id.hald.png");
    let run = lut(&["identity", "--size", "16", "--input-max", "1", "-o", &hald]);
    assert!(run.status.success(), "{}", stderr(&run));
    // Level 4: a 64×64 image.
    let bytes = std::fs::read(&hald).expect("read");
    assert_eq!(&bytes[16..24], &[0, 0, 0, 64, 0, 0, 0, 64]);
    let renamed = path(dir.path(), "film.png");
    std::fs::copy(&hald, &renamed).expect("copy");
    let info = lut(&["info", &renamed, "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&info.stdout).expect("json");
    assert_eq!(
        (v["format"].as_str(), v["size"].as_u64()),
        (Some("hald"), Some(16))
    );
    let pixels: Vec<[f32; 3]> = (0..64)
        .map(|i| [i as f32 / 63.0, 1.0 - i as f32 / 63.0, (i % 7) as f32 / 6.0])
        .collect();
    let back = apply_to_8x8(dir.path(), &renamed, &pixels);
    for (a, b) in back.iter().zip(&pixels) {
        for c in 0..3 {
            // 16-bit codes: half a code of quantisation.
            assert!(
                (a[c] - b[c]).abs() <= 0.5 / 65535.0 + 1e-7,
                "{a:?} vs {b:?}"
            );
        }
    }
}

#[test]
fn hald_clut_refusals_say_what_would_work() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = path(dir.path(), "x.hald.png");
    expect_refusal(
        &[
            "bake",
            "--preset",
            "uncharted2-blog",
            "--input-max",
            "1",
            "-o",
            &out,
        ],
        &["33³", "convert it to size 25 or 36 (--size)"],
    );
    expect_refusal(
        &[
            "bake",
            "--preset",
            "uncharted2-blog",
            "--size",
            "36",
            "-o",
            &out,
        ],
        &["0–1", "domain.max 1 (--input-max)"],
    );
    // A strip under a Hald name is refused by its shape.
    let strip = path(dir.path(), "strip.png");
    assert!(lut(&["identity", "--size", "4", "-o", &strip])
        .status
        .success());
    let misnamed = path(dir.path(), "strip.hald.png");
    std::fs::copy(&strip, &misnamed).expect("copy");
    expect_refusal(&["info", &misnamed], &["strip.hald.png", "L³×L³", "16×4"]);
}

#[test]
fn output_to_a_closed_pipe_ends_quietly_instead_of_panicking() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cube = path(dir.path(), "a.cube");
    assert!(lut(&[
        "bake",
        "--preset",
        "uncharted2-blog",
        "--size",
        "5",
        "-o",
        &cube
    ])
    .status
    .success());
    for args in [vec!["info", &cube], vec!["info", &cube, "--json"]] {
        // The read end is closed before `lut` starts, so its first write fails with EPIPE.
        let (reader, writer) = std::io::pipe().expect("pipe");
        drop(reader);
        let out = Command::new(env!("CARGO_BIN_EXE_lut"))
            .args(&args)
            .stdout(writer)
            .output()
            .expect("run lut");
        assert_eq!(out.status.code(), Some(0), "{args:?}: {}", stderr(&out));
        assert!(out.stderr.is_empty(), "{args:?}: {}", stderr(&out));
    }
}

#[test]
fn a_cdl_file_bakes_and_bad_ones_name_the_file_and_line() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cc = write(
        dir.path(),
        "shot.cc",
        "<ColorCorrection id=\"s\">\n<SOPNode><Slope>2 1 1</Slope><Offset>0 0 0.5</Offset></SOPNode>\n</ColorCorrection>\n",
    );
    let out = path(dir.path(), "shot.cube");
    let run = lut(&["bake", "--cdl", &cc, "--size", "3", "-o", &out]);
    assert!(run.status.success(), "{}", stderr(&run));
    let baked = lut_tools::formats::read_file(Path::new(&out)).expect("read");
    // Node (1, 1, 1) is input 0.5: slope 2 on red, offset 0.5 on blue, the values as they are.
    assert_eq!(baked.cube.at(1, 1, 1), [1.0, 0.5, 1.0]);
    let bad = write(
        dir.path(),
        "bad.cc",
        "<ColorCorrection>\n<SOPNode>\n<Power>1 0 1</Power>\n</SOPNode>\n</ColorCorrection>",
    );
    expect_refusal(
        &["bake", "--cdl", &bad, "-o", &out],
        &["bad.cc:3", "<Power>: 0 is not > 0"],
    );
    let broken = write(
        dir.path(),
        "broken.cc",
        "<ColorCorrection>\n<SOPNode>\n<Slope>1 x 1</Slope>",
    );
    expect_refusal(&["bake", "--cdl", &broken, "-o", &out], &["broken.cc:"]);
    let short = write(
        dir.path(),
        "short.cc",
        "<ColorCorrection>\n<SOPNode>\n<Slope>1 1</Slope>\n</SOPNode>\n</ColorCorrection>",
    );
    expect_refusal(
        &["bake", "--cdl", &short, "-o", &out],
        &["short.cc:3", "<Slope> holds 2 numbers"],
    );
    expect_refusal(
        &[
            "bake",
            "--preset",
            "uncharted2-blog",
            "--cccid",
            "s",
            "-o",
            &out,
        ],
        &["--cccid"],
    );
}

#[test]
fn extensions_pick_formats_case_blind_and_only_real_ones() {
    use lut_tools::formats::Format;
    let pick = |name: &str| Format::from_path(Path::new(name)).ok();
    assert_eq!(pick("a.LUT"), Some(Format::Houdini));
    assert_eq!(pick("a.Cub"), Some(Format::Truelight));
    assert_eq!(pick("a.ctf"), Some(Format::Clf));
    assert_eq!(pick("film.HALD.png"), Some(Format::Hald));
    assert_eq!(pick("film.png"), Some(Format::Png));
    // Format names that are not extensions.
    assert_eq!(pick("a.houdini"), None);
    assert_eq!(pick("a.hald"), None);
}

/// A LUT saved without a known ending (a download's `file`, a mail attachment's `lut.bin`) is
/// read as what its content shows; content that shows nothing keeps the ending's error.
#[test]
fn a_file_with_no_known_ending_is_read_by_its_content() {
    let dir = tempfile::tempdir().expect("tempdir");
    for ext in ["cube", "exr", "clf"] {
        let named = path(dir.path(), &format!("a.{ext}"));
        assert!(lut(&[
            "bake",
            "--preset",
            "uncharted2-blog",
            "--size",
            "5",
            "-o",
            &named
        ])
        .status
        .success());
        let bare = path(dir.path(), &format!("{ext}-download"));
        std::fs::rename(&named, &bare).expect("rename");
        let info = lut(&["info", &bare, "--json"]);
        assert!(info.status.success(), "{ext}: {}", stderr(&info));
        let v: serde_json::Value = serde_json::from_slice(&info.stdout).expect("json");
        assert_eq!(v["size"], 5, "{ext}");
    }
    let junk = write(dir.path(), "notes.bin", "nothing a LUT reader knows\n");
    expect_refusal(
        &["info", &junk],
        &["notes.bin", "unknown LUT extension `.bin`"],
    );
}

#[test]
fn check_takes_a_cdl_file_as_the_unbaked_transform() {
    let dir = tempfile::tempdir().expect("tempdir");
    let ccc = write(
        dir.path(),
        "shots.ccc",
        r#"<ColorCorrectionCollection>
<ColorCorrection id="warm"><SOPNode><Slope>1.2 1 0.8</Slope><Offset>0 0 0</Offset><Power>0.9 1 1.1</Power></SOPNode></ColorCorrection>
<ColorCorrection id="cool"><SOPNode><Slope>0.8 1 1.2</Slope><Offset>0 0 0</Offset><Power>1.1 1 0.9</Power></SOPNode></ColorCorrection>
</ColorCorrectionCollection>"#,
    );
    let cube = path(dir.path(), "cool.cube");
    let bake = lut(&[
        "bake", "--cdl", &ccc, "--cccid", "cool", "--size", "33", "-o", &cube,
    ]);
    assert!(bake.status.success(), "{}", stderr(&bake));
    let check = |id: &str, max_abs: &str| {
        lut(&[
            "check",
            &cube,
            "--against",
            &ccc,
            "--cccid",
            id,
            "--max-abs",
            max_abs,
            "--json",
        ])
    };
    // Against its own CDL the LUT is within interpolation error; against the other, far off.
    let own = check("cool", "1e-2");
    assert_eq!(own.status.code(), Some(0), "{}", stderr(&own));
    let v: serde_json::Value = serde_json::from_slice(&own.stdout).expect("json");
    let err = v["abs"]["max"].as_f64().expect("max");
    assert!(err > 0.0 && err < 1e-2, "{err}");
    assert_eq!(check("warm", "1e-2").status.code(), Some(1));
    assert_eq!(check("cool", "1e-9").status.code(), Some(1));
}

/// `lut bake -o` onto an existing LUT, killed with SIGKILL while it writes: the path must hold
/// the old file or the whole new one, never a truncated one. Each attempt waits until the write
/// has begun (a temporary file beside the target, or the target itself changing) and then
/// kills after one of a spread of delays, so that the kills land at different points of it.
#[cfg(unix)]
#[test]
fn a_bake_killed_while_writing_leaves_the_old_file_or_a_whole_new_one() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    use std::time::{Duration, Instant};

    let dir = tempfile::tempdir().expect("tempdir");
    let target = dir.path().join("grade.cube");
    let target_text = target.display().to_string();
    let old_lut =
        lut_tools::Lut::new(lut_tools::Cube::identity(5, [0.0; 3], [2.0; 3]).expect("identity"));
    let old = lut_tools::formats::cube::write(&old_lut)
        .expect("cube")
        .into_bytes();
    let others = || {
        std::fs::read_dir(dir.path())
            .expect("read_dir")
            .map(|e| e.expect("entry").path())
            .filter(|p| *p != target)
            .collect::<Vec<_>>()
    };
    // The write of a 129³ `.cube` (about 60 MB) is the longest the CLI does.
    let delays_us = [0, 200, 1_000, 3_000, 10_000, 30_000, 100_000];
    let mut landed = 0;
    for attempt in 0..3 * delays_us.len() {
        std::fs::write(&target, &old).expect("old file");
        for leftover in others() {
            std::fs::remove_file(leftover).expect("remove a killed write's temporary file");
        }
        let mut child = Command::new(env!("CARGO_BIN_EXE_lut"))
            .args(["bake", "--preset", "uncharted2-blog", "--size", "129"])
            .args(["-o", &target_text])
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn lut");
        let deadline = Instant::now() + Duration::from_secs(120);
        let began = loop {
            let changed = std::fs::metadata(&target).map_or(true, |m| m.len() != old.len() as u64);
            if changed || !others().is_empty() {
                break true;
            }
            if child.try_wait().expect("try_wait").is_some() || Instant::now() > deadline {
                break false;
            }
            std::thread::sleep(Duration::from_micros(100));
        };
        std::thread::sleep(Duration::from_micros(delays_us[attempt % delays_us.len()]));
        child.kill().expect("kill");
        let status = child.wait().expect("wait");
        // Killed, not exited: the kill landed after the write began and before it ended.
        if began && status.signal() == Some(9) {
            landed += 1;
        }
        let now = std::fs::read(&target).expect("the target must still exist");
        if now != old {
            let lut = lut_tools::formats::read_file(&target).unwrap_or_else(|e| {
                panic!(
                    "attempt {attempt}: neither the old file nor a whole new one ({} bytes): {e}",
                    now.len()
                )
            });
            assert_eq!(lut.cube.size(), 129, "attempt {attempt}");
        }
        // Every delay once; more rounds only while no kill has landed mid-write.
        if landed >= 1 && attempt + 1 >= delays_us.len() {
            break;
        }
    }
    assert!(
        landed >= 1,
        "no kill landed while the file was being written"
    );
}
