//! `kiln serve --image`: a capture from the user's own engine is the HDR frame the LUT grades;
//! a folder of captures plays in name order; there is no camera.

mod common;

use std::path::Path;
use std::time::{Duration, Instant};

use common::{cube_bytes, decode_exr, scaled_lut, TestServer};
use lut_tools::image_io::{write_image, RgbImage};

fn write_capture(path: &Path, level: f32) {
    let (width, height) = (48, 24);
    let image = RgbImage {
        width,
        height,
        pixels: (0..width * height)
            .map(|i| {
                [
                    level,
                    level * (i % width) as f32 / width as f32,
                    0.5 * level,
                ]
            })
            .collect(),
        alpha: None,
    };
    write_image(path, &image).expect("capture");
}

fn hdr_red(server: &TestServer) -> f32 {
    let frame = decode_exr(&server.get("/api/frame?stage=hdr").body);
    frame.pixels[0][0]
}

#[test]
fn a_folder_of_captures_plays_in_order_and_a_lut_grades_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    write_capture(&dir.path().join("shot.0001.exr"), 0.5);
    write_capture(&dir.path().join("shot.0002.exr"), 3.0);
    let mut args = TestServer::small();
    args.image = Some(dir.path().to_path_buf());
    args.fps = 20;
    let server = TestServer::start(args);

    let stats = server.stats();
    assert_eq!(stats["mode"], "capture");
    assert_eq!(stats["size"], serde_json::json!([48, 24]));
    let camera = server.get("/api/camera");
    assert_eq!(camera.status, 409, "{}", camera.text());
    assert_eq!(camera.json()["error"], "no_camera");
    assert_eq!(server.put("/api/camera", br#"{"fov": 40}"#).status, 409);

    // Both frames of the folder show up, in turn.
    let mut seen = std::collections::BTreeSet::new();
    let end = Instant::now() + Duration::from_secs(15);
    while seen.len() < 2 && Instant::now() < end {
        seen.insert((hdr_red(&server) * 100.0).round() as i32);
        std::thread::sleep(Duration::from_millis(30));
    }
    assert_eq!(seen.into_iter().collect::<Vec<_>>(), [50, 300]);

    let lut = scaled_lut(0.5, 5);
    let reply = server.put("/api/lut", &cube_bytes(&lut));
    assert_eq!(reply.status, 200, "{}", reply.text());
    assert_eq!(reply.json()["applied"], true);
}

#[test]
fn a_capture_that_is_not_an_exr_is_refused_at_start() {
    let dir = tempfile::tempdir().expect("tempdir");
    let png = dir.path().join("frame.png");
    std::fs::write(&png, b"not even a png").expect("write");
    let mut args = TestServer::small();
    args.image = Some(png);
    let runtime = tokio::runtime::Runtime::new().expect("runtime");
    let result = runtime.block_on(server::serve::start(args));
    let Err(e) = result else {
        panic!("a PNG capture was accepted")
    };
    assert!(e.to_string().contains("scene-referred .exr"), "{e}");
}
