//! `lut report`: error against run time over cube sizes × interpolation × lattice spacing, for the
//! documented example recipe. Writes `report.json`, `report.md` and `report.svg`.

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use crate::apply::{ApplyOptions, Interpolation};
use crate::bake::bake;
use crate::bench::{median_ms, random_image, time_apply, BENCH_HEIGHT, BENCH_WIDTH};
use crate::check::{check, sample_domain, Reference, Stats};
use crate::error::{Error, Result};
use crate::recipe::{LatticeSpacing, Recipe};

/// The recipe of the README and the issue: every grade op and the blog tonemap.
pub const EXAMPLE_RECIPE: &str = include_str!("../recipes/example-grade.json");

pub const REPORT_SIZES: [usize; 5] = [9, 17, 33, 65, 129];
/// Samples of the fixed error set: corners, grey axis and edges to the domain edge, then random.
pub const ERROR_SAMPLES: usize = 200_000;

#[derive(Debug, Clone, Serialize)]
pub struct Row {
    pub size: usize,
    pub interpolation: String,
    pub shaper: String,
    pub bake_ms: f64,
    pub apply_mpix_s_1_thread: f64,
    pub apply_mpix_s_all_threads: f64,
    pub abs: Stats,
    pub delta_e_2000: Stats,
}

#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub recipe: serde_json::Value,
    pub threads: usize,
    pub image: String,
    pub error_samples: usize,
    pub rows: Vec<Row>,
}

pub fn example_recipe() -> Result<Recipe> {
    Recipe::from_json(EXAMPLE_RECIPE, "recipes/example-grade.json")
}

/// Runs the sweep; `progress(done, total)` after each configuration.
pub fn run(recipe: &Recipe, sizes: &[usize], progress: &dyn Fn(usize, usize)) -> Result<Report> {
    let shapers = [LatticeSpacing::Srgb, LatticeSpacing::Log2];
    let interps = [Interpolation::Trilinear, Interpolation::Tetrahedral];
    let total = sizes.len() * shapers.len() * interps.len();
    let max = recipe.domain.max as f32;
    let inputs = sample_domain([0.0; 3], [max; 3], ERROR_SAMPLES, 2016);
    let image = random_image(max, 7);
    let mut rows = Vec::with_capacity(total);
    for shaper in shapers {
        let mut recipe = recipe.clone();
        recipe.domain.shaper = shaper;
        let compiled = recipe.compile()?;
        for &size in sizes {
            let mut lut = None;
            let bake_ms = median_ms(3, || {
                lut = Some(bake(&recipe, size)?.lut);
                Ok(())
            })?;
            let lut = lut.ok_or_else(|| Error::Usage("no bake".into()))?;
            for interpolation in interps {
                let throughput = |threads: usize| -> Result<f64> {
                    let options = ApplyOptions {
                        interpolation,
                        encode_input_srgb: false,
                        threads,
                    };
                    let ms = time_apply(&lut, &image, options, 3)?;
                    Ok((BENCH_WIDTH * BENCH_HEIGHT) as f64 / 1e3 / ms)
                };
                let one = throughput(1)?;
                let all = throughput(0)?;
                let (errors, _) = check(
                    &lut,
                    &Reference::Recipe(&compiled),
                    &inputs,
                    interpolation,
                    false,
                );
                rows.push(Row {
                    size,
                    interpolation: format!("{interpolation:?}").to_lowercase(),
                    shaper: format!("{shaper:?}").to_lowercase(),
                    bake_ms,
                    apply_mpix_s_1_thread: one,
                    apply_mpix_s_all_threads: all,
                    abs: errors.abs,
                    delta_e_2000: errors.delta_e_2000,
                });
                progress(rows.len(), total);
            }
        }
    }
    Ok(Report {
        recipe: serde_json::to_value(recipe).unwrap_or_default(),
        threads: rayon::current_num_threads(),
        image: format!("{BENCH_WIDTH}x{BENCH_HEIGHT} float RGB, uniform random in [0, {max}]"),
        error_samples: inputs.len(),
        rows,
    })
}

pub fn markdown(report: &Report) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "| size | interp | shaper | bake ms | apply Mpix/s (1 thread) | apply Mpix/s ({} threads) | max abs | p99 abs | max ΔE2000 | p99 ΔE2000 |", report.threads);
    let _ = writeln!(md, "|---:|---|---|---:|---:|---:|---:|---:|---:|---:|");
    for r in &report.rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.2} | {:.1} | {:.1} | {:.2e} | {:.2e} | {:.4} | {:.4} |",
            r.size,
            r.interpolation,
            r.shaper,
            r.bake_ms,
            r.apply_mpix_s_1_thread,
            r.apply_mpix_s_all_threads,
            r.abs.max,
            r.abs.p99,
            r.delta_e_2000.max,
            r.delta_e_2000.p99
        );
    }
    md
}

/// Max ΔE2000 (log scale) against single-thread apply time per megapixel.
pub fn svg(report: &Report) -> String {
    let (w, h, pad) = (720.0, 420.0, 60.0);
    let points: Vec<(f64, f64, &Row)> = report
        .rows
        .iter()
        .map(|r| {
            (
                1e3 / r.apply_mpix_s_1_thread,
                r.delta_e_2000.max.max(1e-6),
                r,
            )
        })
        .collect();
    let x_max = points.iter().map(|p| p.0).fold(1e-9, f64::max) * 1.1;
    let (y_lo, y_hi) = points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.1.log10()), hi.max(p.1.log10()))
        });
    let (y_lo, y_hi) = (y_lo.floor(), y_hi.ceil().max(y_lo.floor() + 1.0));
    let px = |x: f64| pad + x / x_max * (w - 2.0 * pad);
    let py = |y: f64| h - pad - (y.log10() - y_lo) / (y_hi - y_lo) * (h - 2.0 * pad);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="11">"#
    );
    let _ = writeln!(
        s,
        r#"<rect width="100%" height="100%" fill="white"/><text x="{}" y="20" font-size="14">Max ΔE2000 against apply time (1 thread, 1920×1080)</text>"#,
        pad
    );
    let _ = writeln!(
        s,
        r#"<line x1="{pad}" y1="{}" x2="{}" y2="{}" stroke="black"/><line x1="{pad}" y1="{pad}" x2="{pad}" y2="{}" stroke="black"/>"#,
        h - pad,
        w - pad,
        h - pad,
        h - pad
    );
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">ms per megapixel</text>"#,
        w / 2.0,
        h - 20.0
    );
    for e in (y_lo as i32)..=(y_hi as i32) {
        let y = py(10f64.powi(e));
        let _ = writeln!(
            s,
            r##"<text x="{}" y="{}" text-anchor="end">1e{e}</text><line x1="{pad}" y1="{y}" x2="{}" y2="{y}" stroke="#ddd"/>"##,
            pad - 5.0,
            y + 4.0,
            w - pad
        );
    }
    for (x, y, r) in &points {
        let colour = match (r.interpolation.as_str(), r.shaper.as_str()) {
            ("tetrahedral", "srgb") => "#d62728",
            ("trilinear", "srgb") => "#1f77b4",
            ("tetrahedral", _) => "#ff9896",
            _ => "#aec7e8",
        };
        let _ = writeln!(
            s,
            r#"<circle cx="{:.1}" cy="{:.1}" r="4" fill="{colour}"><title>{}³ {} {}</title></circle><text x="{:.1}" y="{:.1}">{}</text>"#,
            px(*x),
            py(*y),
            r.size,
            r.interpolation,
            r.shaper,
            px(*x) + 6.0,
            py(*y) - 4.0,
            r.size
        );
    }
    for (i, (label, colour)) in [
        ("tetrahedral, sRGB", "#d62728"),
        ("trilinear, sRGB", "#1f77b4"),
        ("tetrahedral, log2", "#ff9896"),
        ("trilinear, log2", "#aec7e8"),
    ]
    .iter()
    .enumerate()
    {
        let y = pad + 16.0 * i as f64;
        let _ = writeln!(
            s,
            r#"<circle cx="{}" cy="{y}" r="4" fill="{colour}"/><text x="{}" y="{}">{label}</text>"#,
            w - 170.0,
            w - 160.0,
            y + 4.0
        );
    }
    s.push_str("</svg>\n");
    s
}

pub fn write(report: &Report, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let files = [
        (
            "report.json",
            serde_json::to_string_pretty(report).unwrap_or_default(),
        ),
        ("report.md", markdown(report)),
        ("report.svg", svg(report)),
    ];
    for (name, text) in files {
        let path = dir.join(name);
        crate::atomic::write(&path, text.as_bytes())?;
    }
    Ok(())
}
