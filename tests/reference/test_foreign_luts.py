"""Check 3: LUTs written by other tools are read by `lut apply` to the values OpenColorIO applies
with the same file, within 1e-6, for tetrahedral and trilinear interpolation:

- OCIO's Baker (resolve_cube with and without a 1D shaper, iridas_cube, cinespace with and
  without a shaper, spi3d, iridas_itx, houdini with and without a shaper, truelight, flame and lustre .3dl, CLF, CTF), baking a CDL + exponent
  grade and the FileTransform of one of our own .cube files;
- OCIO's GroupTransform.write (CLF: Range + LUT1D + LUT3D);
- colour-science's write_LUT (Iridas .cube with DOMAIN, Resolve .cube with and without a 1D
  shaper, Cinespace .csp with and without a shaper, Sony .spi3d);
- hand-written .csp files whose pre-LUTs exercise Cinespace's spline (sparse, non-uniform,
  overshooting, falling, identity and two-point pre-LUTs);
- hand-written Nuke .vf (with and without a scale global_transform), 12-bit Pandora .mga,
  Iridas .look and Discreet 1D .lut files, formats OCIO reads but no tool here writes;
- an identity TIFF strip graded and saved by another tool (numpy through imageio), which OCIO
  cannot read: converted to .cube, it is what OCIO applies at the lattice nodes.

Tolerance: 1e-6 for every format, integer .3dl included. Both readers start from the same
integers: OCIO infers the code range from the largest value in the file (12-bit codes for the
Baker's output, scale 1/4095) and ignores a shaper line within 2 codes of identity, so a reader
that decodes the same way gets the same float32 table and differs only by interpolation rounding.
"""

import unittest

import numpy as np
import PyOpenColorIO as ocio

import common
from common import EXAMPLE_RECIPE, RefCase, compare, lut_apply, lut_bake, make_image

TOL = 1e-6


def setUpModule():
    common.require_binary()


def grade_config(extra_target=None):
    """An OCIO config: 'ref' (identity), 'grade' = CDL (no clamp, crosstalk through saturation)
    then exponent 1/2.2, 'shaper' = sqrt(x/2) (maps 0..2 onto 0..1 non-linearly), and optionally
    'target' = a given transform."""
    cfg = ocio.Config()
    cfg.setProcessorCacheFlags(ocio.PROCESSOR_CACHE_OFF)
    cfg.addColorSpace(ocio.ColorSpace(name="ref"))
    cfg.setRole("scene_linear", "ref")
    cfg.setRole("default", "ref")
    cdl = ocio.CDLTransform(slope=[1.2, 0.95, 0.85], offset=[0.02, -0.01, 0.03],
                            power=[0.9, 1.1, 1.05], sat=0.8)
    cdl.setStyle(ocio.CDL_NO_CLAMP)
    grade = ocio.ColorSpace(name="grade")
    grade.setTransform(ocio.GroupTransform([cdl, ocio.ExponentTransform([1 / 2.2] * 3 + [1.0])]),
                       ocio.COLORSPACE_DIR_FROM_REFERENCE)
    cfg.addColorSpace(grade)
    shaper = ocio.ColorSpace(name="shaper")
    shaper.setTransform(ocio.GroupTransform([
        ocio.MatrixTransform.Scale([0.5, 0.5, 0.5, 1.0]),
        ocio.ExponentTransform([2.0] * 3 + [1.0], direction=ocio.TRANSFORM_DIR_INVERSE),
    ]), ocio.COLORSPACE_DIR_FROM_REFERENCE)
    cfg.addColorSpace(shaper)
    if extra_target is not None:
        tgt = ocio.ColorSpace(name="target")
        tgt.setTransform(extra_target, ocio.COLORSPACE_DIR_FROM_REFERENCE)
        cfg.addColorSpace(tgt)
    return cfg


def ocio_bake(path, fmt, size, target="grade", shaper=None, shaper_size=-1, cfg=None):
    cfg = cfg or grade_config()
    baker = ocio.Baker(cfg, fmt, "ref", target, cubeSize=size,
                       shaperSpace=shaper or "", shaperSize=shaper_size)
    path.write_text(baker.bake())
    return path


def smooth_table(n):
    """A smooth crosstalking table (n, n, n, 3) indexed [r, g, b], for colour-written LUTs."""
    import colour

    t = colour.LUT3D.linear_table(n)  # [r, g, b] -> (r, g, b) in 0..1
    r, g, b = t[..., 0], t[..., 1], t[..., 2]
    return np.stack([0.9 * r ** 0.8 + 0.05 * g * b + 0.01,
                     0.85 * g ** 1.1 + 0.1 * r * (1 - b),
                     0.95 * b ** 0.9 + 0.04 * np.sin(3 * r)], axis=-1)


class ForeignLuts(RefCase):
    def compare(self, path, lo=-0.2, hi=1.2, ocio_path=None, note=""):
        """`lut apply` on path vs OCIO on ocio_path (default: the same file)."""
        ocio_path = ocio_path or path
        img = make_image(seed=len(path.name), width=128, height=128, lo=lo, hi=hi, n_special=300)
        for interp in ("tetrahedral", "trilinear"):
            with self.subTest(file=path.name, interp=interp):
                want = common.ocio_apply_file(ocio_path, img, interp)
                got = lut_apply(path, img, self.tmp, interp)
                msg = compare(got, want, TOL, inputs=img,
                              what=f"lut apply --interp {interp} {path.name} vs OCIO "
                                   f"{common.INTERPS[interp].name} (OCIO ops "
                                   f"{common.ocio_group_ops(ocio_path)}){note}")
                if msg:
                    self.fail(msg + "\n  file head:\n    " + "\n    ".join(
                        path.read_text().splitlines()[:6]))

    # --- OCIO Baker -------------------------------------------------------------------------

    def test_ocio_resolve_cube(self):
        self.compare(ocio_bake(self.tmp / "o_resolve.cube", "resolve_cube", 33))

    def test_ocio_resolve_cube_with_shaper(self):
        path = ocio_bake(self.tmp / "o_resolve_shaper.cube", "resolve_cube", 33,
                         shaper="shaper", shaper_size=1024)
        self.assertIn("LUT_1D_INPUT_RANGE", path.read_text())
        self.compare(path, lo=-0.2, hi=2.2)

    def test_ocio_iridas_cube(self):
        self.compare(ocio_bake(self.tmp / "o_iridas.cube", "iridas_cube", 33))

    def test_ocio_iridas_cube_of_our_cube(self):
        """OCIO bakes a FileTransform of one of our cubes (0..2 domain) into a 0..1 iridas cube."""
        ours = lut_bake(self.tmp / "ours.cube", recipe=EXAMPLE_RECIPE, size=33, tmp=self.tmp)
        cfg = grade_config(ocio.FileTransform(src=str(ours), interpolation=ocio.INTERP_TETRAHEDRAL))
        ocio.ClearAllCaches()
        self.compare(ocio_bake(self.tmp / "o_of_ours.cube", "iridas_cube", 33, target="target",
                               cfg=cfg))

    def test_ocio_cinespace(self):
        self.compare(ocio_bake(self.tmp / "o.csp", "cinespace", 33))

    def test_ocio_cinespace_with_shaper(self):
        """A 1024-point non-linear pre-LUT: OCIO resamples it with Cinespace's cubic spline."""
        self.compare(ocio_bake(self.tmp / "o_shaper.csp", "cinespace", 33, shaper="shaper",
                               shaper_size=1024), lo=-0.2, hi=2.2)

    def test_ocio_spi3d(self):
        self.compare(ocio_bake(self.tmp / "o.spi3d", "spi3d", 33))

    def test_ocio_ctf_baker(self):
        self.compare(ocio_bake(self.tmp / "o.ctf", "Color Transform Format", 33))

    def test_ocio_houdini(self):
        self.compare(ocio_bake(self.tmp / "o.lut", "houdini", 33))

    def test_ocio_houdini_with_shaper(self):
        self.compare(ocio_bake(self.tmp / "o_shaper.lut", "houdini", 33, shaper="shaper",
                               shaper_size=1024), lo=-0.2, hi=2.2)

    def test_ocio_truelight(self):
        self.compare(ocio_bake(self.tmp / "o.cub", "truelight", 33))

    def test_ocio_iridas_itx(self):
        self.compare(ocio_bake(self.tmp / "o.itx", "iridas_itx", 33))

    def test_ocio_flame_3dl(self):
        self.compare(ocio_bake(self.tmp / "o_flame.3dl", "flame", 17))

    def test_ocio_lustre_3dl(self):
        self.compare(ocio_bake(self.tmp / "o_lustre.3dl", "lustre", 33))

    def test_ocio_clf_baker(self):
        self.compare(ocio_bake(self.tmp / "o_baker.clf", "Academy/ASC Common LUT Format", 33))

    # --- OCIO GroupTransform.write ----------------------------------------------------------

    def test_ocio_clf_group_write(self):
        """Range (0..2 -> 0..1, clamping) + LUT1D (sqrt, 'N 1' array) + LUT3D (no interpolation
        attribute, so the FileTransform's interpolation applies)."""
        n1, n3 = 257, 17
        lut1 = ocio.Lut1DTransform(length=n1)
        for i in range(n1):
            v = (i / (n1 - 1)) ** 0.5
            lut1.setValue(i, v, v, v)
        lut3 = ocio.Lut3DTransform(gridSize=n3)
        tbl = smooth_table(n3)
        for i in range(n3):
            for j in range(n3):
                for k in range(n3):
                    lut3.setValue(i, j, k, *map(float, tbl[i, j, k]))
        group = ocio.GroupTransform([
            ocio.RangeTransform(minInValue=0.0, maxInValue=2.0, minOutValue=0.0, maxOutValue=1.0),
            lut1, lut3])
        path = self.tmp / "o_group.clf"
        group.write(formatName="Academy/ASC Common LUT Format", fileName=str(path),
                    config=common.ocio_config())
        self.compare(path, lo=-0.2, hi=2.2)

    # --- colour-science write_LUT -----------------------------------------------------------

    def colour_lut3d(self, n=33, hi=2.0):
        import colour
        return colour.LUT3D(smooth_table(n), name="kiln reference",
                            domain=np.array([[0.0] * 3, [hi] * 3]))

    def colour_sequence(self, n=33):
        import colour
        x = colour.LUT3x1D.linear_table(1024)
        shaper = colour.LUT3x1D(x ** 0.5, name="sqrt", domain=np.array([[0.0] * 3, [2.0] * 3]))
        return colour.LUTSequence(shaper, colour.LUT3D(smooth_table(n), name="cube"))

    def strip_title(self, path):
        """OCIO's Resolve reader rejects TITLE (colour writes one); OCIO reads a copy without."""
        copy = path.with_name("ocio_" + path.name)
        copy.write_text("".join(l for l in path.read_text().splitlines(True)
                                if not l.upper().startswith("TITLE")))
        return copy

    def test_colour_iridas_cube(self):
        import colour
        path = self.tmp / "c_iridas.cube"
        colour.write_LUT(self.colour_lut3d(), str(path), method="Iridas Cube")
        self.compare(path, lo=-0.2, hi=2.2)

    def test_colour_resolve_cube(self):
        import colour
        path = self.tmp / "c_resolve.cube"
        colour.write_LUT(self.colour_lut3d(), str(path), method="Resolve Cube")
        self.compare(path, lo=-0.2, hi=2.2, ocio_path=self.strip_title(path),
                     note=" [OCIO read a copy without the TITLE line]")

    def test_colour_resolve_cube_with_shaper(self):
        import colour
        path = self.tmp / "c_resolve_shaper.cube"
        colour.write_LUT(self.colour_sequence(), str(path), method="Resolve Cube")
        self.compare(path, lo=-0.2, hi=2.2, ocio_path=self.strip_title(path),
                     note=" [OCIO read a copy without the TITLE line]")

    def test_colour_cinespace(self):
        import colour
        path = self.tmp / "c.csp"
        colour.write_LUT(self.colour_lut3d(), str(path), method="Cinespace")
        self.compare(path, lo=-0.2, hi=2.2)

    def test_colour_cinespace_with_shaper(self):
        import colour
        path = self.tmp / "c_shaper.csp"
        colour.write_LUT(self.colour_sequence(), str(path), method="Cinespace")
        self.compare(path, lo=-0.2, hi=2.2)

    # --- Hand-written .csp pre-LUTs ----------------------------------------------------------

    def handwritten_csp(self, name, preluts, n=5):
        """A .csp with the given pre-LUTs ((inputs, outputs) per channel) and smooth_table(n)."""
        lines = ["CSPLUTV100", "3D", "", "BEGIN METADATA", name, "END METADATA", ""]
        for inputs, outputs in preluts:
            lines += [str(len(inputs)), " ".join(map(repr, inputs)),
                      " ".join(map(repr, outputs))]
        lines += ["", f"{n} {n} {n}"]
        tbl = smooth_table(n)
        for b in range(n):
            for g in range(n):
                for r in range(n):
                    lines.append(" ".join(f"{v:.9g}" for v in tbl[r, g, b]))
        path = self.tmp / f"h_{name}.csp"
        path.write_text("\n".join(lines) + "\n")
        return path

    def test_handwritten_cinespace_sparse_splines(self):
        """Sparse and non-uniform pre-LUTs (3, 5 and 2 points), where Cinespace's spline is far
        from the points' polyline; the 2-point one stays inside 0..1, so OCIO clamps it."""
        self.compare(self.handwritten_csp("sparse", [
            ([0.0, 0.25, 1.0], [0.0, 0.5, 1.0]),
            ([-0.5, 0.0, 0.2, 1.0, 2.0], [0.0, 0.1, 0.45, 0.7, 1.0]),
            ([0.0, 1.0], [0.2, 0.8]),
        ]), lo=-0.8, hi=2.3)

    def test_handwritten_cinespace_overshoot_and_falling(self):
        """A step whose spline dips below 0 and rises above 1 between the points, falling
        outputs, and an identity channel over 0.2..0.8 that OCIO still resamples (and so clamps)
        because the other channels are not identity."""
        self.compare(self.handwritten_csp("overshoot", [
            ([0.0, 0.3, 0.6, 1.0], [0.0, 0.0, 1.0, 1.0]),
            ([0.0, 0.5, 0.75, 1.0], [1.0, 0.6, 0.5, 0.0]),
            ([0.2, 0.4, 0.5, 0.8], [0.2, 0.4, 0.5, 0.8]),
        ]), lo=-0.2, hi=1.2)

    def test_handwritten_cinespace_identity_is_dropped(self):
        """Identity pre-LUTs on every channel (over 0.2..0.8): OCIO drops them, so inputs
        outside 0.2..0.8 reach the cube unclamped."""
        ident = ([0.2, 0.3, 0.5, 0.8], [0.2, 0.3, 0.5, 0.8])
        self.compare(self.handwritten_csp("identity", [ident] * 3), lo=-0.2, hi=1.2)

    def test_handwritten_cinespace_two_points(self):
        """Two-point pre-LUTs on every channel: spanning beyond 0..1 (a domain of the cube)
        and, in a second file, one whose outputs fall."""
        self.compare(self.handwritten_csp("two_fold", [
            ([0.0, 2.0], [-0.25, 1.25]), ([-1.0, 1.0], [0.0, 1.0]), ([0.5, 1.5], [0.0, 1.0]),
        ]), lo=-1.2, hi=2.2)
        self.compare(self.handwritten_csp("two_falling", [
            ([0.0, 2.0], [0.0, 1.0]), ([0.0, 1.0], [1.0, 0.0]), ([0.0, 1.0], [0.0, 1.0]),
        ]), lo=-0.2, hi=2.2)

    # --- Hand-written Nuke .vf and Pandora files (OCIO reads them; no tool here writes them) --

    def test_handwritten_nuke_vf(self):
        """Nuke .vf files, blue fastest: one without global_transform (0..1) and one whose
        scale-only global_transform (pre-divided by the grid size, as Nuke writes it) gives a
        0..4 domain, with a header line Kiln and OCIO both ignore."""
        n, tbl = 5, smooth_table(5)
        rows = [" ".join(f"{v:.9g}" for v in tbl[r, g, b]) for r in range(n) for g in range(n) for b in range(n)]
        plain = self.tmp / "h_plain.vf"
        plain.write_text("#Inventor V2.1 ascii\n# hand-written\ngrid_size 5 5 5\ndata\n" + "\n".join(rows) + "\n")
        self.compare(plain)
        d = 1 / (4 * n)
        wide = self.tmp / "h_wide.vf"
        wide.write_text("#Inventor V2.1 ascii\ngrid_size 5 5 5\nelement_size 1 1 1\n"
                        f"global_transform {d!r} 0 0 0 0 {d!r} 0 0 0 0 {d!r} 0 0 0 0 1\n"
                        "data\n" + "\n".join(rows) + "\n")
        self.compare(wide, lo=-0.5, hi=4.5)

    def test_handwritten_pandora_12_bit(self):
        """A Pandora .mga with 12-bit codes (out 4096: value = code / 4095), blue fastest."""
        n, tbl = 5, smooth_table(5)
        codes = np.clip(np.round(tbl / 1.1 * 4095), 0, 4095).astype(int)
        lines = ["channel 3d", f"in {n ** 3}", "out 4096", "format lut", "values red green blue"]
        i = 0
        for r in range(n):
            for g in range(n):
                for b in range(n):
                    lines.append(f"{i} {codes[r, g, b, 0]} {codes[r, g, b, 1]} {codes[r, g, b, 2]}")
                    i += 1
        path = self.tmp / "h_pandora.mga"
        path.write_text("\n".join(lines) + "\n")
        self.compare(path)

    def test_handwritten_iridas_look(self):
        """An Iridas .look as SpeedGrade writes one: its <shaders> (which Kiln and OCIO skip), an
        empty <mask/>, and the cube as quoted, line-wrapped hex floats, lower case, red fastest."""
        n, tbl = 5, smooth_table(5)
        floats = np.array([tbl[r, g, b] for b in range(n) for g in range(n) for r in range(n)], "<f4")
        hex_digits = floats.tobytes().hex()
        wrapped = "\n      ".join(hex_digits[i:i + 64] for i in range(0, len(hex_digits), 64))
        path = self.tmp / "h.look"
        path.write_text('<?xml version="1.0" ?>\n<look>\n  <shaders>\n    <base><layer type="primary"/></base>\n'
                        f'  </shaders>\n  <mask/>\n  <LUT>\n    <size>"{n}"</size>\n    <data>"\n      {wrapped}"\n'
                        "    </data>\n  </LUT>\n</look>\n")
        self.compare(path)

    def test_handwritten_discreet_1d(self):
        """Discreet/Autodesk 1D .lut files (Flame), which share the .lut extension with Houdini's:
        three 12-bit tables; the old header-less form (one table of 256); 10-bit in with 16-bit
        out from the header; 10-bit in with 12-bit out from the file name (`10to12`); and half
        float output (`65536f`)."""
        def write(name, header, tables):
            path = self.tmp / name
            path.write_text(header + "".join(f"{int(v)}\n" for t in tables for v in t))
            return path
        # OCIO warns that a 1D LUT has no tetrahedral interpolation (it applies linear, as Kiln does).
        level = ocio.GetLoggingLevel()
        ocio.SetLoggingLevel(ocio.LOGGING_LEVEL_NONE)
        self.addCleanup(ocio.SetLoggingLevel, level)
        x = np.linspace(0, 1, 4096)
        self.compare(write("three.lut", "LUT: 3 4096\n", [np.round(4095 * x ** p) for p in (0.45, 0.6, 1.2)]))
        self.compare(write("old.lut", "", [np.round(255 * (1 - np.linspace(0, 1, 256)) ** 2)]))
        x = np.linspace(0, 1, 1024)
        self.compare(write("deep.lut", "LUT: 1 1024 65536\n", [np.round(65535 * x ** 0.7)]))
        self.compare(write("lin10to12log.lut", "# Flame\nLUT: 1 1024\n", [np.round(4095 * x ** 0.5)]))
        halves = np.frombuffer((0.25 + 1.5 * x ** 2).astype(np.float16).tobytes(), np.uint16)
        self.compare(write("half.lut", "LUT: 1 1024 65536f\n", [halves]))

    def test_identity_tiff_graded_by_another_tool(self):
        """The talk's workflow with a TIFF: `lut identity` writes a 16-bit TIFF strip, another
        tool (numpy through imageio) grades its pixels and saves a 16-bit TIFF, and the result,
        converted to .cube, is what OCIO applies: at every lattice node, the grade of that
        node's identity value, to the 16-bit code. The other tool keeps no `kiln:domain`
        description, so the strip reads over the default 0–2 domain, the identity's own."""
        import imageio.v2 as iio

        n = 9
        identity, graded, cube = self.tmp / "id.tif", self.tmp / "graded.tif", self.tmp / "graded.cube"
        common.run_lut("identity", "--size", n, "-o", identity)
        codes = iio.imread(identity, format="TIFF")
        self.assertEqual((codes.dtype, codes.shape), (np.dtype(np.uint16), (n, n * n, 3)))
        x = codes / 65535.0
        grade = np.stack([x[..., 0] ** 0.8, 0.2 + 0.7 * x[..., 1], (x[..., 2] + x[..., 0]) / 2], axis=-1)
        iio.imwrite(graded, np.round(grade * 65535).astype(np.uint16), format="TIFF")
        common.run_lut("convert", graded, cube)
        # Strip pixel (x, y) is lattice node (x mod n, y, x div n).
        xs, ys = np.meshgrid(np.arange(n * n), np.arange(n))
        nodes = 2.0 * np.stack([xs % n, ys, xs // n], axis=-1) / (n - 1)
        want = np.round(grade * 65535) / 65535
        got = common.ocio_apply_file(cube, nodes.astype(np.float32))
        self.assertClose(got, want.astype(np.float32), TOL, inputs=nodes,
                         what="OCIO on the .cube of a TIFF strip graded elsewhere, at the nodes")

    def test_colour_spi3d(self):
        import colour
        path = self.tmp / "c.spi3d"
        colour.write_LUT(self.colour_lut3d(hi=1.0), str(path), method="Sony SPI3D")
        self.compare(path)


if __name__ == "__main__":
    unittest.main()
