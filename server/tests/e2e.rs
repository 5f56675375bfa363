//! A real server on port 0 over loopback: a PUT LUT reaches the frame (checked against
//! lut-tools' CPU apply of the HDR frame), concurrent PUTs end with exactly one of them, events
//! announce it, the camera moves, and shutdown ends open event streams.

mod common;

use std::collections::HashMap;
use std::sync::{Arc, Barrier};
use std::time::Duration;

use common::{
    cube_bytes, final_vs_cpu, final_vs_cpu_with, request, scaled_lut, TestServer, FRAME_TOLERANCE,
};
use renderer::Grading;
use server::serve::engine::lut_id;

#[test]
fn a_put_lut_reaches_the_frame_and_the_event_stream() {
    let server = TestServer::start(TestServer::small());
    let mut events = server.events();
    let lut = scaled_lut(0.7, 17);
    let id = lut_id(&lut);
    let reply = server.put("/api/lut", &cube_bytes(&lut));
    assert_eq!(reply.status, 200, "{}", reply.text());
    let json = reply.json();
    assert_eq!(json["applied"], true);
    assert_eq!(json["id"], id.as_str());
    assert_eq!(json["source"], "http");
    let frame = json["frame"].as_u64().expect("frame");
    assert!(json["latency_ms"].as_f64().expect("latency") > 0.0);

    let event = events
        .wait_for("lut", Duration::from_secs(10))
        .expect("a lut event");
    assert_eq!(event.data["id"], id.as_str());
    assert_eq!(event.data["source"], "http");
    assert_eq!(event.data["frame"].as_u64(), Some(frame));
    assert!(events.wait_for("frame", Duration::from_secs(10)).is_some());

    let (worst, frame_lut) = final_vs_cpu(&server, &lut);
    assert_eq!(
        frame_lut, id,
        "the frame read back was not rendered with the new LUT"
    );
    assert!(
        worst <= FRAME_TOLERANCE,
        "final frame vs CPU apply of the HDR frame: {worst} ({} codes)",
        worst * 255.0
    );
    let stats = server.stats();
    assert_eq!(stats["lut"]["id"], id.as_str());
    assert_eq!(stats["reload_ms"]["http"]["count"], 1);
}

#[test]
fn of_concurrent_puts_the_final_lut_is_exactly_one_and_every_reply_is_true() {
    let server = TestServer::start(TestServer::small());
    let n = 8;
    let luts: Vec<_> = (0..n)
        .map(|i| scaled_lut(0.5 + 0.05 * i as f32, 9))
        .collect();
    let ids: Vec<String> = luts.iter().map(lut_id).collect();
    let barrier = Arc::new(Barrier::new(n));
    let addr = server.addr;
    let threads: Vec<_> = luts
        .iter()
        .map(|lut| {
            let body = cube_bytes(lut);
            let barrier = barrier.clone();
            std::thread::spawn(move || {
                barrier.wait();
                request(addr, "PUT", "/api/lut", &[], &body).json()
            })
        })
        .collect();
    let replies: Vec<serde_json::Value> = threads
        .into_iter()
        .map(|t| t.join().expect("client thread"))
        .collect();

    let mut applied: HashMap<String, u64> = HashMap::new();
    for r in &replies {
        let id = r["id"].as_str().expect("id").to_string();
        assert!(ids.contains(&id), "{r}");
        if r["applied"] == true {
            applied.insert(id, r["frame"].as_u64().expect("frame"));
            assert!(r["superseded_by"].is_null(), "{r}");
        } else {
            assert!(r["frame"].is_null(), "{r}");
            let by = r["superseded_by"].as_str().expect("superseded_by");
            assert!(ids.iter().any(|i| i == by), "{r}");
        }
    }
    assert!(!applied.is_empty(), "none applied: {replies:?}");
    // Each frame shows at most one new LUT.
    let mut frames: Vec<u64> = applied.values().copied().collect();
    frames.sort_unstable();
    frames.dedup();
    assert_eq!(
        frames.len(),
        applied.len(),
        "two LUTs claim one frame: {applied:?}"
    );
    // The LUT in use is the one applied last, and the frame shows exactly it.
    let (last, _) = applied
        .iter()
        .max_by_key(|(_, f)| **f)
        .expect("one applied");
    let stats = server.stats();
    assert_eq!(stats["lut"]["id"], last.as_str());
    let index = ids.iter().position(|i| i == last).expect("known");
    let (worst, frame_lut) = final_vs_cpu(&server, &luts[index]);
    assert_eq!(&frame_lut, last);
    assert!(worst <= FRAME_TOLERANCE, "{worst}");
    assert_eq!(
        stats["superseded"].as_u64(),
        Some((n - applied.len()) as u64)
    );
}

#[test]
fn the_camera_moves_and_shutdown_ends_event_streams() {
    let server = TestServer::start(TestServer::small());
    let before = server.get("/api/camera").json();
    let reply = server.put(
        "/api/camera",
        br#"{"position": [3, 2, 6], "target": [0, 0.5, 0], "fov": 40}"#,
    );
    assert_eq!(reply.status, 200, "{}", reply.text());
    let json = reply.json();
    assert!(json["frame"].as_u64().is_some());
    let after = server.get("/api/camera").json();
    assert_eq!(
        after["camera"]["position"],
        serde_json::json!([3.0, 2.0, 6.0])
    );
    assert_eq!(after["camera"]["fov_degrees"], 40.0);
    assert_eq!(after["camera"]["near"], before["camera"]["near"]);
    // An open event stream must not hold shutdown up (Drop waits at most 20 s, and panics).
    let _events = server.events();
    drop(server);
}

#[test]
fn a_lut_with_the_camera_unmoved_reruns_only_the_lut_pass() {
    for (grading, name) in [(Grading::Gpu, "gpu"), (Grading::Cpu, "cpu")] {
        lut_only_frame_with_the_camera_unmoved(grading, name);
    }
}

fn lut_only_frame_with_the_camera_unmoved(grading: Grading, name: &str) {
    // One scene frame a second: a PUT lands between two of them.
    let mut args = TestServer::small();
    args.fps = 1;
    args.grading = grading;
    let server = TestServer::start(args);
    let mut events = server.events();
    assert!(events.wait_for("frame", Duration::from_secs(10)).is_some());
    let lut = scaled_lut(0.6, 17);
    let reply = server.put("/api/lut", &cube_bytes(&lut));
    assert_eq!(reply.status, 200, "{}", reply.text());
    let json = reply.json();
    assert_eq!(json["applied"], true);
    // Well inside the second the next scene frame would have waited for.
    let latency = json["latency_ms"].as_f64().expect("latency");
    assert!(latency < 500.0, "latency {latency} ms");
    let stats = server.stats();
    assert!(
        stats["lut_only_frames"].as_u64().is_some_and(|n| n >= 1),
        "{stats}"
    );
    assert_eq!(stats["grading"], name, "{stats}");
    assert!(
        stats["lut_only_ms"]["p50"]
            .as_f64()
            .is_some_and(|ms| ms > 0.0),
        "{stats}"
    );
    // The LUT-only frame is the same as a full render with that LUT.
    let (worst, frame_lut) = final_vs_cpu(&server, &lut);
    assert_eq!(frame_lut, lut_id(&lut));
    assert!(worst <= FRAME_TOLERANCE, "{name}: {worst}");
}

#[test]
fn on_change_renders_the_scene_only_when_the_camera_moves() {
    let mut args = TestServer::small();
    args.render = server::serve::RenderMode::OnChange;
    let server = TestServer::start(args);
    let mut events = server.events();
    assert!(events.wait_for("frame", Duration::from_secs(10)).is_some());
    std::thread::sleep(Duration::from_millis(400));
    let idle = server.stats();
    assert_eq!(
        idle["frames"], 1,
        "scene frames while nothing changed: {idle}"
    );

    let reply = server.put("/api/lut", &cube_bytes(&scaled_lut(0.8, 9)));
    assert_eq!(reply.json()["applied"], true, "{}", reply.text());
    let stats = server.stats();
    assert_eq!(stats["frames"], 1, "a LUT re-rendered the scene: {stats}");
    assert_eq!(stats["lut_only_frames"], 1, "{stats}");

    let reply = server.put("/api/camera", br#"{"position": [2, 1.5, 5]}"#);
    assert_eq!(reply.status, 200, "{}", reply.text());
    assert_eq!(
        server.stats()["frames"],
        2,
        "the camera move rendered no scene frame"
    );
}

#[test]
fn the_interpolation_setting_reaches_the_frame() {
    let server = TestServer::start(TestServer::small());
    let lut = scaled_lut(0.7, 9);
    assert_eq!(server.put("/api/lut", &cube_bytes(&lut)).status, 200);
    assert_eq!(
        server.get("/api/settings").json()["interpolation"],
        "tetrahedral"
    );
    let reply = server.put("/api/settings", br#"{"interpolation": "trilinear"}"#);
    assert_eq!(reply.status, 200, "{}", reply.text());
    assert!(reply.json()["frame"].as_u64().is_some());
    assert_eq!(
        server.get("/api/settings").json()["interpolation"],
        "trilinear"
    );
    // Hardware trilinear filtering on lavapipe has full-float weights (renderer/tests/lut_pass.rs).
    let (worst, _) = final_vs_cpu_with(&server, &lut, lut_tools::Interpolation::Trilinear);
    assert!(worst <= FRAME_TOLERANCE, "trilinear frame vs CPU: {worst}");
    for (body, status) in [
        (&br#"{"interpolation": "cubic"}"#[..], 422),
        (&br#"{"interp": "trilinear"}"#[..], 422),
        (&b"{"[..], 400),
    ] {
        let reply = server.put("/api/settings", body);
        assert_eq!(reply.status, status, "{}", reply.text());
    }
    assert_eq!(
        server.get("/api/settings").json()["interpolation"],
        "trilinear"
    );
}
