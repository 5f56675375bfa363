//! Bounded load test (not a test): 16 clients pull frames and 4 push LUTs over loopback against
//! an in-process `kiln serve` for `--duration` seconds; reports the frame rate beside the idle
//! rate (the mean of 5 s before and 5 s after the load), and every request that did not
//! succeed.
//!
//!   cargo bench -p server --bench load -- [--size 960x540] [--duration 30] [--pullers 16] [--pushers 4] [--push-rate 5] [--pull next|latest] [--grading auto|gpu|cpu]
//!
//! Pullers alternate PNG and JPEG. `--pull next` (the default): each asks for every new frame
//! (`/api/frame/next?after=N`, a long poll), as a viewer does. `--pull latest`: each asks
//! `/api/frame` back to back, mostly getting the frame it already has (a stress of the cache
//! and of loopback, where the load generator's own reads take a core). Each pusher offers
//! `--push-rate` LUTs a second (0: back to back).

#[path = "../tests/common/mod.rs"]
mod common;

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use common::{cube_bytes, scaled_lut, try_request, TestServer};
use lut_tools::bake::DEFAULT_SIZE;
use lut_tools::stats;
use renderer::Grading;
use server::render::parse_size;
use server::serve::ServeArgs;

fn arg<T: std::str::FromStr>(name: &str, default: T) -> T {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

#[derive(Default)]
struct Tally {
    ok: u64,
    superseded: u64,
    failed: Vec<String>,
    ms: Vec<f64>,
}

/// The `p` percentile ([`stats::percentile`]); NaN when there are no values.
fn pct(values: &mut [f64], p: f64) -> f64 {
    stats::percentile(stats::sort(values), p).unwrap_or(f64::NAN)
}

/// What a run asks for, from the command line.
struct Load {
    pullers: usize,
    pushers: usize,
    push_rate: f64,
    /// `next` (long poll for each new frame) or `latest`.
    pull: String,
}

fn main() {
    let size_text: String = arg("--size", "960x540".to_string());
    let size = parse_size(&size_text).expect("--size WxH");
    let duration: f64 = arg("--duration", 30.0);
    let load = Load {
        pullers: arg("--pullers", 16),
        pushers: arg("--pushers", 4),
        push_rate: arg("--push-rate", 5.0),
        pull: arg("--pull", "next".to_string()),
    };
    assert!(
        load.pull == "next" || load.pull == "latest",
        "--pull next|latest, not {}",
        load.pull
    );
    let mut args = ServeArgs::local(size);
    args.grading = arg("--grading", Grading::Auto);
    let server = TestServer::start(args);
    println!("kiln serve at {size_text} on {}", server.addr);
    let bodies: Arc<Vec<Vec<u8>>> = Arc::new(
        (0..16)
            .map(|i| cube_bytes(&scaled_lut(0.6 + 0.02 * i as f32, DEFAULT_SIZE)))
            .collect(),
    );

    std::thread::sleep(Duration::from_secs(2));
    let idle_before = idle_rate(&server);

    let stop = Arc::new(AtomicBool::new(false));
    let pulls = Arc::new(Mutex::new(Tally::default()));
    let pushes = Arc::new(Mutex::new(Tally::default()));
    let addr = server.addr;
    let mut threads = Vec::new();
    for k in 0..load.pullers {
        let (stop, tally, pull) = (stop.clone(), pulls.clone(), load.pull.clone());
        threads.push(std::thread::spawn(move || {
            pull_frames(addr, k, &pull, &stop, &tally)
        }));
    }
    for k in 0..load.pushers {
        let (stop, tally, bodies) = (stop.clone(), pushes.clone(), bodies.clone());
        let (pushers, rate) = (load.pushers, load.push_rate);
        threads.push(std::thread::spawn(move || {
            push_luts(addr, (k, pushers), rate, &stop, &tally, &bodies)
        }));
    }
    let before = server.stats();
    let start = Instant::now();
    std::thread::sleep(Duration::from_secs_f64(duration));
    let after = server.stats();
    let secs = start.elapsed().as_secs_f64();
    stop.store(true, Ordering::Relaxed);
    for t in threads {
        t.join().expect("client");
    }
    std::thread::sleep(Duration::from_secs(1));
    let idle_after = idle_rate(&server);
    let pulls = std::mem::take(&mut *pulls.lock().unwrap_or_else(|e| e.into_inner()));
    let pushes = std::mem::take(&mut *pushes.lock().unwrap_or_else(|e| e.into_inner()));
    report(
        &load,
        (&before, &after, secs),
        (idle_before, idle_after),
        (pulls, pushes),
    );
}

/// Puller `k`: GETs frames until `stop`, PNG for even `k` and JPEG for odd.
fn pull_frames(addr: SocketAddr, k: usize, pull: &str, stop: &AtomicBool, tally: &Mutex<Tally>) {
    let format = if k.is_multiple_of(2) { "png" } else { "jpeg" };
    let mut last = 0u64;
    while !stop.load(Ordering::Relaxed) {
        let path = if pull == "next" {
            format!("/api/frame/next?after={last}&format={format}&wait_ms=2000")
        } else {
            format!("/api/frame?format={format}")
        };
        let start = Instant::now();
        let reply = try_request(addr, "GET", &path, &[], b"");
        let ms = start.elapsed().as_secs_f64() * 1e3;
        let mut t = tally.lock().unwrap_or_else(|e| e.into_inner());
        match reply {
            Ok(r) if r.status == 200 => {
                t.ok += 1;
                t.ms.push(ms);
                if let Some(n) = r.header("x-kiln-frame").and_then(|v| v.parse().ok()) {
                    last = n;
                }
            }
            Ok(r) => t.failed.push(format!("GET {}: {}", r.status, r.text())),
            Err(e) => t.failed.push(format!("GET: {e}")),
        }
    }
}

/// Pusher `k` of `pushers`: PUTs LUTs until `stop`, `rate` a second (0: back to back), the
/// pushers' starts spread over one period.
fn push_luts(
    addr: SocketAddr,
    (k, pushers): (usize, usize),
    rate: f64,
    stop: &AtomicBool,
    tally: &Mutex<Tally>,
    bodies: &[Vec<u8>],
) {
    let mut i = k * 3;
    let period = if rate > 0.0 {
        Duration::from_secs_f64(1.0 / rate)
    } else {
        Duration::ZERO
    };
    let mut next = Instant::now() + period.mul_f64(k as f64 / pushers as f64);
    while !stop.load(Ordering::Relaxed) {
        if let Some(wait) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        next += period;
        let start = Instant::now();
        let reply = try_request(addr, "PUT", "/api/lut", &[], &bodies[i % bodies.len()]);
        i += 1;
        let ms = start.elapsed().as_secs_f64() * 1e3;
        let mut t = tally.lock().unwrap_or_else(|e| e.into_inner());
        match reply {
            Ok(r) if r.status == 200 => {
                t.ms.push(ms);
                if r.json()["applied"] == true {
                    t.ok += 1;
                } else {
                    t.superseded += 1;
                }
            }
            Ok(r) => t.failed.push(format!("PUT {}: {}", r.status, r.text())),
            Err(e) => t.failed.push(format!("PUT: {e}")),
        }
    }
}

/// Prints the run: server stats `before` and `after` the `secs` of load, the idle rates either
/// side, and what the pullers and pushers counted.
fn report(
    load: &Load,
    (before, after, secs): (&serde_json::Value, &serde_json::Value, f64),
    (idle_before, idle_after): (f64, f64),
    (pulls, pushes): (Tally, Tally),
) {
    let Load {
        pullers,
        pushers,
        push_rate,
        pull,
    } = load;
    // The machine's own load drifts over a run: compare with the idle rate on both sides.
    let idle_fps = (idle_before + idle_after) / 2.0;
    let frames = after["frames"].as_u64().unwrap_or(0) - before["frames"].as_u64().unwrap_or(0);
    let fps = frames as f64 / secs;
    let (mut pull_ms, mut push_ms) = (pulls.ms.clone(), pushes.ms.clone());
    println!(
        "\n{pullers} frame pullers (png/jpeg, --pull {pull}) + {pushers} LUT pushers ({DEFAULT_SIZE}³ .cube, {push_rate}/s each) for {secs:.1} s:"
    );
    println!(
        "  frames {fps:.1}/s under load vs {idle_fps:.1}/s idle ({idle_before:.1} before, {idle_after:.1} after: {:+.0}%), failed frames {}",
        (fps / idle_fps - 1.0) * 100.0,
        after["failed_frames"]
    );
    println!(
        "  GET frames: {} ok ({:.1}/s), p50 {:.1} ms p99 {:.1} ms, {} failed",
        pulls.ok,
        pulls.ok as f64 / secs,
        pct(&mut pull_ms, 0.5),
        pct(&mut pull_ms, 0.99),
        pulls.failed.len()
    );
    println!(
        "  PUT /api/lut: {} shown + {} superseded ({:.1}/s accepted), p50 {:.1} ms p99 {:.1} ms, {} failed",
        pushes.ok,
        pushes.superseded,
        (pushes.ok + pushes.superseded) as f64 / secs,
        pct(&mut push_ms, 0.5),
        pct(&mut push_ms, 0.99),
        pushes.failed.len()
    );
    println!(
        "  LUT-only frames graded on the {}: {} in the run, p50 {} ms",
        after["grading"].as_str().unwrap_or("?"),
        after["lut_only_frames"].as_u64().unwrap_or(0)
            - before["lut_only_frames"].as_u64().unwrap_or(0),
        after["lut_only_ms"]["p50"]
    );
    for f in pulls.failed.iter().chain(&pushes.failed).take(10) {
        println!("  failure: {f}");
    }
}

/// Scene frames per second over 5 s with no clients.
fn idle_rate(server: &TestServer) -> f64 {
    let a = server.stats();
    let t0 = Instant::now();
    std::thread::sleep(Duration::from_secs(5));
    let b = server.stats();
    let rate = (b["frames"].as_u64().unwrap_or(0) - a["frames"].as_u64().unwrap_or(0)) as f64
        / t0.elapsed().as_secs_f64();
    println!(
        "idle: {rate:.1} frames/s (frame p50 {} ms)",
        b["frame_ms"]["p50"]
    );
    rate
}
