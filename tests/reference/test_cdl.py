"""Check 5: our CDL op equals OpenColorIO's CDLTransform (style CDL_NO_CLAMP) on the lattice.

A recipe with only the CDL op and "output": "linear" is baked to .cube; node (i, j, k) has the
sRGB-encoded input u = 2 (i, j, k) / (N - 1), so the CDL sees x = srgb_decode(u). OCIO applies the
same CDL to float32(x). Tolerance |ours - ocio| <= 1e-6 * max(1, |ocio|) (absolute below 1,
relative above: decoded inputs reach 4.95 and outputs ~6).

OCIO processor: OPTIMIZATION_NONE. The default CPU processor (OPTIMIZATION_DEFAULT) includes
OPTIMIZATION_FAST_LOG_EXP_POW, an approximate pow with up to ~1.3e-5 relative error on a CDL
power; without it OCIO's float32 CDL is within ~6e-7 of the float64 formula.

CDL_NO_CLAMP (as measured on OCIO 2.6): out = in * slope + offset; out = out^power where out >= 0,
unchanged where negative; saturation with Rec.709 luma (0.2126, 0.7152, 0.0722); no clamping.
A float64 evaluation of that formula is checked too, at the same tolerance.
"""

import unittest

import numpy as np
import PyOpenColorIO as ocio

import common
from common import RefCase, lut_bake, read_cube_table, srgb_decode

CDLS = {
    "example": dict(slope=[1.1, 1, 0.9], offset=[0.01, 0, -0.01], power=[1, 1.1, 0.95],
                    saturation=0.9),
    # negative offsets drive dark nodes below zero (power skipped there), saturation > 1
    "negative": dict(slope=[0.9, 1.2, 1.0], offset=[-0.05, 0.02, -0.1], power=[1.2, 0.8, 1.0],
                     saturation=1.3),
}


def setUpModule():
    common.require_binary()


def cdl_f64(x, c):
    y = x * np.asarray(c["slope"]) + np.asarray(c["offset"])
    y = np.where(y >= 0, np.abs(y) ** np.asarray(c["power"]), y)
    luma = y @ np.array([0.2126, 0.7152, 0.0722])
    return luma[:, None] + c["saturation"] * (y - luma[:, None])


class CdlVsOcio(RefCase):
    def check(self, name, n):
        c = CDLS[name]
        out = self.tmp / f"cdl_{name}_{n}.cube"
        lut_bake(out, recipe={"ops": [{"op": "cdl", **c}], "output": "linear"}, size=n,
                 tmp=self.tmp)
        size, dmin, dmax, shaper, table = read_cube_table(out)
        self.assertEqual(size, n)
        self.assertIsNone(shaper)
        u = common.lattice_points(n, dmin, dmax)
        ours = table.transpose(2, 1, 0, 3).reshape(-1, 3)
        x = srgb_decode(u)
        t = ocio.CDLTransform(slope=c["slope"], offset=c["offset"], power=c["power"],
                              sat=c["saturation"])
        t.setStyle(ocio.CDL_NO_CLAMP)
        cpu = common.ocio_transform_cpu(t, ocio.OPTIMIZATION_NONE)
        want = common.ocio_apply(cpu, x.astype(np.float32)[None])[0]
        self.assertClose(ours, want, 1e-6, 1e-6, inputs=u,
                         what=f"CDL '{name}' {n}³ nodes vs OCIO CDLTransform CDL_NO_CLAMP")
        self.assertClose(ours, cdl_f64(x, c), 1e-6, 1e-6, inputs=u,
                         what=f"CDL '{name}' {n}³ nodes vs float64 ASC CDL (no clamp)")

    def test_example_17(self):
        self.check("example", 17)

    def test_example_33(self):
        self.check("example", 33)

    def test_negative_33(self):
        self.check("negative", 33)


if __name__ == "__main__":
    unittest.main()


def cc_xml(cid, c):
    """A <ColorCorrection> element for CDL c."""
    v = lambda xs: " ".join(repr(float(x)) for x in xs)  # noqa: E731
    return (f'<ColorCorrection id="{cid}"><SOPNode><Slope>{v(c["slope"])}</Slope>'
            f'<Offset>{v(c["offset"])}</Offset><Power>{v(c["power"])}</Power></SOPNode>'
            f'<SatNode><Saturation>{float(c["saturation"])!r}</Saturation></SatNode></ColorCorrection>')


class CdlFilesVsOcio(RefCase):
    """`lut bake --cdl FILE [--cccid ID]` of .cc, .ccc and .cdl files: every node equals OCIO's
    FileTransform of the same file (which applies the CDL to the value itself, no-clamp style)."""

    def files(self):
        ns = 'xmlns="urn:ASC:CDL:v1.01"'
        cc = self.tmp / "shot.cc"
        cc.write_text(cc_xml("neg", CDLS["negative"]).replace("<ColorCorrection ", f"<ColorCorrection {ns} ", 1))
        ccc = self.tmp / "shots.ccc"
        ccc.write_text(f'<?xml version="1.0"?>\n<ColorCorrectionCollection {ns}>\n'
                       + "\n".join(cc_xml(k, c) for k, c in CDLS.items()) + "\n</ColorCorrectionCollection>\n")
        cdl = self.tmp / "edit.cdl"
        cdl.write_text(f'<ColorDecisionList {ns}>\n'
                       + "".join(f"<ColorDecision>{cc_xml(k, c)}</ColorDecision>\n" for k, c in CDLS.items())
                       + "</ColorDecisionList>\n")
        return [(cc, None), (ccc, None), (ccc, "negative"), (cdl, "negative"), (cdl, "example")]

    def test_cdl_files_bake_to_what_ocio_applies(self):
        for path, cccid in self.files():
            for input_max in (1.0, 2.0):
                out = self.tmp / f"{path.stem}-{cccid}-{input_max}.cube"
                args = ["bake", "--cdl", path, "--size", 17, "--input-max", input_max, "-o", out]
                common.run_lut(*args, *(("--cccid", cccid) if cccid else ()))
                size, lo, hi, _, table = read_cube_table(out)
                self.assertEqual((size, list(hi)), (17, [input_max] * 3))
                nodes = common.lattice_points(17, 0.0, input_max).astype(np.float32)
                ocio.ClearAllCaches()
                ft = ocio.FileTransform(src=str(path), cccId=cccid or "")
                cpu = common.ocio_transform_cpu(ft)
                want = common.ocio_apply(cpu, nodes)
                got = table.transpose(2, 1, 0, 3).reshape(-1, 3)
                self.assertClose(got, want, 1e-6, rtol=1e-6, inputs=nodes,
                                 what=f"{path.name} id={cccid} over 0–{input_max}")
