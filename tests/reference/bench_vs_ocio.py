#!/usr/bin/env python3
"""Kiln's `lut bench` and OpenColorIO side by side, in one run, on the same LUT files.

  bench_vs_ocio.py [--sizes 33,65] [--rounds 5] [--json OUT]

For each size it bakes recipes/example-grade.json with `lut bake`, then alternates, `--rounds`
times, `lut bench --threads 1` and OCIO (ocio_bench.py: single-threaded apply of the same .cube to
a 1920x1080 random image, and load+processor build from scratch), and reports the best of the
rounds for each side and their ratio. Because the load on a shared machine comes and goes within
seconds, it also reports each round's own apply ratio (Kiln and OCIO measured back to back): their
median and their range. It also applies both to the same 256x256 image (with
out-of-domain and non-finite pixels) and reports the largest difference, and times OCIO's Baker
against `lut bake` for a 65³ cube. Both sides take the median of RUNS timed runs per round, and
the best round is reported. "read+write only" is one thread that only reads and writes every
pixel of the image in place: the memory speed no single-thread apply can beat. A benchmark: it
asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import common  # noqa: E402
import ocio_bench  # noqa: E402

RECIPE = HERE.parent.parent / "lut-tools" / "recipes" / "example-grade.json"
# Timed runs per measurement on both sides; each side reports the median of its runs.
RUNS = 7


def lut_bench(size: int) -> dict:
    out = common.run_lut("bench", "--recipe", str(RECIPE), "--size", str(size), "--threads", "1", "--runs", str(RUNS), "--json")
    return json.loads(out.stdout)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="33,65")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory(prefix="kiln-bench-") as tmp:
        tmp = Path(tmp)
        for size in [int(s) for s in args.sizes.split(",")]:
            cube = tmp / f"grade{size}.cube"
            common.run_lut("bake", "--recipe", str(RECIPE), "--size", str(size), "-o", str(cube))
            ours, theirs_apply, theirs_load = [], [], []
            for _ in range(args.rounds):
                ours.append(lut_bench(size))
                cpu = ocio_bench.load(str(cube), ocio_bench.INTERPS["tetrahedral"])
                theirs_apply.append(ocio_bench.WIDTH * ocio_bench.HEIGHT / 1e6 / statistics.median(ocio_bench.time_apply(cpu, 1, RUNS)))
                theirs_load.append(statistics.median(ocio_bench.time_load(str(cube), ocio_bench.INTERPS["tetrahedral"], RUNS)))
            image = common.make_image(7, 256, 256, -0.5, 2.5, n_special=64)
            diff = np.nanmax(np.abs(common.lut_apply(cube, image, tmp) - common.ocio_apply_file(cube, image)))
            row = {
                "size": size,
                "kiln_apply_mpix_s": max(r["apply_mpix_s"] for r in ours),
                "memory_floor_mpix_s": max(r["memory_floor_mpix_s"] for r in ours),
                "ocio_apply_mpix_s": max(theirs_apply),
                "kiln_parse_ms": min(r["parse_ms"] for r in ours),
                "ocio_load_ms": min(theirs_load),
                "kiln_bake_ms": min(r["bake_ms"] for r in ours),
                "max_abs_diff_vs_ocio": float(diff),
                "round_apply_ratios": [k["apply_mpix_s"] / o for k, o in zip(ours, theirs_apply)],
            }
            row["apply_ratio"] = row["kiln_apply_mpix_s"] / row["ocio_apply_mpix_s"]
            row["median_round_apply_ratio"] = statistics.median(row["round_apply_ratios"])
            row["parse_ratio"] = row["ocio_load_ms"] / row["kiln_parse_ms"]
            if size == 65:
                times, _ = ocio_bench.bake(str(cube), tmp / "ocio.cube", 65, 3)
                row["ocio_baker_ms"] = min(times)
            rows.append(row)
    print("| size | Kiln apply Mpix/s (1 thread) | OCIO apply Mpix/s | ratio | ratio per round: median (range) | read+write only Mpix/s | Kiln .cube parse ms | OCIO load ms | ratio | max |Kiln−OCIO| | Kiln bake ms | OCIO Baker ms |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        per_round = r["round_apply_ratios"]
        print(f"| {r['size']} | {r['kiln_apply_mpix_s']:.1f} | {r['ocio_apply_mpix_s']:.1f} | {r['apply_ratio']:.2f}× "
              f"| {r['median_round_apply_ratio']:.2f}× ({min(per_round):.2f}–{max(per_round):.2f}) "
              f"| {r['memory_floor_mpix_s']:.0f} "
              f"| {r['kiln_parse_ms']:.1f} | {r['ocio_load_ms']:.1f} | {r['parse_ratio']:.1f}× | {r['max_abs_diff_vs_ocio']:.2e} "
              f"| {r['kiln_bake_ms']:.2f} | {r.get('ocio_baker_ms', float('nan')):.0f} |")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
