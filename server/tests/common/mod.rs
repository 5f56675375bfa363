//! Shared by the server's tests and benchmarks: an in-process server on its own runtime, a tiny
//! blocking HTTP/1.1 client and Server-Sent Events reader over loopback, and LUT helpers.
#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

use lut_tools::apply::{apply_pixels, ApplyOptions, Interpolation};
use lut_tools::formats::{Format, WriteOptions};
use lut_tools::lut::Cube;
use lut_tools::{bake, Lut, Recipe};
use server::serve::{self, ServeArgs, Server};

/// A server on an ephemeral loopback port, running on its own runtime; stopped on drop.
pub struct TestServer {
    runtime: tokio::runtime::Runtime,
    server: Option<Server>,
    pub addr: SocketAddr,
}

impl TestServer {
    pub fn start(args: ServeArgs) -> Self {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .expect("runtime");
        let server = runtime.block_on(serve::start(args)).expect("server starts");
        let addr = server.addr;
        Self {
            runtime,
            server: Some(server),
            addr,
        }
    }

    /// Small frames, few of them: what the tests use.
    pub fn small() -> ServeArgs {
        let mut args = ServeArgs::local((64, 36));
        args.fps = 10;
        args
    }

    /// Shuts down now; returns how long that took.
    pub fn stop(mut self) -> Duration {
        let server = self.server.take().expect("running");
        let start = Instant::now();
        self.runtime.block_on(async {
            tokio::time::timeout(Duration::from_secs(20), server.shutdown())
                .await
                .expect("shutdown within 20 s");
        });
        start.elapsed()
    }

    pub fn state(&self) -> &serve::AppState {
        &self.server.as_ref().expect("running").state
    }

    pub fn get(&self, path: &str) -> Reply {
        request(self.addr, "GET", path, &[], b"")
    }

    pub fn put(&self, path: &str, body: &[u8]) -> Reply {
        request(self.addr, "PUT", path, &[], body)
    }

    pub fn stats(&self) -> serde_json::Value {
        self.get("/api/stats").json()
    }

    pub fn events(&self) -> EventReader {
        EventReader::connect(self.addr)
    }
}

impl Drop for TestServer {
    fn drop(&mut self) {
        if let Some(server) = self.server.take() {
            self.runtime.block_on(async {
                tokio::time::timeout(Duration::from_secs(20), server.shutdown())
                    .await
                    .expect("shutdown within 20 s");
            });
        }
    }
}

#[derive(Debug)]
pub struct Reply {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
}

impl Reply {
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }

    pub fn json(&self) -> serde_json::Value {
        serde_json::from_slice(&self.body).unwrap_or_else(|e| {
            panic!(
                "not JSON ({e}): {} {}",
                self.status,
                String::from_utf8_lossy(&self.body)
            )
        })
    }

    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }
}

/// One request on a fresh connection (`Connection: close`).
pub fn request(
    addr: SocketAddr,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: &[u8],
) -> Reply {
    try_request(addr, method, path, headers, body).expect("HTTP request")
}

pub fn try_request(
    addr: SocketAddr,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: &[u8],
) -> std::io::Result<Reply> {
    let mut stream = TcpStream::connect(addr)?;
    stream.set_read_timeout(Some(Duration::from_secs(30)))?;
    stream.set_nodelay(true)?;
    let mut head = format!(
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\nContent-Length: {}\r\n",
        body.len()
    );
    for (k, v) in headers {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    head.push_str("\r\n");
    stream.write_all(head.as_bytes())?;
    stream.write_all(body)?;
    let mut raw = Vec::new();
    stream.read_to_end(&mut raw)?;
    parse_reply(&raw)
}

pub fn parse_reply(raw: &[u8]) -> std::io::Result<Reply> {
    let bad = |m: &str| std::io::Error::new(std::io::ErrorKind::InvalidData, m.to_string());
    let split = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .ok_or_else(|| bad("no end of headers"))?;
    let head = String::from_utf8_lossy(&raw[..split]);
    let mut lines = head.split("\r\n");
    let status = lines
        .next()
        .and_then(|l| l.split(' ').nth(1))
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| bad("no status"))?;
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
        .collect();
    let mut body = raw[split + 4..].to_vec();
    let chunked = headers.iter().any(|(k, v)| {
        k.eq_ignore_ascii_case("transfer-encoding") && v.eq_ignore_ascii_case("chunked")
    });
    if chunked {
        let mut out = Vec::new();
        let mut rest = &body[..];
        while let Some(end) = rest.windows(2).position(|w| w == b"\r\n") {
            let size = usize::from_str_radix(String::from_utf8_lossy(&rest[..end]).trim(), 16)
                .map_err(|_| bad("bad chunk size"))?;
            if size == 0 {
                break;
            }
            let start = end + 2;
            out.extend_from_slice(
                rest.get(start..start + size)
                    .ok_or_else(|| bad("short chunk"))?,
            );
            rest = rest.get(start + size + 2..).unwrap_or_default();
        }
        body = out;
    }
    Ok(Reply {
        status,
        headers,
        body,
    })
}

#[derive(Debug, Clone)]
pub struct SseEvent {
    pub name: String,
    pub data: serde_json::Value,
}

/// A blocking reader of `GET /api/events`.
pub struct EventReader {
    reader: BufReader<TcpStream>,
}

impl EventReader {
    pub fn connect(addr: SocketAddr) -> Self {
        let mut stream = TcpStream::connect(addr).expect("connect events");
        stream
            .write_all(format!("GET /api/events HTTP/1.1\r\nHost: {addr}\r\n\r\n").as_bytes())
            .expect("request events");
        stream
            .set_read_timeout(Some(Duration::from_millis(200)))
            .expect("timeout");
        let mut reader = BufReader::new(stream);
        // Skip the response head.
        let deadline = Instant::now() + Duration::from_secs(10);
        let mut line = String::new();
        loop {
            line.clear();
            match reader.read_line(&mut line) {
                Ok(_) if line == "\r\n" => break,
                Ok(0) => panic!("events stream closed"),
                Ok(_) => {}
                Err(_) if Instant::now() < deadline => {}
                Err(e) => panic!("no events head: {e}"),
            }
        }
        Self { reader }
    }

    /// The next event of any kind, or `None` after `timeout`.
    pub fn next(&mut self, timeout: Duration) -> Option<SseEvent> {
        let deadline = Instant::now() + timeout;
        let (mut name, mut data) = (String::new(), String::new());
        let mut line = String::new();
        while Instant::now() < deadline {
            line.clear();
            match self.reader.read_line(&mut line) {
                Ok(0) => return None,
                Ok(_) => {}
                Err(_) => continue,
            }
            // Chunk-size lines of the chunked encoding are hex digits only; skip them.
            let l = line.trim_end_matches(['\r', '\n']);
            if let Some(v) = l.strip_prefix("event:") {
                name = v.trim().to_string();
            } else if let Some(v) = l.strip_prefix("data:") {
                data.push_str(v.trim());
            } else if l.is_empty() && !name.is_empty() {
                let data = serde_json::from_str(&data).unwrap_or(serde_json::Value::Null);
                return Some(SseEvent { name, data });
            }
        }
        None
    }

    /// The next event named `name` (skipping others), within `timeout`.
    pub fn wait_for(&mut self, name: &str, timeout: Duration) -> Option<SseEvent> {
        self.wait_until(timeout, |e| e.name == name)
    }

    pub fn wait_until(
        &mut self,
        timeout: Duration,
        mut want: impl FnMut(&SseEvent) -> bool,
    ) -> Option<SseEvent> {
        let deadline = Instant::now() + timeout;
        while let Some(left) = deadline.checked_duration_since(Instant::now()) {
            match self.next(left) {
                Some(e) if want(&e) => return Some(e),
                Some(_) => {}
                None => return None,
            }
        }
        None
    }
}

/// The startup preset baked at `size`, every output scaled by `k`: distinct LUTs on demand.
pub fn scaled_lut(k: f32, size: usize) -> Lut {
    let base = bake(&Recipe::from_preset("uncharted2-blog"), size)
        .expect("bake")
        .lut;
    let c = &base.cube;
    let data = c.data().iter().map(|v| v.map(|x| x * k)).collect();
    Lut::new(Cube::new(c.size(), c.domain_min, c.domain_max, data).expect("cube"))
}

pub fn cube_bytes(lut: &Lut) -> Vec<u8> {
    Format::Cube
        .write(lut, WriteOptions::default())
        .expect("write cube")
}

pub fn decode_png(bytes: &[u8]) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().expect("png header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("png frame");
    buf.truncate(info.buffer_size());
    assert_eq!(info.color_type, png::ColorType::Rgb);
    (info.width, info.height, buf)
}

pub fn decode_exr(bytes: &[u8]) -> lut_tools::image_io::RgbImage {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("hdr.exr");
    std::fs::write(&path, bytes).expect("write exr");
    lut_tools::image_io::read_image(&path).expect("read exr")
}

/// The largest per-channel difference between the server's final frame and lut-tools' CPU
/// apply of its HDR frame through `lut`, and the final frame's LUT id.
pub fn final_vs_cpu(server: &TestServer, lut: &Lut) -> (f32, String) {
    final_vs_cpu_with(server, lut, Interpolation::Tetrahedral)
}

/// As [`final_vs_cpu`], with the CPU apply in `interpolation`.
pub fn final_vs_cpu_with(
    server: &TestServer,
    lut: &Lut,
    interpolation: Interpolation,
) -> (f32, String) {
    let final_ = server.get("/api/frame?format=png");
    assert_eq!(final_.status, 200, "{}", final_.text());
    let hdr = server.get("/api/frame?stage=hdr&format=exr");
    assert_eq!(hdr.status, 200, "{}", hdr.text());
    let (w, _, rgb8) = decode_png(&final_.body);
    let mut pixels = decode_exr(&hdr.body).pixels;
    let options = ApplyOptions {
        interpolation,
        encode_input_srgb: true,
        threads: 1,
    };
    apply_pixels(lut, &mut pixels, w as usize, options, &|_| {}).expect("cpu apply");
    let mut worst = 0.0f32;
    for (gpu, cpu) in rgb8.chunks_exact(3).zip(&pixels) {
        for k in 0..3 {
            worst = worst.max((f32::from(gpu[k]) / 255.0 - cpu[k]).abs());
        }
    }
    let id = final_.header("x-kiln-lut-id").unwrap_or("").to_string();
    (worst, id)
}

/// 0.5/255 (8-bit rounding) plus the LUT pass's 2e-4, as in the renderer's own test.
pub const FRAME_TOLERANCE: f32 = 0.5 / 255.0 + 2e-4;
