"""Check: Hald CLUTs, against ImageMagick 6 (Debian's `imagemagick`, installed by `make test`), the
tool that defines the `hald:` identity image and applies Hald CLUTs with `-hald-clut` (trilinear).

- `lut identity --input-max 1 -o X.hald.png` equals ImageMagick's `hald:L` identity code for code;
- `lut` reads ImageMagick's 8- and 16-bit identities to the codes ImageMagick decodes from them;
- ImageMagick's `-hald-clut` with a LUT that Kiln baked equals `lut apply --interp trilinear` of
  the same 16-bit PNG within one 16-bit code (ImageMagick rounds in its own quantum arithmetic).
"""

import os
import subprocess
import unittest
from pathlib import Path

import numpy as np

import common
from common import RefCase, lattice_points, lut_bake, read_cube_table, run_lut

# The real ImageMagick binary, by its Debian name: a `convert` earlier on PATH may be another tool.
MAGICK = os.environ.get("KILN_IMAGEMAGICK", "/usr/bin/convert-im6.q16")

GRADE = {
    "domain": {"shaper": "srgb", "max": 1.0},
    "ops": [
        {"op": "exposure", "stops": 0.5},
        {"op": "saturation", "amount": 1.3},
        {"op": "multiply", "rgb": [0.8, 1.0, 1.1]},
        {"op": "tonemap", "preset": "uncharted2-blog"},
    ],
    "output": "srgb",
}


def setUpModule():
    common.require_binary()
    if not os.access(MAGICK, os.X_OK):
        raise RuntimeError(f"{MAGICK} is missing: `make test` installs Debian's imagemagick")


def magick(*args):
    subprocess.run([MAGICK, *map(str, args)], check=True, capture_output=True, timeout=120)


def codes(png: Path, tmp: Path) -> np.ndarray:
    """The image's 16-bit RGB codes as ImageMagick decodes them, H·W×3."""
    raw = tmp / (png.name + ".raw")
    magick(png, "-depth", "16", "-endian", "MSB", f"rgb:{raw}")
    return np.fromfile(raw, ">u2").astype(np.int64).reshape(-1, 3)


class HaldAgainstImageMagick(RefCase):
    def test_identity_equals_imagemagicks_hald_identity(self):
        for level in (2, 4, 8):
            theirs = self.tmp / f"im{level}.png"
            ours = self.tmp / f"kiln{level}.hald.png"
            magick(f"hald:{level}", "-depth", "16", f"PNG48:{theirs}")
            run_lut("identity", "--size", level * level, "--input-max", 1, "-o", ours)
            a, b = codes(ours, self.tmp), codes(theirs, self.tmp)
            self.assertEqual(a.shape, (level**6, 3))
            self.assertEqual(int(np.abs(a - b).max()), 0, f"level {level}")

    def test_imagemagicks_identities_read_to_the_codes_it_wrote(self):
        for depth, png in ((8, "PNG24"), (16, "PNG48")):
            src = self.tmp / f"im{depth}.png"
            cube = self.tmp / f"im{depth}.cube"
            magick("hald:8", "-depth", depth, f"{png}:{src}")
            run_lut("convert", src, cube)
            size, _, _, _, table = read_cube_table(cube)
            self.assertEqual(size, 64)
            table = table.transpose(2, 1, 0, 3).reshape(-1, 3)  # [r, g, b] to red fastest
            self.assertClose(table, codes(src, self.tmp) / 65535.0, 1e-7, what=f"{depth}-bit hald:8")
            # ImageMagick's 8-bit identity truncates (62/63 is written as 250, not 251).
            code = 1.0 / (2**depth - 1)
            self.assertClose(table, lattice_points(64), code + 1e-7, what=f"{depth}-bit lattice")

    def test_hald_clut_apply_equals_kilns_trilinear(self):
        rng = np.random.default_rng(5)
        pixels = rng.integers(0, 65536, size=(96 * 64, 3), dtype=np.uint16)
        pixels[:8] = [[0, 0, 0], [65535, 65535, 65535], [65535, 0, 0], [0, 65535, 0],
                      [0, 0, 65535], [32768, 32768, 32768], [1, 65534, 2], [65535, 1, 40000]]
        raw = self.tmp / "in.raw"
        pixels.astype(">u2").tofile(raw)
        image = self.tmp / "in.png"
        magick("-size", "96x64", "-depth", "16", "-endian", "MSB", f"rgb:{raw}", f"PNG48:{image}")
        for size in (16, 64):
            hald = lut_bake(self.tmp / f"grade{size}.hald.png", recipe=GRADE, size=size, tmp=self.tmp)
            theirs = self.tmp / f"im{size}.png"
            ours = self.tmp / f"kiln{size}.png"
            magick(image, hald, "-hald-clut", "-depth", "16", f"PNG48:{theirs}")
            run_lut("apply", hald, image, ours, "--interp", "trilinear")
            a, b = codes(ours, self.tmp), codes(theirs, self.tmp)
            self.assertGreater(np.abs(a - pixels).mean(), 1000, "the grade changes the image")
            worst = int(np.abs(a - b).max())
            self.assertLessEqual(worst, 1, f"{size}³: up to {worst} codes from ImageMagick")


if __name__ == "__main__":
    unittest.main()
