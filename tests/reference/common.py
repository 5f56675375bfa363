"""Shared helpers for the reference checks of Kiln's `lut` CLI.

Runs the CLI, reads and writes float EXR images with the OpenEXR module, builds OpenColorIO
processors without any cache, and holds the numeric conventions (sRGB curve, lattice order) that
the tests compare against.

Facts about OpenColorIO 2.6 these helpers rely on (checked against the pinned wheel):
- `Config.getProcessor` caches processors per config and `FileTransform` caches parsed files
  per path: every helper here uses a config with `PROCESSOR_CACHE_OFF` and calls
  `ClearAllCaches()` before loading a file, so a file rewritten under the same name is re-read.
- `getDefaultCPUProcessor()` uses OPTIMIZATION_DEFAULT, which includes
  OPTIMIZATION_FAST_LOG_EXP_POW: its pow() is an approximation (about 1.3e-5 relative error on a
  CDL power). Analytic references (CDL, sRGB encode) therefore use `OPTIMIZATION_NONE`; LUT
  files (Matrix/Range + LUT1D + LUT3D ops, no pow) use the default processor, as a host would.
- CPU apply is single-threaded (one scanline loop per `apply` call; the binding releases the GIL).
"""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
import unittest
import warnings
from pathlib import Path

import numpy as np
import OpenEXR
import PyOpenColorIO as ocio

# colour warns at import time that matplotlib is missing; nothing here plots.
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    import colour  # noqa: F401
    import colour_hdri  # noqa: F401

REPO_ROOT = Path(__file__).resolve().parents[2]
LUT_BIN = os.environ.get("LUT_BIN", str(REPO_ROOT / "target" / "release" / "lut"))

# The example recipe of the CLI's documentation: sRGB-encoded 0..2 domain, grade, Hable, sRGB out.
EXAMPLE_RECIPE = {
    "domain": {"shaper": "srgb", "max": 2.0},
    "ops": [
        {"op": "exposure", "stops": 0.5},
        {
            "op": "cdl",
            "slope": [1.1, 1, 0.9],
            "offset": [0.01, 0, -0.01],
            "power": [1, 1.1, 0.95],
            "saturation": 0.9,
        },
        {"op": "tonemap", "preset": "uncharted2-gdc"},
    ],
    "output": "srgb",
}

PRESETS = [
    "uncharted2-blog",
    "uncharted2-gdc",
    "uncharted4-talk",
    "piecewise-default",
    "piecewise-soft",
    "piecewise-punchy",
]

INTERPS = {
    # our --interp name -> OCIO interpolation
    "tetrahedral": ocio.INTERP_TETRAHEDRAL,
    "trilinear": ocio.INTERP_LINEAR,
}


# --------------------------------------------------------------------------------------------
# The CLI


class CliError(AssertionError):
    pass


def run_lut(*args, check: bool = True, timeout: float = 120) -> subprocess.CompletedProcess:
    """Runs `lut ARGS...`; with check, a non-zero exit raises an AssertionError that quotes the
    command line and its output, so a failing test says exactly what was run."""
    cmd = [LUT_BIN, *map(str, args)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if check and proc.returncode != 0:
        raise CliError(
            f"command failed (exit {proc.returncode}): {' '.join(cmd)}\n"
            f"stdout: {proc.stdout.strip()[:2000]}\nstderr: {proc.stderr.strip()[:2000]}"
        )
    return proc


def lut_bake(out: Path, *, preset: str | None = None, recipe: dict | None = None,
             size: int | None = None, input_max: float | None = None, tmp: Path | None = None,
             extra: tuple = ()) -> Path:
    args: list = ["bake"]
    if preset is not None:
        args += ["--preset", preset]
    else:
        rpath = Path(tmp or out.parent) / (out.stem + ".recipe.json")
        rpath.write_text(json.dumps(recipe))
        args += ["--recipe", rpath]
    if size is not None:
        args += ["--size", size]
    if input_max is not None:
        args += ["--input-max", input_max]
    args += [*extra, "-o", out]
    run_lut(*args)
    expect_output(out, args)
    return out


def expect_output(path: Path, args) -> None:
    if not Path(path).is_file() or Path(path).stat().st_size == 0:
        raise CliError(f"`lut {' '.join(map(str, args))}` exited 0 but wrote no {path}")


def lut_apply(lut: Path, rgb: np.ndarray, tmp: Path, interp: str = "tetrahedral",
              extra: tuple = (), name: str = "img") -> np.ndarray:
    """Our `lut apply` on an H×W×3(4) float32 image; returns the output image."""
    src = Path(tmp) / f"{name}.in.exr"
    dst = Path(tmp) / f"{name}.{interp}.out.exr"
    write_exr(src, rgb)
    args = ["apply", lut, src, dst, "--interp", interp, *extra]
    run_lut(*args)
    expect_output(dst, args)
    return read_exr(dst)


# --------------------------------------------------------------------------------------------
# EXR


def write_exr(path: Path, img: np.ndarray) -> None:
    """H×W×3 or H×W×4 float32 image as a scanline, ZIP, FLOAT EXR with R, G, B(, A) channels."""
    img = np.ascontiguousarray(img, dtype=np.float32)
    if img.ndim != 3 or img.shape[2] not in (3, 4):
        raise ValueError(f"expected H×W×3|4, got {img.shape}")
    names = "RGBA"[: img.shape[2]]
    channels = {n: np.ascontiguousarray(img[..., i]) for i, n in enumerate(names)}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, channels) as f:
        f.write(str(path))


def read_exr(path: Path) -> np.ndarray:
    """An EXR's R, G, B(, A) channels as an H×W×3|4 float32 array (half is widened)."""
    with OpenEXR.File(str(path), separate_channels=True) as f:
        ch = f.channels()
        names = [n for n in "RGBA" if n in ch]
        if names[:3] != ["R", "G", "B"]:
            raise AssertionError(f"{path}: channels {sorted(ch)} lack R, G, B")
        return np.stack([np.asarray(ch[n].pixels, dtype=np.float32) for n in names], axis=-1)


# --------------------------------------------------------------------------------------------
# OpenColorIO


def ocio_config() -> ocio.Config:
    cfg = ocio.Config.CreateRaw()
    cfg.setProcessorCacheFlags(ocio.PROCESSOR_CACHE_OFF)
    return cfg


def ocio_file_cpu(path: Path, interp=ocio.INTERP_TETRAHEDRAL, optimization=None):
    """A CPU processor for a LUT file, loaded from scratch (file and processor caches cleared)."""
    ocio.ClearAllCaches()
    cfg = ocio_config()
    ft = ocio.FileTransform(src=str(path), interpolation=interp,
                            direction=ocio.TRANSFORM_DIR_FORWARD)
    proc = cfg.getProcessor(ft)
    if optimization is None:
        return proc.getDefaultCPUProcessor()
    return proc.getOptimizedCPUProcessor(optimization)


def ocio_transform_cpu(transform, optimization=ocio.OPTIMIZATION_NONE):
    ocio.ClearAllCaches()
    return ocio_config().getProcessor(transform).getOptimizedCPUProcessor(optimization)


def ocio_apply(cpu, rgb: np.ndarray) -> np.ndarray:
    """Applies a CPU processor to a copy of an H×W×3|4 float32 image through a PackedImageDesc
    (RGBA images go through applyRGBA semantics: alpha is carried)."""
    buf = np.array(rgb, dtype=np.float32, order="C", copy=True)
    if buf.ndim == 2:
        buf = buf[None]
    h, w, c = buf.shape
    cpu.apply(ocio.PackedImageDesc(buf, w, h, c))
    return buf.reshape(np.shape(rgb)) if np.ndim(rgb) == 2 else buf


def ocio_apply_file(path: Path, rgb: np.ndarray, interp: str = "tetrahedral") -> np.ndarray:
    return ocio_apply(ocio_file_cpu(path, INTERPS[interp]), rgb)


def ocio_group_ops(path: Path, interp=ocio.INTERP_TETRAHEDRAL) -> list[str]:
    """What OCIO made of a file, for failure messages (e.g. ['MatrixTransform', 'Lut3DTransform'])."""
    ocio.ClearAllCaches()
    proc = ocio_config().getProcessor(ocio.FileTransform(src=str(path), interpolation=interp))
    return [type(t).__name__ for t in proc.createGroupTransform()]


# --------------------------------------------------------------------------------------------
# Colour conventions


def srgb_decode(u):
    """IEC 61966-2-1 sRGB decode, extended: linear segment at and below 0.04045 (negatives too)."""
    u = np.asarray(u, dtype=np.float64)
    return np.where(u <= 0.04045, u / 12.92, np.abs((u + 0.055) / 1.055) ** 2.4)


def srgb_encode(x):
    x = np.asarray(x, dtype=np.float64)
    return np.where(x <= 0.0031308, x * 12.92, 1.055 * np.abs(x) ** (1 / 2.4) - 0.055)


def lattice_axis(n: int, lo: float, hi: float) -> np.ndarray:
    """Node inputs along one axis, computed as the baker does: lo + (hi - lo) * i / (n - 1)."""
    return lo + (hi - lo) * (np.arange(n, dtype=np.float64) / (n - 1))


def lattice_points(n: int, lo=0.0, hi=1.0) -> np.ndarray:
    """All n³ node inputs as an (n³, 3) array in red-fastest (.cube) order."""
    lo = np.broadcast_to(np.asarray(lo, np.float64), 3)
    hi = np.broadcast_to(np.asarray(hi, np.float64), 3)
    axes = [lattice_axis(n, lo[c], hi[c]) for c in range(3)]
    b, g, r = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")
    return np.stack([r.ravel(), g.ravel(), b.ravel()], axis=-1)


def read_cube_table(path: Path):
    """Parses an Iridas/Resolve .cube: returns (size, domain_min, domain_max, shaper or None,
    table as (n, n, n, 3) indexed [r, g, b]) with float64 values exactly as written."""
    size = None
    dmin, dmax = np.zeros(3), np.ones(3)
    size1d = 0
    rng1d = (0.0, 1.0)
    rows: list[list[float]] = []
    for line in Path(path).read_text().splitlines():
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        key, *rest = s.split()
        k = key.upper()
        if k == "TITLE":
            continue
        if k == "LUT_3D_SIZE":
            size = int(rest[0])
        elif k == "LUT_1D_SIZE":
            size1d = int(rest[0])
        elif k == "DOMAIN_MIN":
            dmin = np.array(list(map(float, rest)))
        elif k == "DOMAIN_MAX":
            dmax = np.array(list(map(float, rest)))
        elif k == "LUT_3D_INPUT_RANGE":
            dmin, dmax = np.full(3, float(rest[0])), np.full(3, float(rest[1]))
        elif k == "LUT_1D_INPUT_RANGE":
            rng1d = (float(rest[0]), float(rest[1]))
        else:
            rows.append([float(v) for v in s.split()])
    data = np.array(rows, dtype=np.float64)
    shaper = None
    if size1d:
        shaper = (rng1d, data[:size1d])
        data = data[size1d:]
    if size is None or data.shape != (size ** 3, 3):
        raise AssertionError(f"{path}: cannot parse a {size}³ table from {data.shape} rows")
    table = data.reshape(size, size, size, 3).transpose(2, 1, 0, 3)  # [b,g,r] -> [r,g,b]
    return size, dmin, dmax, shaper, table


# --------------------------------------------------------------------------------------------
# Test images


SPECIAL_VALUES = np.array(
    [0.0, -0.0, -1e-8, -0.25, -1.0, -1e30, 1.0, 2.0, 2.0000002, 2.5, 3.0, 1e30,
     np.inf, -np.inf, np.nan, 1e-38, 0.5, 1.9999999],
    dtype=np.float32,
)


def make_image(seed: int, width: int, height: int, lo: float, hi: float, n_special: int = 0,
               lattice: tuple[int, float, float] | None = None) -> np.ndarray:
    """A float32 H×W×3 image of uniform random values in [lo, hi]; the first pixels are the given
    lattice's nodes and their cell midpoints, then every pair/triple mix of SPECIAL_VALUES
    (out-of-domain, ±Inf, NaN) when n_special > 0."""
    rng = np.random.default_rng(seed)
    img = rng.uniform(lo, hi, size=(height * width, 3)).astype(np.float32)
    fill: list[np.ndarray] = []
    if lattice is not None:
        n, a, b = lattice
        fill.append(lattice_points(n, a, b).astype(np.float32))
        step = (b - a) / (n - 1)
        fill.append(lattice_points(n - 1, a + step / 2, b - step / 2).astype(np.float32))
    if n_special:
        sv = SPECIAL_VALUES
        base = rng.uniform(lo, hi, size=(len(sv) * 3, 3)).astype(np.float32)
        for i, v in enumerate(sv):  # one special value in each channel position
            for c in range(3):
                base[3 * i + c, c] = v
        fill.append(base)
        grid = np.stack(np.meshgrid(sv, sv, sv, indexing="ij"), -1).reshape(-1, 3)
        fill.append(grid[rng.permutation(len(grid))[:n_special]])
    if fill:
        f = np.concatenate(fill)[: len(img)]
        img[: len(f)] = f
    return img.reshape(height, width, 3)


# --------------------------------------------------------------------------------------------
# Assertions


def compare(got: np.ndarray, want: np.ndarray, atol: float, rtol: float = 0.0,
            inputs: np.ndarray | None = None, what: str = "") -> str | None:
    """None when |got - want| <= atol + rtol*|want| everywhere (NaN must match NaN); otherwise a
    report of how many values differ and the worst few, with the inputs that produced them."""
    got = np.asarray(got, np.float64).reshape(-1, np.shape(got)[-1])
    want = np.asarray(want, np.float64).reshape(-1, np.shape(want)[-1])
    if got.shape != want.shape:
        return f"{what}: shape {got.shape} != expected {want.shape}"
    nan_mismatch = np.isnan(got) != np.isnan(want)
    with np.errstate(invalid="ignore"):
        err = np.where(np.isnan(got) & np.isnan(want), 0.0, np.abs(got - want))
        inf_same = np.isinf(got) & np.isinf(want) & (np.sign(got) == np.sign(want))
        err = np.where(inf_same, 0.0, err)
        tol = atol + rtol * np.abs(np.where(np.isfinite(want), want, 0.0))
        bad = nan_mismatch | ~(err <= tol)
    if not bad.any():
        return None
    rows = np.nonzero(bad.any(axis=1))[0]
    worst = rows[np.argsort(-np.nan_to_num(err[rows].max(axis=1), nan=np.inf))][:6]
    lines = [f"{what}: {len(rows)} of {len(got)} pixels differ beyond atol={atol:g} rtol={rtol:g}; "
             f"max |err| {np.nanmax(np.where(bad, err, 0)):.3g}"]
    inp = None if inputs is None else np.asarray(inputs, np.float64).reshape(-1, 3)
    for i in worst:
        src = "" if inp is None else f"in={inp[i].tolist()} "
        lines.append(f"  #{i}: {src}ours={got[i].tolist()} reference={want[i].tolist()}")
    return "\n".join(lines)


class RefCase(unittest.TestCase):
    """A test case with a fresh temporary directory per test (self.tmp)."""

    maxDiff = None

    def setUp(self):
        self._tmp = tempfile.TemporaryDirectory(prefix="kiln-ref-")
        self.tmp = Path(self._tmp.name)
        self.addCleanup(self._tmp.cleanup)

    def assertClose(self, got, want, atol, rtol=0.0, inputs=None, what=""):
        msg = compare(got, want, atol, rtol, inputs, what)
        if msg:
            self.fail(msg)


def require_binary():
    """Called by each test module's setUpModule: a missing binary is an error, never a skip."""
    if not (os.path.isfile(LUT_BIN) and os.access(LUT_BIN, os.X_OK)):
        raise RuntimeError(f"LUT_BIN={LUT_BIN} is not an executable; build it and use tests/reference/run.sh")
