//! The routes the web UI adds: the frame before the LUT, the next frame (long poll), and the
//! identity lattice strip.

mod common;

use common::{decode_png, Reply, TestServer};
use lut_tools::formats::Format;

/// The frame number a frame reply names in `X-Kiln-Frame`.
fn frame_number(reply: &Reply) -> u64 {
    reply
        .header("x-kiln-frame")
        .expect("frame")
        .parse()
        .expect("number")
}

#[test]
fn before_next_and_identity() {
    let server = TestServer::start(TestServer::small());

    // The next frame after N is newer than N, and names its frame and LUT.
    let first = server.get("/api/frame/next?after=0&format=png");
    assert_eq!(first.status, 200);
    assert_eq!(first.header("content-type"), Some("image/png"));
    let n = frame_number(&first);
    assert!(n >= 1);
    let next = server.get(&format!("/api/frame/next?after={n}"));
    assert_eq!(next.status, 200);
    assert_eq!(next.header("content-type"), Some("image/jpeg"));
    let m = frame_number(&next);
    assert!(m > n, "{m} after {n}");
    assert_eq!(server.get("/api/frame/next?after=x").status, 400);
    assert_eq!(server.get("/api/frame/next?format=exr").status, 400);

    // Raw RGBA (the page's format on loopback): the PNG's pixels, opaque, with the size in
    // headers. The scene is static, so any two frames with this LUT are the same image.
    let raw = server.get(&format!("/api/frame/next?after={m}&format=rgba"));
    assert_eq!(raw.status, 200);
    assert_eq!(raw.header("content-type"), Some("application/octet-stream"));
    let (w, h, rgb) = decode_png(&server.get("/api/frame?format=png").body);
    assert_eq!(raw.header("x-kiln-width"), Some(w.to_string().as_str()));
    assert_eq!(raw.header("x-kiln-height"), Some(h.to_string().as_str()));
    assert_eq!(raw.body.len(), (w * h * 4) as usize);
    let opaque_rgb: Vec<u8> = raw
        .body
        .chunks_exact(4)
        .flat_map(|p| {
            assert_eq!(p[3], 255, "alpha");
            [p[0], p[1], p[2]]
        })
        .collect();
    assert!(opaque_rgb == rgb, "raw RGBA and PNG frames differ");
    let raw_before = server.get("/api/frame/before?format=rgba");
    assert_eq!(raw_before.status, 200);
    assert_eq!(raw_before.body.len(), (w * h * 4) as usize);

    // Before the LUT: an image of the frame's size.
    let before = server.get("/api/frame/before?format=png");
    assert_eq!(before.status, 200);
    assert_eq!(before.header("content-type"), Some("image/png"));
    assert_eq!(server.get("/api/frame/before?format=exr").status, 400);

    // The identity strip over 0–max, as `lut identity` writes it.
    for (format, max) in [
        (Format::Exr, 2.0f32),
        (Format::Png, 2.0),
        (Format::Tiff, 2.0),
        (Format::Exr, 4.0),
    ] {
        let reply = server.get(&format!(
            "/api/identity?size=5&format={}&max={max}",
            format.extension()
        ));
        assert_eq!(reply.status, 200, "{}", reply.text());
        let file = format!("kiln-identity-5.{}", format.extension());
        assert!(
            reply
                .header("content-disposition")
                .is_some_and(|d| d.contains(&file)),
            "{:?}",
            reply.header("content-disposition")
        );
        let lut = format.read(&reply.body, "identity").expect("reads back");
        assert_eq!(lut.cube.size(), 5);
        let (_, hi) = lut.input_domain();
        assert_eq!(hi, [max; 3]);
        // PNG and TIFF hold 0–1: the lattice coordinate as a fraction of the domain (as `lut
        // identity`).
        let top = if format == Format::Exr { max } else { 1.0 };
        let corner = lut.cube.at(4, 2, 0);
        for (got, want) in corner.iter().zip([top, top / 2.0, 0.0]) {
            assert!((got - want).abs() < 1e-4, "{corner:?} at max {max}");
        }
    }
    assert_eq!(server.get("/api/identity?size=1").status, 400);
    assert_eq!(server.get("/api/identity?format=cube").status, 400);
    assert_eq!(server.get("/api/identity?max=0").status, 400);
}

#[test]
fn the_next_frame_poll_ends_with_204_when_nothing_renders() {
    let mut args = TestServer::small();
    args.render = server::serve::RenderMode::OnChange;
    let server = TestServer::start(args);
    let first = server.get("/api/frame/next?after=0&format=png");
    assert_eq!(first.status, 200);
    let n = first.header("x-kiln-frame").expect("frame").to_string();
    let start = std::time::Instant::now();
    let idle = server.get(&format!("/api/frame/next?after={n}&wait_ms=300"));
    assert_eq!(idle.status, 204, "{}", idle.text());
    assert_eq!(idle.header("x-kiln-frame"), Some(n.as_str()));
    assert!(start.elapsed() >= std::time::Duration::from_millis(250));
    assert_eq!(server.get("/api/frame/next?wait_ms=soon").status, 400);
}
