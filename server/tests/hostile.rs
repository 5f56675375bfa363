//! `kiln serve` against hostile or careless clients and odd files: each test reproduces one way
//! the service could be hung, flooded, fooled or made to leak, over real sockets on 127.0.0.1.
//! Every wait is bounded; the bounds catch hangs, they are not performance targets.

mod common;

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use common::{cube_bytes, request, scaled_lut, TestServer};
use server::serve::engine::lut_id;
use server::serve::ServeArgs;

const WAIT: Duration = Duration::from_secs(15);

/// Polls `f` every 25 ms until it returns `Some`, for at most `within`.
fn eventually<T>(within: Duration, mut f: impl FnMut() -> Option<T>) -> Option<T> {
    let end = Instant::now() + within;
    loop {
        if let Some(v) = f() {
            return Some(v);
        }
        if Instant::now() >= end {
            return None;
        }
        std::thread::sleep(Duration::from_millis(25));
    }
}

/// This process's resident memory, in MiB (the server runs in it).
fn rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").expect("/proc/self/status");
    let kb: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .expect("VmRSS");
    kb / 1024.0
}

/// A request written by hand: `head` is everything before the blank line.
fn raw(addr: SocketAddr, head: &str, body: &[u8]) -> common::Reply {
    let mut stream = TcpStream::connect(addr).expect("connect");
    stream
        .set_read_timeout(Some(Duration::from_secs(30)))
        .expect("timeout");
    let text = format!(
        "{head}\r\nConnection: close\r\nContent-Length: {}\r\n\r\n",
        body.len()
    );
    stream.write_all(text.as_bytes()).expect("write head");
    stream.write_all(body).expect("write body");
    let mut reply = Vec::new();
    stream.read_to_end(&mut reply).expect("read");
    common::parse_reply(&reply).expect("a reply")
}

/// Whether the server has closed `stream` (EOF or reset) within `within`.
fn closed_by_server(stream: &mut TcpStream, within: Duration) -> bool {
    stream.set_read_timeout(Some(within)).expect("timeout");
    let mut buf = [0u8; 4096];
    loop {
        match stream.read(&mut buf) {
            Ok(0) => return true,
            // A 408 or similar before the close is fine; keep reading to the end.
            Ok(_) => continue,
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => return true,
            Err(_) => return false,
        }
    }
}

fn put_lut_ok(server: &TestServer, k: f32) -> String {
    let lut = scaled_lut(k, 5);
    let reply = server.put("/api/lut", &cube_bytes(&lut));
    assert_eq!(reply.status, 200, "{}", reply.text());
    assert_eq!(reply.json()["id"], lut_id(&lut));
    lut_id(&lut)
}

fn watching(path: &Path) -> ServeArgs {
    let mut args = TestServer::small();
    args.watch = Some(path.to_path_buf());
    args.debounce_ms = 20;
    args.watch_timeout_ms = 300;
    args
}

/// Waits for a watch error and returns its text from `/api/stats`.
fn watch_error(server: &TestServer, errors_before: u64) -> String {
    eventually(WAIT, || {
        let stats = server.stats();
        (stats["watch_errors"].as_u64() > Some(errors_before))
            .then(|| stats["last_watch_error"].as_str().unwrap_or("").to_string())
    })
    .expect("a watch error within the bound")
}

#[cfg(unix)]
#[test]
fn a_fifo_at_the_watched_path_is_refused_and_neither_ingest_nor_shutdown_hangs() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("grade.cube");
    let made = std::process::Command::new("mkfifo")
        .arg(&path)
        .status()
        .expect("mkfifo");
    assert!(made.success());
    let server = TestServer::start(watching(&path));
    let error = watch_error(&server, 0);
    assert!(error.contains("FIFO"), "{error}");
    // Ingest still works, while the FIFO is there and after it is gone.
    put_lut_ok(&server, 0.8);
    std::fs::remove_file(&path).expect("rm fifo");
    put_lut_ok(&server, 0.7);
    let took = server.stop();
    assert!(took < Duration::from_secs(2), "shutdown took {took:?}");
}

#[cfg(unix)]
#[test]
fn a_huge_sparse_file_and_a_symlink_to_dev_zero_are_refused_without_reading_them() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("grade.cube");
    let sparse = dir.path().join("sparse.cube");
    std::fs::File::create(&sparse)
        .and_then(|f| f.set_len(2 << 30))
        .expect("2 GiB sparse file");
    std::os::unix::fs::symlink(&sparse, &path).expect("symlink");
    let server = TestServer::start(watching(&path));
    let before = rss_mib();
    let error = watch_error(&server, 0);
    assert!(error.contains("over the"), "{error}");
    assert!(
        rss_mib() - before < 64.0,
        "RSS grew {:.0} MiB",
        rss_mib() - before
    );
    put_lut_ok(&server, 0.8);

    std::fs::remove_file(&path).expect("rm link");
    std::os::unix::fs::symlink("/dev/zero", &path).expect("symlink");
    let error = watch_error(&server, 1);
    assert!(error.contains("a device"), "{error}");
    assert!(rss_mib() - before < 64.0);

    // A symlink to a good LUT is followed.
    let good = scaled_lut(0.55, 5);
    let target = dir.path().join("real.cube");
    std::fs::write(&target, cube_bytes(&good)).expect("write");
    std::fs::remove_file(&path).expect("rm link");
    std::os::unix::fs::symlink(&target, &path).expect("symlink");
    let id = lut_id(&good);
    eventually(WAIT, || {
        (server.stats()["lut"]["id"] == id.as_str()).then_some(())
    })
    .expect("the symlinked LUT loads");
}

#[cfg(unix)]
#[test]
fn watch_errors_name_the_line_but_never_quote_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("grade.cube");
    std::fs::write(
        dir.path().join("secret.cube"),
        "LUT_3D_SIZE 2\nhunter2 s3cret 0\n",
    )
    .expect("write");
    std::os::unix::fs::symlink(dir.path().join("secret.cube"), &path).expect("symlink");
    let mut args = watching(&path);
    args.token = Some("tok".into());
    let server = TestServer::start(args);
    eventually(WAIT, || {
        (server.stats()["watch_errors"].as_u64() > Some(0)).then_some(())
    })
    .expect("a watch error");
    // Without the token: no path, no message.
    let open = server.stats();
    let open_text = open.to_string();
    assert!(!open_text.contains("hunter2"), "{open_text}");
    assert!(
        !open_text.contains(&*dir.path().to_string_lossy()),
        "{open_text}"
    );
    let metrics = server.get("/metrics").text();
    assert!(!metrics.contains("hunter2") && !metrics.contains("grade.cube"));
    // With it: the path and the line, still not the content.
    let authed = request(
        server.addr,
        "GET",
        "/api/stats",
        &[("Authorization", "Bearer tok")],
        b"",
    )
    .json();
    let error = authed["last_watch_error"].as_str().expect("message");
    assert!(error.contains("grade.cube:2"), "{error}");
    assert!(!error.contains("hunter2"), "{error}");
    assert!(authed["watch"]
        .as_str()
        .expect("path")
        .ends_with("grade.cube"));
}

#[test]
fn idle_connections_and_half_sent_headers_are_closed() {
    let mut args = TestServer::small();
    args.limits.header_timeout_ms = 400;
    let server = TestServer::start(args);
    let mut idle: Vec<TcpStream> = (0..40)
        .map(|_| TcpStream::connect(server.addr).expect("connect"))
        .collect();
    let mut half: Vec<TcpStream> = (0..20)
        .map(|_| {
            let mut s = TcpStream::connect(server.addr).expect("connect");
            s.write_all(b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ")
                .expect("write");
            s
        })
        .collect();
    // A keep-alive connection that went quiet after one request.
    let mut kept = TcpStream::connect(server.addr).expect("connect");
    kept.write_all(b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
        .expect("write");
    let mut first = [0u8; 64];
    kept.set_read_timeout(Some(WAIT)).expect("timeout");
    let n = kept.read(&mut first).expect("first response");
    assert!(first[..n].starts_with(b"HTTP/1.1 200"));
    for s in idle.iter_mut().chain(half.iter_mut()).chain([&mut kept]) {
        assert!(closed_by_server(s, Duration::from_secs(5)), "still open");
    }
    assert_eq!(server.get("/healthz").status, 200);
}

#[test]
fn a_half_sent_body_times_out_and_frees_its_share_of_the_budget() {
    let mut args = TestServer::small();
    args.limits.body_timeout_ms = 500;
    let server = TestServer::start(args);
    let mut stream = TcpStream::connect(server.addr).expect("connect");
    stream
        .write_all(b"PUT /api/lut HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 1000\r\n\r\nLUT_3D_SIZE 2\n")
        .expect("write");
    stream.set_read_timeout(Some(WAIT)).expect("timeout");
    let mut reply = Vec::new();
    let _ = stream.read_to_end(&mut reply);
    let reply = common::parse_reply(&reply).expect("a reply before the close");
    assert_eq!(reply.status, 408, "{}", reply.text());
    assert_eq!(reply.json()["error"], "timeout");
    let whole = server.state().limits.body_budget_bytes;
    eventually(WAIT, || {
        (server.state().bodies.available() == whole).then_some(())
    })
    .expect("the budget is given back");
}

#[test]
fn stalled_bodies_cannot_pin_more_memory_than_the_budget() {
    let mut args = TestServer::small();
    args.limits.body_timeout_ms = 3000;
    let server = TestServer::start(args);
    let limits = server.state().limits.clone();
    let body = Arc::new(vec![b'0'; limits.max_body_bytes - 1]);
    let before = rss_mib();
    let peak = Arc::new(std::sync::Mutex::new(before));
    let senders: Vec<_> = (0..40)
        .map(|_| {
            let body = body.clone();
            let addr = server.addr;
            std::thread::spawn(move || -> Option<u16> {
                let mut s = TcpStream::connect(addr).ok()?;
                s.set_write_timeout(Some(Duration::from_secs(2))).ok()?;
                s.set_read_timeout(Some(Duration::from_secs(10))).ok()?;
                let head = format!(
                    "PUT /api/lut HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: {}\r\n\r\n",
                    body.len() + 1
                );
                s.write_all(head.as_bytes()).ok()?;
                // All but the last byte, then stall; a refusal may cut the write short.
                let _ = s.write_all(&body);
                let mut reply = Vec::new();
                let _ = s.read_to_end(&mut reply);
                common::parse_reply(&reply).ok().map(|r| r.status)
            })
        })
        .collect();
    let sampler = {
        let peak = peak.clone();
        std::thread::spawn(move || {
            for _ in 0..100 {
                let now = rss_mib();
                let mut p = peak.lock().expect("peak");
                *p = p.max(now);
                drop(p);
                std::thread::sleep(Duration::from_millis(50));
            }
        })
    };
    let statuses: Vec<Option<u16>> = senders
        .into_iter()
        .map(|t| t.join().expect("sender"))
        .collect();
    sampler.join().expect("sampler");
    // A refused upload may see its 503 or, where the server closed on unread bytes, a reset.
    assert!(statuses.contains(&Some(503)), "{statuses:?}");
    assert!(statuses.contains(&Some(408)), "{statuses:?}");
    assert!(!statuses.contains(&Some(200)), "{statuses:?}");
    let grew = *peak.lock().expect("peak") - before;
    let pinned_without_budget = 40.0 * limits.max_body_bytes as f64 / 1048576.0;
    assert!(
        grew < 0.4 * pinned_without_budget,
        "RSS grew {grew:.0} MiB (40 bodies would pin {pinned_without_budget:.0})"
    );
    // Once they have timed out, the budget is whole again and uploads go through.
    eventually(WAIT, || {
        (server.state().bodies.available() == limits.body_budget_bytes).then_some(())
    })
    .expect("the budget is given back");
    put_lut_ok(&server, 0.9);
}

/// `n` saturation ops: each mixes the channels, so none can be baked once per axis.
fn recipe_with_ops(n: usize) -> String {
    let ops = vec![r#"{"op": "saturation", "amount": 1.0001}"#; n].join(",");
    format!(r#"{{"ops": [{ops}]}}"#)
}

#[test]
fn recipe_cost_is_bounded_by_the_op_limit_and_a_dropped_bake_is_cancelled() {
    let mut args = TestServer::small();
    args.limits.body_timeout_ms = 300;
    let server = TestServer::start(args);
    let limit = server.state().limits.max_recipe_ops;
    let reply = server.put("/api/recipe?size=65", recipe_with_ops(20_000).as_bytes());
    assert_eq!(reply.status, 422, "{}", reply.text());
    let detail = reply.json()["detail"].as_str().unwrap_or("").to_string();
    assert!(detail.contains(&limit.to_string()), "{detail}");

    // Within the limit but too slow for the request's time: the timeout drops the request, and
    // the bake stops at its next slice instead of running on with the slot held.
    let heavy = recipe_with_ops(limit);
    let reply = server.put("/api/recipe?size=129", heavy.as_bytes());
    assert_eq!(reply.status, 408, "{}", reply.text());
    eventually(WAIT, || {
        (server.stats()["bakes_cancelled"].as_u64() == Some(1)).then_some(())
    })
    .expect("the bake was cancelled");
    put_lut_ok(&server, 0.85);
}

#[test]
fn json_that_is_not_an_object_is_not_a_recipe() {
    let server = TestServer::start(TestServer::small());
    for body in [
        "[]",
        "[{\"op\": \"exposure\", \"stops\": 1}]",
        "3",
        "\"srgb\"",
        "null",
    ] {
        let reply = server.put("/api/recipe", body.as_bytes());
        assert_eq!(reply.status, 422, "{body}: {}", reply.text());
        assert!(reply.json()["detail"]
            .as_str()
            .unwrap_or("")
            .contains("a recipe is a JSON object"));
    }
}

#[test]
fn degenerate_cameras_are_refused_and_the_camera_stays() {
    let server = TestServer::start(TestServer::small());
    let before = server.get("/api/camera").json()["camera"].clone();
    for (body, says) in [
        (r#"{"position": [1e38, 0, 0]}"#, "position"),
        (r#"{"target": [0, 2e6, 0]}"#, "target"),
        (
            r#"{"position": [0, 1, 0], "target": [0, 1.00000001, 0]}"#,
            "target",
        ),
        (r#"{"fov": 1e-30}"#, "fov"),
        (r#"{"fov": 0.5}"#, "fov"),
        (r#"{"fov": 171}"#, "fov"),
        (r#"{"position": [0, 1e39, 0]}"#, "position"),
    ] {
        let reply = server.put("/api/camera", body.as_bytes());
        assert_eq!(reply.status, 422, "{body}: {}", reply.text());
        let detail = reply.json()["detail"].as_str().unwrap_or("").to_string();
        assert!(
            detail.contains(says) || detail.contains("finite"),
            "{body}: {detail}"
        );
    }
    assert_eq!(server.get("/api/camera").json()["camera"], before);
    let ok = server.put("/api/camera", br#"{"fov": 170}"#);
    assert_eq!(ok.status, 200, "{}", ok.text());
}

#[test]
fn a_cube_with_nan_entries_says_not_finite_and_names_the_line() {
    let server = TestServer::start(TestServer::small());
    let body = "LUT_3D_SIZE 2\n0 0 0\n1 0 0\n0 1 0\nnan 1 0\n0 0 1\n1 0 1\n0 1 1\n1 1 1\n";
    let reply = server.put("/api/lut", body.as_bytes());
    assert_eq!(reply.status, 422, "{}", reply.text());
    let json = reply.json();
    assert_eq!(json["line"], 5, "{json}");
    assert!(json["detail"].as_str().unwrap_or("").contains("not finite"));
}

#[test]
fn compressed_luts_count_by_the_lattice_they_declare() {
    let mut args = TestServer::small();
    args.limits.max_lut_size = 17;
    let server = TestServer::start(args);
    // A level-5 Hald PNG is a 25³ LUT in a file of a few KB.
    let hald = lut_tools::formats::Format::Hald
        .write(
            &lut_tools::Lut::new(
                lut_tools::lut::Cube::identity(25, [0.0; 3], [1.0; 3]).expect("identity"),
            ),
            lut_tools::formats::WriteOptions::default(),
        )
        .expect("hald");
    let reply = raw(
        server.addr,
        "PUT /api/lut?format=hald HTTP/1.1\r\nHost: 127.0.0.1",
        &hald,
    );
    assert_eq!(reply.status, 422, "{}", reply.text());
    assert!(reply.text().contains("17"), "{}", reply.text());
    let reply = server.put("/api/recipe?size=25", b"{}");
    assert_eq!(reply.status, 422, "{}", reply.text());
    put_lut_ok(&server, 0.9);
}

/// A 4096×4096 PNG of one colour: a level-16 Hald CLUT (256³) in about 60 KB, encoded a row
/// at a time so that the test holds no image.
fn tiny_file_huge_hald() -> Vec<u8> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, 4096, 4096);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_compression(png::Compression::Best);
    let mut writer = encoder.write_header().expect("header");
    let mut rows = writer.stream_writer().expect("stream");
    let row = [90u8; 4096 * 3];
    (0..4096).for_each(|_| rows.write_all(&row).expect("row"));
    rows.finish().expect("finish");
    drop(writer);
    out
}

#[test]
fn a_small_hald_png_declaring_256_cubed_is_refused_before_it_is_decoded() {
    let server = TestServer::start(TestServer::small());
    let hald = tiny_file_huge_hald();
    assert!(hald.len() < 100_000, "{} bytes", hald.len());
    let before = rss_mib();
    let reply = raw(
        server.addr,
        "PUT /api/lut HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: image/png",
        &hald,
    );
    assert_eq!(reply.status, 422, "{}", reply.text());
    assert!(reply.text().contains("256"), "{}", reply.text());
    let grew = rss_mib() - before;
    assert!(grew < 64.0, "RSS grew {grew:.0} MiB");
}

/// A browser sends a cross-site POST with a form's content type without asking first, and
/// DNS rebinding makes a hostile name resolve to loopback.
#[test]
fn hostile_pages_cannot_change_the_grade_or_read_it() {
    let mut args = TestServer::small();
    args.allow_hosts = vec!["grading.studio.example".into()];
    let server = TestServer::start(args);
    let before = server.stats()["lut"]["id"].clone();
    let lut = cube_bytes(&scaled_lut(0.5, 5));
    let host = format!("Host: {}", server.addr);
    for (head, status) in [
        // Cross-site, as a form or a no-preflight fetch sends it.
        (
            format!("POST /api/lut HTTP/1.1\r\n{host}\r\nOrigin: http://evil.example\r\nContent-Type: text/plain"),
            403,
        ),
        // A page on another port of loopback is another origin.
        (
            format!("POST /api/lut HTTP/1.1\r\n{host}\r\nOrigin: http://127.0.0.1:1\r\nContent-Type: application/json"),
            403,
        ),
        // No Origin at all, but a form's shape and no token.
        (
            format!("POST /api/lut HTTP/1.1\r\n{host}\r\nContent-Type: application/x-www-form-urlencoded"),
            403,
        ),
        // A rebound name, for a mutation and for a read.
        (
            "PUT /api/lut HTTP/1.1\r\nHost: evil.example:8080".to_string(),
            421,
        ),
        (
            "GET /api/stats HTTP/1.1\r\nHost: evil.example".to_string(),
            421,
        ),
    ] {
        let body: &[u8] = if head.starts_with("GET") { b"" } else { &lut };
        let reply = raw(server.addr, &head, body);
        assert_eq!(reply.status, status, "{head}: {}", reply.text());
        assert!(reply.header("access-control-allow-origin").is_none());
    }
    assert_eq!(server.stats()["lut"]["id"], before);

    // The page Kiln serves, a tool sending the header, and an allowed name all work.
    for head in [
        format!(
            "PUT /api/lut HTTP/1.1\r\n{host}\r\nOrigin: http://{}",
            server.addr
        ),
        format!("POST /api/lut HTTP/1.1\r\n{host}\r\nX-Kiln: 1\r\nContent-Type: text/plain"),
        format!("POST /api/lut HTTP/1.1\r\n{host}\r\nContent-Type: application/octet-stream"),
        "PUT /api/lut HTTP/1.1\r\nHost: localhost:8080".to_string(),
        "PUT /api/lut HTTP/1.1\r\nHost: grading.studio.example".to_string(),
    ] {
        let reply = raw(server.addr, &head, &lut);
        assert_eq!(reply.status, 200, "{head}: {}", reply.text());
    }
}

#[test]
fn an_origin_named_by_cors_may_post_and_read() {
    let mut args = TestServer::small();
    args.cors = vec!["http://tool.example".into()];
    let server = TestServer::start(args);
    let host = format!("Host: {}", server.addr);
    let lut = cube_bytes(&scaled_lut(0.5, 5));
    let reply = raw(
        server.addr,
        &format!("PUT /api/lut HTTP/1.1\r\n{host}\r\nOrigin: http://tool.example"),
        &lut,
    );
    assert_eq!(reply.status, 200, "{}", reply.text());
    assert_eq!(
        reply.header("access-control-allow-origin"),
        Some("http://tool.example")
    );
    let preflight = raw(
        server.addr,
        &format!("OPTIONS /api/lut HTTP/1.1\r\n{host}\r\nOrigin: http://tool.example\r\nAccess-Control-Request-Method: PUT\r\nAccess-Control-Request-Headers: content-type"),
        b"",
    );
    assert!(preflight.status < 300, "{}", preflight.status);
    assert!(preflight
        .header("access-control-allow-methods")
        .is_some_and(|m| m.contains("PUT")));
    let other = raw(
        server.addr,
        &format!("PUT /api/lut HTTP/1.1\r\n{host}\r\nOrigin: http://other.example"),
        &lut,
    );
    assert_eq!(other.status, 403);
}

/// The real binary: SIGTERM with a stuck watcher target, a stalled upload and a long poll in
/// flight still ends the process within two seconds, and it says what it abandoned.
#[cfg(unix)]
#[test]
fn sigterm_ends_the_server_within_two_seconds_whatever_is_stuck() {
    use std::io::BufRead;
    use std::process::{Command, Stdio};
    let dir = tempfile::tempdir().expect("tempdir");
    let fifo = dir.path().join("grade.cube");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo")
        .success());
    let mut child = Command::new(env!("CARGO_BIN_EXE_kiln"))
        .args([
            "serve",
            "--addr",
            "127.0.0.1:0",
            "--size",
            "64x36",
            "--fps",
            "10",
        ])
        .arg("--watch")
        .arg(&fifo)
        .env("NODEVICE_SELECT", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("kiln serve");
    let stdout = child.stdout.take().expect("stdout");
    let mut line = String::new();
    std::io::BufReader::new(stdout)
        .read_line(&mut line)
        .expect("the address line");
    let addr: SocketAddr = line
        .trim()
        .trim_start_matches("kiln serve: http://")
        .trim_end_matches('/')
        .parse()
        .unwrap_or_else(|e| panic!("{line}: {e}"));
    let mut stalled = TcpStream::connect(addr).expect("connect");
    stalled
        .write_all(
            b"PUT /api/lut HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 100000\r\n\r\nLUT_3D",
        )
        .expect("write");
    let mut poll = TcpStream::connect(addr).expect("connect");
    poll.write_all(b"GET /api/frame/next?after=999999 HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
        .expect("write");
    std::thread::sleep(Duration::from_millis(300));
    let term = Instant::now();
    rustix::process::kill_process(
        rustix::process::Pid::from_child(&child),
        rustix::process::Signal::TERM,
    )
    .expect("SIGTERM");
    let status = eventually(Duration::from_secs(10), || child.try_wait().ok().flatten())
        .expect("the server exits");
    let took = term.elapsed();
    let mut stderr = String::new();
    child
        .stderr
        .take()
        .expect("stderr")
        .read_to_string(&mut stderr)
        .expect("stderr");
    assert!(
        took < Duration::from_secs(2),
        "exit took {took:?}\n{stderr}"
    );
    assert!(status.success(), "{status:?}\n{stderr}");
    assert!(stderr.contains("abandon"), "{stderr}");
}
