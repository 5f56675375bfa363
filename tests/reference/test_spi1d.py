"""Check: `.spi1d` 1D LUTs (the curves of OpenColorIO configs), against OpenColorIO and
colour-science, within 1e-6:

- files written by colour-science (one curve, and a curve per channel, over -0.125..1.125) and by
  OCIO's Baker (`spi1d`) apply with `lut apply` as OCIO's processor applies them, out-of-range,
  ±Inf and NaN pixels included;
- the `.spi1d` and the 1D-only `.cube` that Kiln writes from them apply in OCIO as the originals
  do, and colour-science reads Kiln's `.spi1d` to the same domain and table;
- Houdini 1D LUTs: OCIO's Baker `Type RGB` file at its nodes, and the `Type C` / `Type RGB` files
  Kiln writes from one- and three-curve `.spi1d` files.
"""

import unittest
import warnings

import numpy as np

import common
from common import RefCase, lut_apply, make_image, ocio_apply_file, run_lut

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    import colour

import PyOpenColorIO as ocio

TOL = 1e-6


def setUpModule():
    common.require_binary()


def curves(n: int) -> np.ndarray:
    """Three smooth, different, partly non-monotonic curves over n nodes, (n, 3)."""
    t = np.linspace(-0.125, 1.125, n)
    return np.stack([np.clip(t, 0, None) ** (1 / 2.2), 0.8 * t + 0.05 * np.sin(9 * t),
                     t * t - 0.1], axis=-1)


def curve_config() -> ocio.Config:
    """An OCIO config with 'ref' and 'curve' = a power per channel (no crosstalk: a 1D LUT)."""
    cfg = ocio.Config()
    cfg.setProcessorCacheFlags(ocio.PROCESSOR_CACHE_OFF)
    cfg.addColorSpace(ocio.ColorSpace(name="ref"))
    cfg.setRole("scene_linear", "ref")
    curve = ocio.ColorSpace(name="curve")
    curve.setTransform(ocio.ExponentTransform([2.2, 1.8, 1.2, 1.0], direction=ocio.TRANSFORM_DIR_INVERSE),
                       ocio.COLORSPACE_DIR_FROM_REFERENCE)
    cfg.addColorSpace(curve)
    return cfg


class Spi1dAgainstReferences(RefCase):
    def image(self):
        return make_image(4, 96, 64, -0.5, 1.5, n_special=64)

    def assert_applies_like_ocio(self, path, image, what):
        want = ocio_apply_file(path, image, "trilinear")
        for interp in ("tetrahedral", "trilinear"):
            got = lut_apply(path, image, self.tmp, interp, name=f"{path.stem}-{interp}")
            self.assertClose(got, want, TOL, inputs=image, what=f"{what} ({interp})")

    def colour_files(self):
        domain = np.array([-0.125, 1.125])
        one = colour.LUT1D(curves(1024)[:, 0], domain=domain)
        three = colour.LUT3x1D(curves(257), domain=np.tile(domain[:, None], (1, 3)))
        paths = []
        for name, lut in (("one", one), ("three", three)):
            path = self.tmp / f"colour-{name}.spi1d"
            colour.io.write_LUT(lut, str(path))
            paths.append(path)
        return paths

    def test_colour_science_files_apply_as_in_ocio(self):
        image = self.image()
        for path in self.colour_files():
            self.assert_applies_like_ocio(path, image, path.name)

    def test_ocio_baker_spi1d_applies_as_in_ocio(self):
        cfg = curve_config()
        path = self.tmp / "baker.spi1d"
        path.write_text(ocio.Baker(cfg, "spi1d", "ref", "curve", shaperSize=4096).bake())
        self.assert_applies_like_ocio(path, self.image(), "Baker spi1d")

    def test_what_kiln_writes_applies_as_the_original(self):
        image = self.image()
        for src in self.colour_files():
            want = ocio_apply_file(src, image, "trilinear")
            for ext in ("spi1d", "cube"):
                out = self.tmp / f"{src.stem}-kiln.{ext}"
                run_lut("convert", src, out)
                self.assertClose(ocio_apply_file(out, image, "trilinear"), want, TOL, inputs=image,
                                 what=f"{out.name} in OCIO")
            theirs = colour.io.read_LUT(str(src))
            ours = colour.io.read_LUT(str(self.tmp / f"{src.stem}-kiln.spi1d"))
            self.assertClose(np.asarray(ours.table).reshape(len(ours.table), -1),
                             np.asarray(theirs.table).reshape(len(theirs.table), -1), TOL,
                             what=f"{src.name}: colour-science's table of Kiln's file")
            np.testing.assert_allclose(np.asarray(ours.domain).ravel()[[0, -1]],
                                       np.asarray(theirs.domain).ravel()[[0, -1]], atol=TOL)

    def test_houdini_1d_luts(self):
        """Houdini 1D LUTs: OCIO's Baker writes a curve without crosstalk as `Type RGB` (a curve
        per channel), which OCIO 2.6 does not read back, so `lut apply` on it is checked against
        the file's own curves (parsed here) at every node and between nodes. The `Type C` file
        Kiln writes from a one-curve .spi1d applies in OCIO as the .spi1d does; the `Type RGB`
        one from a three-curve .spi1d applies in Kiln as OCIO applies the .spi1d."""
        cfg = curve_config()
        n = 1024
        baked = self.tmp / "baker-1d.lut"
        text = ocio.Baker(cfg, "houdini", "ref", "curve", cubeSize=n).bake()
        baked.write_text(text)
        self.assertIn("Type\t\tRGB", text)
        sections = {}
        for name in ("R", "G", "B"):
            body = text.split(f"{name} {{", 1)[1].split("}", 1)[0]
            sections[name] = np.array(body.split(), np.float64)
        self.assertEqual([len(v) for v in sections.values()], [n] * 3)
        x = np.concatenate([np.linspace(0.0, 1.0, n), (np.arange(n - 1) + 0.37) / (n - 1), [-0.5, 1.5]])
        img = np.repeat(x.astype(np.float32)[None, :, None], 3, axis=2)
        grid = np.linspace(0.0, 1.0, n)
        want = np.stack([np.interp(np.clip(x, 0, 1), grid, sections[c]) for c in "RGB"], axis=-1)[None]
        self.assertClose(lut_apply(baked, img, self.tmp, "trilinear", name="baker-1d"), want, TOL,
                         inputs=img, what="lut apply on OCIO's Baker Houdini Type RGB vs its curves")
        image = self.image()
        one, three = self.colour_files()
        out = self.tmp / "kiln-one.lut"
        run_lut("convert", one, out)
        self.assertIn("Type\t\tC", out.read_text())
        self.assertClose(ocio_apply_file(out, image, "trilinear"), ocio_apply_file(one, image, "trilinear"),
                         TOL, inputs=image, what=f"{out.name} (Type C) in OCIO vs {one.name}")
        out = self.tmp / "kiln-three.lut"
        run_lut("convert", three, out)
        self.assertIn("Type\t\tRGB", out.read_text())
        self.assertClose(lut_apply(out, image, self.tmp, "trilinear", name="kiln-three"),
                         ocio_apply_file(three, image, "trilinear"), TOL, inputs=image,
                         what=f"lut apply on {out.name} (Type RGB) vs OCIO on {three.name}")


if __name__ == "__main__":
    unittest.main()
