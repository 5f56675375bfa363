//! Fuzz regressions: every file in `tests/fuzz-regressions/` is an input that once crashed, hung
//! or blew up a parser under `cargo fuzz` (see `fuzz/README.md`), or a hand-made nasty input
//! (huge declared sizes over tiny bodies, deep nesting, megabyte lines). The file-name prefix up
//! to the first `-` names the fuzz target, and so the parser: `cube`, `spi3d`, `spi1d`,
//! `threedl`, `houdini`, `truelight`, `csp`, `clf`, `exr`, `png`, `tiff`, `hald`, `vf`,
//! `pandora`, `look`, `recipe`, `cdl` or `sniff` (sniffed, then read as what the sniff found).
//! Each parser must return, Ok or Err, without panicking, in reasonable time, and without a huge
//! allocation (which `cargo fuzz` reports as out-of-memory; in a plain process a huge zeroed
//! allocation is lazily mapped and would go unnoticed, so this test counts the bytes live on the
//! heap through a wrapper around the system allocator).

// The counting allocator below is the only unsafe code: `GlobalAlloc` is an unsafe trait.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use lut_tools::formats::Format;
use lut_tools::recipe::Recipe;

/// Fewer files than this means the folder went missing or was emptied.
const MIN_FILES: usize = 8;
/// Generous even for a debug build; a parser that takes this long on a small file is a bug.
const SLOW: Duration = Duration::from_secs(20);
/// Most heap bytes a parser may hold at once for one of these small files. A legitimate 256³
/// LUT takes about 200 MB per copy of its lattice; none of these files holds one.
const HUGE: usize = 1 << 30;

/// The system allocator, counting the bytes live and their peak.
struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn allocated(size: usize) {
    let live = LIVE.fetch_add(size, Ordering::Relaxed) + size;
    PEAK.fetch_max(live, Ordering::Relaxed);
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            allocated(layout.size());
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            allocated(layout.size());
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
            allocated(new_size);
        }
        p
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn regressions_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz-regressions")
}

/// The same calls as the fuzz target of that name (`fuzz/fuzz_targets/<target>.rs`).
fn run_target(target: &str, bytes: &[u8], source: &str) {
    // Every input is also sniffed, as an upload without a known extension would be.
    let _ = Format::sniff(bytes);
    let format = match target {
        "cube" => Format::Cube,
        "spi3d" => Format::Spi3d,
        "spi1d" => Format::Spi1d,
        "houdini" => Format::Houdini,
        "truelight" => Format::Truelight,
        "vf" => Format::NukeVf,
        "pandora" => Format::Pandora,
        "look" => Format::Look,
        "threedl" => Format::ThreeDl,
        "csp" => Format::Csp,
        "clf" => Format::Clf,
        "exr" => Format::Exr,
        "png" => Format::Png,
        "tiff" => Format::Tiff,
        "hald" => Format::Hald,
        "sniff" => {
            if let Some(format) = Format::sniff(bytes) {
                let _ = format.read(bytes, source);
            }
            return;
        }
        "cdl" => {
            if let Ok(text) = std::str::from_utf8(bytes) {
                if let Ok(recipe) = lut_tools::recipe::asc_cdl::read(text, None) {
                    let _ = recipe.compile();
                }
            }
            return;
        }
        "recipe" => {
            let Ok(text) = std::str::from_utf8(bytes) else {
                return;
            };
            let Ok(recipe) = Recipe::from_json(text, source) else {
                return;
            };
            if recipe.compile().is_ok() {
                let _ = lut_tools::bake::bake(&recipe, 5);
            }
            return;
        }
        other => panic!("{source}: unknown fuzz target prefix `{other}`"),
    };
    let _ = format.read(bytes, source);
}

fn regression_files() -> Vec<PathBuf> {
    let dir = regressions_dir();
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| entry.expect("directory entry").path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

#[test]
fn every_regression_input_returns_without_panicking() {
    let files = regression_files();
    assert!(
        files.len() >= MIN_FILES,
        "{} holds {} files, expected at least {MIN_FILES}",
        regressions_dir().display(),
        files.len()
    );
    let mut failures = Vec::new();
    for path in &files {
        let name = path
            .file_name()
            .and_then(|n| n.to_str())
            .expect("UTF-8 file name")
            .to_string();
        let target = name.split('-').next().unwrap_or_default().to_string();
        let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{name}: {e}"));
        // Straight to stderr, past the test harness's capture: a stack overflow aborts the
        // process before captured output is shown, and this line then names the culprit.
        let _ = writeln!(std::io::stderr(), "fuzz regression: {name}");
        let before = LIVE.load(Ordering::Relaxed);
        PEAK.store(before, Ordering::Relaxed);
        let started = Instant::now();
        let outcome = std::panic::catch_unwind(|| run_target(&target, &bytes, &name));
        let took = started.elapsed();
        let peak = PEAK.load(Ordering::Relaxed).saturating_sub(before);
        if peak > HUGE {
            failures.push(format!(
                "{name}: held {peak} bytes at once on the heap, more than {HUGE}"
            ));
        }
        match outcome {
            Err(panic) => {
                let message = panic
                    .downcast_ref::<String>()
                    .map(String::as_str)
                    .or_else(|| panic.downcast_ref::<&str>().copied())
                    .unwrap_or("(non-string panic)");
                failures.push(format!("{name}: panicked: {message}"));
            }
            Ok(()) if took > SLOW => {
                failures.push(format!("{name}: took {took:?}, more than {SLOW:?}"));
            }
            Ok(()) => {}
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} regression inputs failed:\n{}",
        failures.len(),
        files.len(),
        failures.join("\n")
    );
}

#[test]
fn every_file_name_names_a_fuzz_target() {
    const TARGETS: [&str; 17] = [
        "cube",
        "spi3d",
        "spi1d",
        "threedl",
        "houdini",
        "truelight",
        "vf",
        "pandora",
        "look",
        "csp",
        "clf",
        "exr",
        "png",
        "tiff",
        "hald",
        "recipe",
        "cdl",
    ];
    for path in regression_files() {
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let target = name.split('-').next().unwrap_or("");
        assert!(
            TARGETS.contains(&target),
            "{name}: the prefix before `-` must be one of {TARGETS:?}"
        );
    }
}
