//! Frame and reload timings: percentiles over the last few thousand samples, for
//! `GET /api/stats` and `GET /metrics` (Prometheus text format).

use std::collections::VecDeque;
use std::fmt::Write;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use lut_tools::stats;
use serde::Serialize;

use crate::serve::engine::Source;

const WINDOW: usize = 4096;

#[derive(Default)]
struct Ring {
    values: VecDeque<f64>,
    count: u64,
    sum: f64,
}

impl Ring {
    fn push(&mut self, v: f64) {
        if self.values.len() == WINDOW {
            self.values.pop_front();
        }
        self.values.push_back(v);
        self.count += 1;
        self.sum += v;
    }

    fn summary(&self) -> Summary {
        let mut values: Vec<f64> = self.values.iter().copied().collect();
        let sorted = stats::sort(&mut values);
        let q = |p: f64| stats::percentile(sorted, p).map(round);
        Summary {
            count: self.count,
            p50: q(0.5),
            p99: q(0.99),
            max: sorted.last().copied().map(round),
        }
    }
}

fn round(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub count: u64,
    pub p50: Option<f64>,
    pub p99: Option<f64>,
    pub max: Option<f64>,
}

#[derive(Default)]
struct Inner {
    frame_ms: Ring,
    frame_ends: VecDeque<Instant>,
    reloads: [Ring; 3],
    superseded: u64,
    failed_frames: u64,
    lut_only_frames: u64,
    lut_only_ms: Ring,
    watch_errors: u64,
    last_watch_error: Option<String>,
    http_errors: u64,
}

#[derive(Default)]
pub struct Stats {
    inner: Mutex<Inner>,
}

fn slot(source: Source) -> usize {
    match source {
        Source::Http => 0,
        Source::Watch => 1,
        Source::Startup => 2,
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Snapshot {
    pub frames: u64,
    /// Frames finished per second over the last two seconds.
    pub fps: f64,
    pub frame_ms: Summary,
    pub reload_ms: ReloadSummaries,
    /// LUTs that were replaced by a newer one before any frame showed them.
    pub superseded: u64,
    pub failed_frames: u64,
    /// Frames that re-ran only the LUT pass for a new LUT (not counted in `frames`).
    pub lut_only_frames: u64,
    /// Wall time of a LUT-only frame (grading and, after a scene frame, the HDR read-back), ms.
    pub lut_only_ms: Summary,
    pub watch_errors: u64,
    pub last_watch_error: Option<String>,
    pub http_errors: u64,
}

#[derive(Debug, Clone, Serialize)]
pub struct ReloadSummaries {
    pub http: Summary,
    pub watch: Summary,
    pub startup: Summary,
}

impl Stats {
    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    pub fn frame(&self, ms: f64, end: Instant) {
        let mut s = self.lock();
        s.frame_ms.push(ms);
        s.frame_ends.push_back(end);
        while s
            .frame_ends
            .front()
            .is_some_and(|t| end.duration_since(*t) > Duration::from_secs(2))
        {
            s.frame_ends.pop_front();
        }
    }

    /// A frame that re-ran only the LUT pass (a new LUT, the camera unmoved); not in the
    /// frame-time figures, which are the scene's.
    pub fn lut_only_frame(&self, ms: f64) {
        let mut s = self.lock();
        s.lut_only_frames += 1;
        s.lut_only_ms.push(ms);
    }

    pub fn failed_frame(&self) {
        self.lock().failed_frames += 1;
    }

    pub fn reload(&self, source: Source, latency_ms: f64) {
        self.lock().reloads[slot(source)].push(latency_ms);
    }

    pub fn superseded(&self) {
        self.lock().superseded += 1;
    }

    pub fn watch_error(&self, message: Option<String>) {
        let mut s = self.lock();
        if message.is_some() {
            s.watch_errors += 1;
        }
        s.last_watch_error = message;
    }

    pub fn http_error(&self) {
        self.lock().http_errors += 1;
    }

    pub fn snapshot(&self) -> Snapshot {
        let s = self.lock();
        let fps = match (s.frame_ends.front(), s.frame_ends.back()) {
            (Some(a), Some(b)) if s.frame_ends.len() > 1 && b > a => {
                (s.frame_ends.len() - 1) as f64 / b.duration_since(*a).as_secs_f64()
            }
            _ => 0.0,
        };
        Snapshot {
            frames: s.frame_ms.count,
            fps: round(fps),
            frame_ms: s.frame_ms.summary(),
            reload_ms: ReloadSummaries {
                http: s.reloads[0].summary(),
                watch: s.reloads[1].summary(),
                startup: s.reloads[2].summary(),
            },
            superseded: s.superseded,
            failed_frames: s.failed_frames,
            lut_only_frames: s.lut_only_frames,
            lut_only_ms: s.lut_only_ms.summary(),
            watch_errors: s.watch_errors,
            last_watch_error: s.last_watch_error.clone(),
            http_errors: s.http_errors,
        }
    }

    /// Prometheus text exposition format.
    pub fn prometheus(&self, lut_id: &str) -> String {
        let s = self.lock();
        let mut out = String::new();
        let summary = |out: &mut String, name: &str, help: &str, label: &str, ring: &Ring| {
            let sum = ring.summary();
            let _ = writeln!(out, "# HELP {name} {help}\n# TYPE {name} summary");
            let sep = if label.is_empty() { "" } else { "," };
            for (q, v) in [("0.5", sum.p50), ("0.99", sum.p99)] {
                if let Some(v) = v {
                    let _ = writeln!(out, "{name}{{{label}{sep}quantile=\"{q}\"}} {v}");
                }
            }
            let braces = if label.is_empty() {
                String::new()
            } else {
                format!("{{{label}}}")
            };
            let _ = writeln!(out, "{name}_sum{braces} {}", round(ring.sum));
            let _ = writeln!(out, "{name}_count{braces} {}", ring.count);
        };
        summary(
            &mut out,
            "kiln_frame_ms",
            "Wall time of a scene frame (every pass), ms.",
            "",
            &s.frame_ms,
        );
        summary(
            &mut out,
            "kiln_lut_only_frame_ms",
            "Wall time of a LUT-only frame (a new LUT over the last scene frame), ms.",
            "",
            &s.lut_only_ms,
        );
        for source in Source::ALL {
            let label = format!("source=\"{}\"", source.name());
            summary(
                &mut out,
                "kiln_reload_latency_ms",
                "LUT arrival (request or file modification) to the end of the first frame showing it, ms.",
                &label,
                &s.reloads[slot(source)],
            );
        }
        let counters = [
            (
                "kiln_luts_superseded_total",
                "LUTs replaced before any frame showed them.",
                s.superseded,
            ),
            (
                "kiln_failed_frames_total",
                "Frames that failed to render.",
                s.failed_frames,
            ),
            (
                "kiln_lut_only_frames_total",
                "Frames that re-ran only the LUT pass for a new LUT.",
                s.lut_only_frames,
            ),
            (
                "kiln_watch_errors_total",
                "Watched-file changes that never parsed.",
                s.watch_errors,
            ),
            (
                "kiln_http_errors_total",
                "Requests answered with an error status.",
                s.http_errors,
            ),
        ];
        for (name, help, v) in counters {
            let _ = writeln!(
                out,
                "# HELP {name} {help}\n# TYPE {name} counter\n{name} {v}"
            );
        }
        let _ = writeln!(
            out,
            "# HELP kiln_lut_info The LUT in use.\n# TYPE kiln_lut_info gauge\nkiln_lut_info{{id=\"{lut_id}\"}} 1"
        );
        out
    }
}
