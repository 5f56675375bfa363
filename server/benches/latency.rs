//! Latency benchmark (not a test): drives an in-process `kiln serve` over loopback.
//!
//!   cargo bench -p server --bench latency -- [--size 960x540] [--updates 100] [--sustain 10] [--rate 20] [--grading auto|gpu|cpu]
//!
//! 1. PUT a new LUT, wait for the reply, repeat: request → frame-with-new-LUT (server-side, from
//!    the reply) and request → reply (client-side).
//! 2. Rewrite a watched file (temp file + rename), wait for its `lut` event, repeat:
//!    file modification → frame (server-side, from the event) and write → event (client-side).
//! 3. Four clients PUT at `--rate` updates/s in all (default 20; 0: back to back) for
//!    `--sustain` seconds: updates/s accepted and shown, and the frame rate beside the idle rate.

#[path = "../tests/common/mod.rs"]
mod common;

use std::net::SocketAddr;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use common::{cube_bytes, request, scaled_lut, TestServer};
use lut_tools::bake::DEFAULT_SIZE;
use lut_tools::stats;
use renderer::Grading;
use server::render::parse_size;
use server::serve::engine::lut_id;
use server::serve::ServeArgs;

fn arg<T: std::str::FromStr>(name: &str, default: T) -> T {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The `p` percentile ([`stats::percentile`]); NaN when there are no values.
fn pct(values: &mut [f64], p: f64) -> f64 {
    stats::percentile(stats::sort(values), p).unwrap_or(f64::NAN)
}

fn line(label: &str, values: &mut [f64]) {
    println!(
        "{label:<44} p50 {:>7.1} ms   p99 {:>7.1} ms   max {:>7.1} ms   (n={})",
        pct(values, 0.5),
        pct(values, 0.99),
        pct(values, 1.0),
        values.len()
    );
}

fn main() {
    let size_text: String = arg("--size", "960x540".to_string());
    let size = parse_size(&size_text).expect("--size WxH");
    let updates: usize = arg("--updates", 100);
    let sustain: f64 = arg("--sustain", 10.0);
    let rate: f64 = arg("--rate", 20.0);
    let dir = tempfile::tempdir().expect("tempdir");
    let watched = dir.path().join("grade.cube");

    let mut args = ServeArgs::local(size);
    args.watch = Some(watched.clone());
    args.grading = arg("--grading", Grading::Auto);
    let server = TestServer::start(args);
    println!("kiln serve at {size_text} on {}", server.addr);

    // Distinct LUTs of the default size, encoded up front.
    let bodies: Vec<(String, Vec<u8>)> = (0..24)
        .map(|i| {
            let lut = scaled_lut(0.6 + 0.015 * i as f32, DEFAULT_SIZE);
            (lut_id(&lut), cube_bytes(&lut))
        })
        .collect();
    println!(
        "LUT body: {DEFAULT_SIZE}³ .cube, {} KiB",
        bodies[0].1.len() / 1024
    );

    std::thread::sleep(Duration::from_secs(2));
    let idle = server.stats();
    let idle_fps = idle["fps"].as_f64().unwrap_or(0.0);
    println!(
        "idle: {:.1} frames/s, frame time p50 {} ms p99 {} ms",
        idle_fps, idle["frame_ms"]["p50"], idle["frame_ms"]["p99"]
    );

    sequential_puts(&server, &bodies, updates);
    watched_rewrites(&server, &watched, &bodies, updates);
    sustained(&server, Arc::new(bodies), (rate, sustain), idle_fps);
}

/// 1. PUT a LUT, wait for the reply, `updates` times.
fn sequential_puts(server: &TestServer, bodies: &[(String, Vec<u8>)], updates: usize) {
    let (mut server_ms, mut client_ms) = (Vec::new(), Vec::new());
    for i in 0..updates {
        let (id, body) = &bodies[i % bodies.len()];
        let start = Instant::now();
        let reply = request(server.addr, "PUT", "/api/lut", &[], body);
        client_ms.push(start.elapsed().as_secs_f64() * 1e3);
        let json = reply.json();
        assert_eq!(json["id"], id.as_str());
        assert_eq!(json["applied"], true, "{json}");
        server_ms.push(json["latency_ms"].as_f64().expect("latency"));
    }
    println!("\nsequential PUT /api/lut ×{updates}:");
    line(
        "  request received → frame with it (server)",
        &mut server_ms,
    );
    line("  request sent → reply (client)", &mut client_ms);
    let frame = server.stats()["frame_ms"].clone();
    println!(
        "  frame time meanwhile: p50 {} ms p99 {} ms",
        frame["p50"], frame["p99"]
    );
}

/// 2. Rewrite the watched file (temp file + rename), wait for its `lut` event, `updates` times.
fn watched_rewrites(
    server: &TestServer,
    watched: &Path,
    bodies: &[(String, Vec<u8>)],
    updates: usize,
) {
    let mut events = server.events();
    let (mut mtime_ms, mut write_ms) = (Vec::new(), Vec::new());
    let tmp = watched.with_file_name(".grade.cube.tmp");
    for i in 0..updates {
        let (id, body) = &bodies[(i + 7) % bodies.len()];
        let start = Instant::now();
        std::fs::write(&tmp, body).expect("write");
        std::fs::rename(&tmp, watched).expect("rename");
        let event = events
            .wait_until(Duration::from_secs(10), |e| {
                (e.name == "lut" && e.data["id"] == id.as_str()) || e.name == "error"
            })
            .expect("lut event");
        assert_eq!(event.name, "lut", "{:?}", event.data);
        write_ms.push(start.elapsed().as_secs_f64() * 1e3);
        mtime_ms.push(event.data["latency_ms"].as_f64().expect("latency"));
    }
    println!("\nwatched file rewritten (temp + rename) ×{updates}:");
    line("  file modified → frame with it (server)", &mut mtime_ms);
    line("  write started → lut event (client)", &mut write_ms);
}

/// Requests that pushers counted.
#[derive(Default)]
struct Counts {
    accepted: AtomicU64,
    shown: AtomicU64,
    failed: AtomicU64,
}

/// 3. Four clients PUT at `rate` updates/s in all (0: back to back) for `sustain` seconds.
fn sustained(
    server: &TestServer,
    bodies: Arc<Vec<(String, Vec<u8>)>>,
    (rate, sustain): (f64, f64),
    idle_fps: f64,
) {
    let stop = Arc::new(AtomicBool::new(false));
    let counts = Arc::new(Counts::default());
    let before = server.stats();
    let start = Instant::now();
    let pushers: Vec<_> = (0..4)
        .map(|k| {
            let (stop, counts, bodies) = (stop.clone(), counts.clone(), bodies.clone());
            let addr = server.addr;
            std::thread::spawn(move || push(addr, k, rate, &stop, &counts, &bodies))
        })
        .collect();
    std::thread::sleep(Duration::from_secs_f64(sustain));
    stop.store(true, Ordering::Relaxed);
    for p in pushers {
        p.join().expect("pusher");
    }
    let secs = start.elapsed().as_secs_f64();
    let after = server.stats();
    let frames = after["frames"].as_u64().unwrap_or(0) - before["frames"].as_u64().unwrap_or(0);
    let fps = frames as f64 / secs;
    println!("\nsustained, 4 clients offering {rate} updates/s in all (0: back to back) for {secs:.1} s:");
    println!(
        "  accepted {:.1} updates/s, shown by a frame {:.1}/s (the rest superseded by a newer LUT before the next frame), failed {}",
        counts.accepted.load(Ordering::Relaxed) as f64 / secs,
        counts.shown.load(Ordering::Relaxed) as f64 / secs,
        counts.failed.load(Ordering::Relaxed)
    );
    println!(
        "  frames {fps:.1}/s vs {idle_fps:.1}/s idle ({:+.0}%), failed frames {}",
        (fps / idle_fps - 1.0) * 100.0,
        after["failed_frames"]
    );
    println!(
        "  frame time under load: p50 {} ms p99 {} ms",
        after["frame_ms"]["p50"], after["frame_ms"]["p99"]
    );
}

/// Pusher `k` of four: PUTs LUTs until `stop`, offering rate/4 a second (0: back to back).
fn push(
    addr: SocketAddr,
    k: usize,
    rate: f64,
    stop: &AtomicBool,
    counts: &Counts,
    bodies: &[(String, Vec<u8>)],
) {
    let mut i = k * 5;
    let period = if rate > 0.0 {
        Duration::from_secs_f64(4.0 / rate)
    } else {
        Duration::ZERO
    };
    let mut next = Instant::now() + period.mul_f64(k as f64 / 4.0);
    while !stop.load(Ordering::Relaxed) {
        if let Some(wait) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        next += period;
        let reply = request(addr, "PUT", "/api/lut", &[], &bodies[i % bodies.len()].1);
        i += 1;
        if reply.status == 200 {
            counts.accepted.fetch_add(1, Ordering::Relaxed);
            if reply.json()["applied"] == true {
                counts.shown.fetch_add(1, Ordering::Relaxed);
            }
        } else {
            counts.failed.fetch_add(1, Ordering::Relaxed);
        }
    }
}
