"""Check 1: every LUT `lut bake` writes, in every format OpenColorIO reads, is read by OCIO
(FileTransform, INTERP_TETRAHEDRAL and INTERP_LINEAR) to the same values `lut apply` gives on the
same EXR image, within 1e-6; where colour-science reads the format too, colour's reading of our
file (LUT3D.apply, trilinear) equals our trilinear apply within 1e-6 on in-domain pixels.

One test method per (source, size, format): e.g. test_recipe_33_cube. Integer .3dl has its own
checks: 12/16-bit round trips within half a code (ours and OCIO's reading), the refusal of a LUT
too dark for its depth to be inferred, and the float .3dl (--3dl-bits 32, which OCIO cannot read)
read back bit for bit by our reader.
"""

import copy
import json
import re
import unittest

import numpy as np

import common
from common import EXAMPLE_RECIPE, RefCase, compare, lut_apply, lut_bake, make_image

TOL = 1e-6

LOG2_RECIPE = copy.deepcopy(EXAMPLE_RECIPE)
LOG2_RECIPE["domain"]["shaper"] = "log2"

SOURCES = {
    "preset": dict(preset="uncharted2-gdc"),
    "recipe": dict(recipe=EXAMPLE_RECIPE),
}
# format -> (file extension, --input-max, extra bake args); spi3d, itx, cub, 3dl, Pandora's
# .mga/.m3d and .look hold a 0..1 domain only.
FORMATS = {
    "cube": ("cube", None, ()),
    "spi3d": ("spi3d", 1.0, ()),
    "itx": ("itx", 1.0, ()),
    "3dl": ("3dl", 1.0, ()),           # the CLI's default .3dl encoding (16-bit integers)
    "3dl12": ("3dl", 1.0, ("--3dl-bits", "12")),
    "3dl16": ("3dl", 1.0, ("--3dl-bits", "16")),
    "csp": ("csp", None, ()),
    "clf": ("clf", None, ()),
    "ctf": ("ctf", None, ()),           # the CLF writer under Autodesk's extension
    "houdini": ("lut", None, ()),
    "truelight": ("cub", 1.0, ()),
    "vf": ("vf", None, ()),             # Nuke: the 0–2 domain through global_transform
    "mga": ("mga", 1.0, ()),            # Pandora: 16-bit integer codes
    "m3d": ("m3d", 1.0, ()),
    "look": ("look", 1.0, ()),          # Iridas: hex floats
}
COLOUR_READS = {"cube", "spi3d", "csp"}  # formats colour.read_LUT understands


def setUpModule():
    common.require_binary()


def colour_apply_trilinear(path, rgb):
    """colour-science's reading of a LUT file applied with its trilinear 3D interpolator (1D
    parts of a LUTSequence with their default linear interpolator)."""
    import colour
    from colour.algebra import table_interpolation_trilinear

    lut = colour.read_LUT(str(path))
    nodes = list(lut) if isinstance(lut, colour.LUTSequence) else [lut]
    x = np.asarray(rgb, np.float64)
    for node in nodes:
        if isinstance(node, colour.LUT3D):
            x = node.apply(x, interpolator=table_interpolation_trilinear)
        else:
            x = node.apply(x)
    return x, nodes


class OurLutsInOcio(RefCase):
    def check_file(self, path, lo, hi, has_shaper=False, size=33):
        """The core comparison for one of our LUT files whose input domain is [lo, hi]."""
        img = make_image(seed=size, width=256, height=300, lo=lo - 0.1 * (hi - lo),
                         hi=hi + 0.1 * (hi - lo), n_special=400, lattice=(size, lo, hi))
        pixels = img.reshape(-1, 3)
        file_pins_interp = None
        if path.suffix == ".clf":
            m = re.search(r'<LUT3D[^>]*\binterpolation="([a-z]+)"', path.read_text())
            file_pins_interp = m.group(1) if m else None
        for interp in ("tetrahedral", "trilinear"):
            with self.subTest(interp=interp, reader="OCIO"):
                try:
                    want = common.ocio_apply_file(path, img, interp)
                except Exception as e:  # noqa: BLE001 - the OCIO error is the finding
                    self.fail(f"OCIO cannot read our {path.name}: {e}\nfirst lines:\n"
                              + "".join(path.read_text().splitlines(True)[:6]))
                got = lut_apply(path, img, self.tmp, interp)
                msg = compare(got, want, TOL, inputs=pixels,
                              what=f"lut apply --interp {interp} vs OCIO FileTransform "
                                   f"{common.INTERPS[interp].name} on {path.name} "
                                   f"(OCIO ops {common.ocio_group_ops(path)})")
                if msg and file_pins_interp and file_pins_interp != interp:
                    msg += (f"\n  note: the file's <LUT3D interpolation=\"{file_pins_interp}\"> "
                            f"overrides OCIO's FileTransform interpolation, so OCIO applied "
                            f"{file_pins_interp} while `lut apply` was asked for {interp}")
                if msg:
                    self.fail(msg)
        ext = path.suffix[1:]
        if ext in COLOUR_READS:
            with self.subTest(reader="colour-science"):
                inside = np.all((pixels >= lo) & (pixels <= hi), axis=1)
                pts = pixels[inside]
                if ext == "csp" and has_shaper:
                    self.skipTest("colour-science interpolates .csp pre-LUTs linearly, OCIO (and "
                                  "Cinespace) with a cubic spline: a shaper .csp has no single "
                                  "reference; the OCIO comparison above covers it")
                try:
                    want, nodes = colour_apply_trilinear(path, pts)
                except Exception as e:  # noqa: BLE001 - colour's refusal is the finding
                    cause = e.__cause__ or e
                    self.fail(f"colour.read_LUT cannot read our {path.name}: "
                              f"{type(cause).__name__}: {cause}\nfirst lines:\n"
                              + "".join(path.read_text().splitlines(True)[:8]))
                got = lut_apply(path, pts[None], self.tmp, "trilinear", name="colour")[0]
                self.assertClose(got, want, TOL, inputs=pts,
                                 what=f"lut apply --interp trilinear vs colour.read_LUT("
                                      f"{path.name}) -> {[type(n).__name__ for n in nodes]}")


def _make(source, size, fmt):
    ext, input_max, extra = FORMATS[fmt]

    def test(self):
        out = self.tmp / f"{source}_{size}.{ext}"
        kwargs = dict(SOURCES[source]) if source in SOURCES else dict(recipe=LOG2_RECIPE)
        lut_bake(out, size=size, input_max=input_max, tmp=self.tmp, extra=extra, **kwargs)
        hi = input_max if input_max is not None else 2.0
        self.check_file(out, 0.0, hi, has_shaper=(source == "log2"), size=size)

    test.__doc__ = f"{source} baked at {size}³ to .{ext} {' '.join(extra)}".strip()
    return test


for _source in ("preset", "recipe"):
    for _size in (17, 33):
        for _fmt in FORMATS:
            setattr(OurLutsInOcio, f"test_{_source}_{_size}_{_fmt}", _make(_source, _size, _fmt))
# The log2-shaper recipe: only formats that hold a 1D shaper (Resolve .cube, .csp, .clf, Houdini).
for _fmt in ("cube", "csp", "clf", "houdini", "truelight"):  # truelight: baked over 0..1
    setattr(OurLutsInOcio, f"test_log2_33_{_fmt}", _make("log2", 33, _fmt))



# Largest outputs: 1/16 (too dark for a 12- or 16-bit .3dl to be read back at its depth) and
# 2^-0.9 = 0.536 (just above half of full scale: unambiguous at 12 and 16 bits).
DARK_RECIPE = {"ops": [{"op": "exposure", "stops": -4}], "output": "linear"}
HALF_RECIPE = {"ops": [{"op": "exposure", "stops": -0.9}], "output": "linear"}


def _make_3dl_roundtrip(name, recipe, bits):
    def test(self):
        """An integer .3dl quantises to 1/(2^bits - 1): `lut apply` and OCIO on it must each stay
        within half a code of `lut apply` on the .cube of the same recipe, and agree with each
        other within 1e-6. The file has no bit-depth field: readers infer it from the largest
        value (OCIO: <= 511 8-bit, <= 2047 10-bit, <= 8191 12-bit, else 16-bit), so these
        recipes reach above half of full scale."""
        cube = lut_bake(self.tmp / f"{name}.cube", recipe=recipe, size=17, input_max=1.0,
                        tmp=self.tmp)
        tdl = lut_bake(self.tmp / f"{name}.3dl", recipe=recipe, size=17, input_max=1.0,
                       tmp=self.tmp, extra=("--3dl-bits", str(bits)))
        img = make_image(seed=3, width=64, height=64, lo=0.0, hi=1.0, lattice=(17, 0.0, 1.0))
        ref = lut_apply(cube, img, self.tmp, name="cube")
        got = lut_apply(tdl, img, self.tmp, name="3dl")
        theirs = common.ocio_apply_file(tdl, img)
        half_code = 0.5 / (2 ** bits - 1)
        with self.subTest(check="lut apply .3dl vs lut apply .cube"):
            self.assertClose(got, ref, half_code + 1e-6, inputs=img,
                             what=f"{name}: --3dl-bits {bits} read back by lut apply vs the .cube "
                                  f"(tolerance half a code)")
        with self.subTest(check="OCIO on the .3dl vs lut apply .cube"):
            self.assertClose(theirs, ref, half_code + 1e-6, inputs=img,
                             what=f"{name}: --3dl-bits {bits} read back by OCIO vs the .cube "
                                  f"(tolerance half a code)")
        with self.subTest(check="OCIO vs lut apply on the .3dl"):
            self.assertClose(got, theirs, TOL, inputs=img,
                             what=f"{name}: lut apply vs OCIO on the --3dl-bits {bits} file")

    return test


def _make_3dl_refusal(name, recipe, bits):
    def test(self):
        """A LUT whose largest output is below half of full scale cannot be written as an
        integer .3dl of this depth: readers would infer a lower one from the largest value.
        `lut bake` refuses (exit 2), says so, and leaves no file."""
        rpath = self.tmp / f"{name}.recipe.json"
        rpath.write_text(json.dumps(recipe))
        out = self.tmp / f"{name}.3dl"
        extra = () if bits is None else ("--3dl-bits", str(bits))
        proc = common.run_lut("bake", "--recipe", rpath, "--size", 17, "--input-max", 1.0,
                              *extra, "-o", out, check=False)
        what = f"`lut bake {' '.join(extra) or '(default .3dl)'}` of a LUT whose max output is 1/16"
        self.assertEqual(proc.returncode, 2,
                         f"{what}: exit {proc.returncode}, stderr: {proc.stderr.strip()[:500]}")
        self.assertIn("would be read back as", proc.stderr, f"{what}: stderr {proc.stderr!r}")
        self.assertFalse(out.exists(), f"{what}: refused but left {out}")

    return test


def _make_3dl_float_roundtrip(name, recipe):
    def test(self):
        """--3dl-bits 32 writes floats (OpenColorIO reads no float .3dl, so it is not asked):
        our reader gets the .cube's table back bit for bit, and `lut apply` gives identical
        pixels."""
        cube = lut_bake(self.tmp / f"{name}.cube", recipe=recipe, size=17, input_max=1.0,
                        tmp=self.tmp)
        tdl = lut_bake(self.tmp / f"{name}.3dl", recipe=recipe, size=17, input_max=1.0,
                       tmp=self.tmp, extra=("--3dl-bits", "32"))
        back = self.tmp / f"{name}.back.cube"
        common.run_lut("convert", tdl, back)
        common.expect_output(back, ["convert", tdl, back])
        n0, lo0, hi0, _, want = common.read_cube_table(cube)
        n1, lo1, hi1, _, table = common.read_cube_table(back)
        self.assertEqual((n1, lo1.tolist(), hi1.tolist()), (n0, lo0.tolist(), hi0.tolist()))
        self.assertClose(table.astype(np.float32), want.astype(np.float32), 0.0,
                         what=f"{name}: float .3dl converted back to .cube vs the .cube")
        img = make_image(seed=5, width=64, height=64, lo=-0.1, hi=1.1, n_special=200,
                         lattice=(17, 0.0, 1.0))
        self.assertClose(lut_apply(tdl, img, self.tmp, name="3dl"),
                         lut_apply(cube, img, self.tmp, name="cube"), 0.0, inputs=img,
                         what=f"{name}: lut apply on the float .3dl vs on the .cube")

    return test


for _bits in (12, 16):
    setattr(OurLutsInOcio, f"test_3dl{_bits}_roundtrip_recipe",
            _make_3dl_roundtrip("recipe", EXAMPLE_RECIPE, _bits))
    setattr(OurLutsInOcio, f"test_3dl{_bits}_roundtrip_half",
            _make_3dl_roundtrip("half", HALF_RECIPE, _bits))
    setattr(OurLutsInOcio, f"test_3dl{_bits}_dark_refused", _make_3dl_refusal("dark", DARK_RECIPE, _bits))
OurLutsInOcio.test_3dl_default_dark_refused = _make_3dl_refusal("dark", DARK_RECIPE, None)
OurLutsInOcio.test_3dl32_roundtrip_recipe = _make_3dl_float_roundtrip("recipe", EXAMPLE_RECIPE)
OurLutsInOcio.test_3dl32_roundtrip_dark = _make_3dl_float_roundtrip("dark", DARK_RECIPE)


def _colour_sources(tmp):
    """LUT files written by colour-science with a TITLE: an Iridas cube (0..2 domain) and a
    Resolve cube with a 1024-point sqrt shaper over 0..2."""
    import colour

    t = colour.LUT3D.linear_table(33)
    tbl = np.stack([0.9 * t[..., 0] ** 0.8 + 0.05 * t[..., 1] * t[..., 2],
                    0.85 * t[..., 1] ** 1.1 + 0.1 * t[..., 0],
                    0.95 * t[..., 2] ** 0.9], axis=-1)
    iridas = tmp / "titled_iridas.cube"
    colour.write_LUT(colour.LUT3D(tbl, name="titled", domain=np.array([[0.0] * 3, [2.0] * 3])),
                     str(iridas), method="Iridas Cube")
    x = colour.LUT3x1D.linear_table(1024)
    seq = colour.LUTSequence(
        colour.LUT3x1D(x ** 0.5, name="sqrt", domain=np.array([[0.0] * 3, [2.0] * 3])),
        colour.LUT3D(tbl, name="cube"))
    resolve = tmp / "titled_resolve_shaper.cube"
    colour.write_LUT(seq, str(resolve), method="Resolve Cube")
    return {"iridas": iridas, "resolve_shaper": resolve}


def _make_convert(source, ext):
    def test(self):
        src = _colour_sources(self.tmp)[source]
        out = self.tmp / f"converted_{source}.{ext}"
        args = ["convert", src, out]
        common.run_lut(*args)
        common.expect_output(out, args)
        self.check_file(out, 0.0, 2.0, has_shaper=(source == "resolve_shaper"), size=33)

    test.__doc__ = f"lut convert of a colour-written {source} .cube (with TITLE) to .{ext}"
    return test


for _ext in ("cube", "csp", "clf"):
    setattr(OurLutsInOcio, f"test_convert_titled_resolve_shaper_to_{_ext}",
            _make_convert("resolve_shaper", _ext))
setattr(OurLutsInOcio, "test_convert_titled_iridas_to_cube", _make_convert("iridas", "cube"))


if __name__ == "__main__":
    unittest.main()
