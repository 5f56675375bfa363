"""Check 2: `lut apply` equals OpenColorIO's CPU processor (getDefaultCPUProcessor, float32
PackedImageDesc) on the same LUT file and EXR image, within 1e-6, including out-of-domain values
(negative, > domain max, ±1e30), ±Inf and NaN in every channel position and every combination,
for tetrahedral and trilinear (OCIO INTERP_LINEAR) interpolation; and on 16-bit and float
TIFF stills written by another library.

OCIO's semantics (checked on 2.6.0): the input is clamped to the LUT's domain per channel; NaN
maps to the domain minimum (as -Inf does), +Inf to the maximum; a 1D shaper (Resolve .cube
LUT_1D, CLF LUT1D) does the same before the 3D lookup.
"""

import unittest

import numpy as np

import common
from common import EXAMPLE_RECIPE, RefCase, compare, lut_apply, lut_bake, make_image

TOL = 1e-6

LOG2_RECIPE = {**EXAMPLE_RECIPE, "domain": {"shaper": "log2", "max": 2.0}}

# name -> (bake kwargs, size, extension)
LUTS = {
    "recipe_cube33": (dict(recipe=EXAMPLE_RECIPE), 33, "cube"),
    "preset_cube17": (dict(preset="uncharted4-talk"), 17, "cube"),
    "piecewise_clf33": (dict(preset="piecewise-punchy"), 33, "clf"),
    "log2_shaper_cube33": (dict(recipe=LOG2_RECIPE), 33, "cube"),
}


def setUpModule():
    common.require_binary()


def special_image(seed=7):
    """Every triple of special values (18³ = 5832 pixels) plus random pixels in [-0.5, 2.5]."""
    return make_image(seed=seed, width=128, height=64, lo=-0.5, hi=2.5, n_special=18 ** 3,
                      lattice=None)


class ApplyVsOcio(RefCase):
    def bake(self, name):
        kwargs, size, ext = LUTS[name]
        return lut_bake(self.tmp / f"{name}.{ext}", size=size, tmp=self.tmp, **kwargs)

    def compare_file(self, name):
        path = self.bake(name)
        img = special_image()
        for interp in ("tetrahedral", "trilinear"):
            with self.subTest(interp=interp):
                want = common.ocio_apply_file(path, img, interp)
                got = lut_apply(path, img, self.tmp, interp)
                self.assertFalse(np.isnan(got).any() and not np.isnan(want).any(),
                                 "lut apply produced NaN where OCIO did not")
                self.assertClose(got, want, TOL, inputs=img,
                                 what=f"{name}: lut apply --interp {interp} vs OCIO "
                                      f"{common.INTERPS[interp].name}")

    def test_recipe_cube33(self):
        self.compare_file("recipe_cube33")

    def test_preset_cube17(self):
        self.compare_file("preset_cube17")

    def test_piecewise_clf33(self):
        self.compare_file("piecewise_clf33")

    def test_log2_shaper_cube33(self):
        self.compare_file("log2_shaper_cube33")

    def test_rgba_alpha_is_carried(self):
        """An RGBA EXR keeps its alpha (NaN and out-of-range alpha included); RGB as OCIO."""
        path = self.bake("recipe_cube33")
        rgb = special_image(seed=11)
        alpha = np.random.default_rng(3).uniform(-1, 2, rgb.shape[:2]).astype(np.float32)
        alpha.flat[:4] = [np.nan, np.inf, -0.0, 0.5]
        img = np.concatenate([rgb, alpha[..., None]], axis=-1)
        want = common.ocio_apply(common.ocio_file_cpu(path), img)
        got = lut_apply(path, img, self.tmp, "tetrahedral")
        self.assertEqual(got.shape, img.shape, "lut apply dropped the alpha channel")
        self.assertClose(got[..., :3], want[..., :3], TOL, inputs=rgb, what="RGBA: RGB")
        self.assertClose(got[..., 3:], img[..., 3:], 0.0, what="RGBA: alpha")

    def test_threads_do_not_change_results(self):
        path = self.bake("recipe_cube33")
        img = special_image(seed=5)
        one = lut_apply(path, img, self.tmp, "tetrahedral", extra=("--threads", "1"), name="t1")
        two = lut_apply(path, img, self.tmp, "tetrahedral", extra=("--threads", "2"), name="t2")
        every = lut_apply(path, img, self.tmp, "tetrahedral", extra=("--threads", "0"), name="t0")
        self.assertTrue(np.array_equal(one, two, equal_nan=True), "--threads 1 and 2 differ")
        self.assertTrue(np.array_equal(one, every, equal_nan=True), "--threads 1 and 0 differ")
        self.assertClose(one, common.ocio_apply_file(path, img), TOL, inputs=img,
                         what="--threads 1 vs OCIO")

    def test_encode_input_srgb(self):
        """--encode-input srgb equals OCIO's FileTransform applied to the IEC 61966-2-1 encode of
        the image (computed here in float64, rounded to float32; negatives on the linear
        segment). OCIO's own ExponentWithLinearTransform(2.4, 0.055) is not the IEC curve: it
        moves the break to keep the slope continuous (toe slope 12.9232 instead of 12.92, a
        2.5e-4 relative difference below 0.0031308), so it is not used as the reference."""
        path = self.bake("recipe_cube33")
        img = make_image(seed=9, width=128, height=64, lo=-0.2, hi=5.0, n_special=2000)
        with np.errstate(invalid="ignore", over="ignore"):
            encoded = common.srgb_encode(img).astype(np.float32)
        for interp in ("tetrahedral", "trilinear"):
            with self.subTest(interp=interp):
                want = common.ocio_apply_file(path, encoded, interp)
                got = lut_apply(path, img, self.tmp, interp, extra=("--encode-input", "srgb"))
                self.assertClose(got, want, TOL, inputs=img,
                                 what=f"--encode-input srgb --interp {interp} vs OCIO(IEC encode)")

    def test_tiff_stills(self):
        """TIFFs written by another library (imageio's tifffile): a 16-bit RGB still graded to a
        16-bit TIFF, which equals OCIO on the decoded codes to the code (one code of slack where
        the two differ by 1e-7 across a rounding midpoint), and a 32-bit float RGB TIFF graded
        to EXR, which equals OCIO within 1e-6."""
        import imageio.v2 as iio

        path = self.bake("recipe_cube33")
        rng = np.random.default_rng(21)
        codes = rng.integers(0, 65536, (48, 64, 3), dtype=np.uint16)
        codes.flat[:6] = [0, 65535, 0, 65535, 32768, 1]
        src, dst = self.tmp / "still16.tif", self.tmp / "graded16.tif"
        iio.imwrite(src, codes, format="TIFF")
        common.run_lut("apply", path, src, dst)
        got = iio.imread(dst, format="TIFF")
        self.assertEqual((got.dtype, got.shape), (np.dtype(np.uint16), codes.shape))
        want = common.ocio_apply_file(path, (codes / 65535.0).astype(np.float32))
        want_codes = np.round(np.clip(want, 0.0, 1.0) * 65535.0)
        worst = np.abs(got.astype(np.float64) - want_codes).max()
        self.assertLessEqual(worst, 1.0, f"16-bit TIFF off OCIO by {worst} codes")

        floats = special_image(seed=23)
        finite = np.where(np.isfinite(floats), floats, 0.5).astype(np.float32)
        src, dst = self.tmp / "still32.tif", self.tmp / "graded32.exr"
        iio.imwrite(src, finite, format="TIFF")
        common.run_lut("apply", path, src, dst)
        self.assertClose(common.read_exr(dst), common.ocio_apply_file(path, finite), TOL,
                         inputs=finite, what="float TIFF in, EXR out vs OCIO")


if __name__ == "__main__":
    unittest.main()
