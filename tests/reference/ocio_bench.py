#!/usr/bin/env python3
"""OpenColorIO CPU timings for a LUT file, to put next to `lut bench`.

  ocio_bench.py LUT [--threads 1] [--interp tetrahedral|trilinear] [--repeats 9] [--json]
      load_ms       median time to load the file and build its CPU processor from scratch:
                    ClearAllCaches() (OCIO's file cache) + a raw config with
                    PROCESSOR_CACHE_OFF + getProcessor(FileTransform) + getDefaultCPUProcessor()
      apply_mpix_s  median Mpix/s of CPUProcessor.apply(PackedImageDesc) over a 1920x1080 float32
                    RGB image of uniform random values in [0, 2] (the input is restored outside
                    the timed region before every run)

  ocio_bench.py LUT --bake-cube OUT [--size 65] [--json]
      bake_ms       median time for OCIO's Baker to bake CDL + FileTransform(LUT) into a size³
                    cube (format from OUT's extension: .cube resolve_cube, .spi3d, .csp, .3dl
                    flame, .clf CLF); OUT keeps the last bake

Threads: OCIO has no threading option for CPU processors; one apply() call runs a single scanline
loop on the calling thread (OCIO 2.6 CPUProcessor::Impl::apply). --threads 1 (the default) is
therefore OCIO's own single-threaded speed. --threads N > 1 splits the image into N horizontal
bands applied concurrently from N Python threads (the binding releases the GIL), i.e. what a
host application that parallelises OCIO itself would get. Run with `taskset -c 0` as well to pin
the process when comparing single-core numbers. Timings use time.perf_counter_ns.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import threading
import time
from pathlib import Path

import numpy as np
import PyOpenColorIO as ocio

WIDTH, HEIGHT = 1920, 1080
INTERPS = {"tetrahedral": ocio.INTERP_TETRAHEDRAL, "trilinear": ocio.INTERP_LINEAR}
BAKE_FORMATS = {".cube": "resolve_cube", ".spi3d": "spi3d", ".csp": "cinespace",
                ".3dl": "flame", ".clf": "Academy/ASC Common LUT Format", ".itx": "iridas_itx"}


def fresh_config() -> ocio.Config:
    cfg = ocio.Config.CreateRaw()
    cfg.setProcessorCacheFlags(ocio.PROCESSOR_CACHE_OFF)
    return cfg


def load(path: str, interp) -> ocio.CPUProcessor:
    ocio.ClearAllCaches()
    cfg = fresh_config()
    proc = cfg.getProcessor(ocio.FileTransform(src=path, interpolation=interp))
    return proc.getDefaultCPUProcessor()


def time_load(path: str, interp, repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        load(path, interp)
        out.append((time.perf_counter_ns() - t0) / 1e6)
    return out


def time_apply(cpu, threads: int, repeats: int, seed: int = 1) -> list[float]:
    src = np.random.default_rng(seed).uniform(0.0, 2.0, (HEIGHT, WIDTH, 3)).astype(np.float32)
    work = np.empty_like(src)
    bands = np.array_split(work, threads, axis=0)  # contiguous row bands (views of work)
    descs = [ocio.PackedImageDesc(b, b.shape[1], b.shape[0], 3) for b in bands]
    seconds = []
    cpu.apply(ocio.PackedImageDesc(src.copy(), WIDTH, HEIGHT, 3))  # warm-up
    for _ in range(repeats):
        np.copyto(work, src)
        if threads == 1:
            t0 = time.perf_counter_ns()
            cpu.apply(descs[0])
            t1 = time.perf_counter_ns()
        else:
            start = threading.Barrier(threads + 1)
            def worker(d):
                start.wait()
                cpu.apply(d)
            pool = [threading.Thread(target=worker, args=(d,)) for d in descs]
            for t in pool:
                t.start()
            start.wait()
            t0 = time.perf_counter_ns()
            for t in pool:
                t.join()
            t1 = time.perf_counter_ns()
        seconds.append((t1 - t0) / 1e9)
    return seconds


def bake(lut: str, out: Path, size: int, repeats: int) -> tuple[list[float], str]:
    fmt = BAKE_FORMATS.get(out.suffix.lower())
    if fmt is None:
        raise SystemExit(f"ocio_bench: no OCIO baker for {out.suffix!r} (one of {sorted(BAKE_FORMATS)})")
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        ocio.ClearAllCaches()
        cfg = ocio.Config()
        cfg.setProcessorCacheFlags(ocio.PROCESSOR_CACHE_OFF)
        cfg.addColorSpace(ocio.ColorSpace(name="ref"))
        cfg.setRole("scene_linear", "ref")
        cdl = ocio.CDLTransform(slope=[1.1, 1.0, 0.9], offset=[0.01, 0.0, -0.01],
                                power=[1.0, 1.1, 0.95], sat=0.9)
        cdl.setStyle(ocio.CDL_NO_CLAMP)
        tgt = ocio.ColorSpace(name="target")
        tgt.setTransform(ocio.GroupTransform([
            cdl, ocio.FileTransform(src=str(Path(lut).resolve()), interpolation=ocio.INTERP_TETRAHEDRAL)]),
            ocio.COLORSPACE_DIR_FROM_REFERENCE)
        cfg.addColorSpace(tgt)
        text = ocio.Baker(cfg, fmt, "ref", "target", cubeSize=size).bake()
        times.append((time.perf_counter_ns() - t0) / 1e6)
    out.write_text(text)
    return times, fmt


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("lut")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--interp", choices=sorted(INTERPS), default="tetrahedral")
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--bake-cube", metavar="OUT", type=Path)
    ap.add_argument("--size", type=int, default=65)
    a = ap.parse_args(argv)
    if a.threads < 1:
        ap.error("--threads must be >= 1")
    lut = str(Path(a.lut).resolve())
    info = {"ocio_version": ocio.__version__, "lut": lut}

    if a.bake_cube:
        times, fmt = bake(lut, a.bake_cube, a.size, a.repeats)
        info.update(bake_ms=statistics.median(times), bake_ms_first=times[0], size=a.size,
                    format=fmt, out=str(a.bake_cube), repeats=a.repeats)
    else:
        interp = INTERPS[a.interp]
        loads = time_load(lut, interp, a.repeats)
        secs = time_apply(load(lut, interp), a.threads, a.repeats)
        mpix = [WIDTH * HEIGHT / 1e6 / s for s in secs]
        info.update(load_ms=statistics.median(loads), load_ms_first=loads[0],
                    apply_mpix_s=statistics.median(mpix), apply_ms=statistics.median(secs) * 1e3,
                    threads=a.threads, interp=a.interp, width=WIDTH, height=HEIGHT,
                    repeats=a.repeats)
    if a.json:
        print(json.dumps(info))
    else:
        for k, v in info.items():
            print(f"{k:14} {v:.3f}" if isinstance(v, float) else f"{k:14} {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
