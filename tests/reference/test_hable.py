"""Check 4: our Hable curve equals colour-hdri's `tonemapping_operator_filmic` (Hable 2010).

colour-hdri 0.2.6: tonemapping_operator_filmic(RGB, shoulder_strength=0.22, linear_strength=0.3,
linear_angle=0.1, toe_strength=0.2, toe_numerator=0.01, toe_denominator=0.3, exposure_bias=2,
linear_whitepoint=11.2) = f(RGB * exposure_bias) / f(linear_whitepoint), per channel, no clamp;
exposure_bias is a multiplier (2 = one stop) and the white point is not biased. Its defaults are
the GDC (uncharted2-gdc) constants.

Our LUT's input is sRGB-encoded: lattice node i has input u_i = 2 i / (N - 1), the curve sees
x = srgb_decode(u_i). The lattice nodes are read from the baked .cube (values as written) and
compared per channel within 1e-6.
"""

import unittest

import numpy as np

import common
from common import RefCase, lut_bake, read_cube_table, srgb_decode, srgb_encode

TOL = 1e-6

GDC = dict(shoulder_strength=0.22, linear_strength=0.30, linear_angle=0.10, toe_strength=0.20,
           toe_numerator=0.01, toe_denominator=0.30, exposure_bias=2.0, linear_whitepoint=11.2)
# John Hable, "Filmic Tonemapping Operators" (filmicworlds.com, 2010): A .15 B .50 C .10 D .20
# E .02 F .30 W 11.2, ExposureBias 2.0.
BLOG = dict(shoulder_strength=0.15, linear_strength=0.50, linear_angle=0.10, toe_strength=0.20,
            toe_numerator=0.02, toe_denominator=0.30, exposure_bias=2.0, linear_whitepoint=11.2)


def setUpModule():
    common.require_binary()


def filmic(x, params):
    from colour_hdri import tonemapping_operator_filmic
    return tonemapping_operator_filmic(np.asarray(x, np.float64), **params)


class HableVsColourHdri(RefCase):
    def nodes(self, out, n):
        size, dmin, dmax, shaper, table = read_cube_table(out)
        self.assertEqual(size, n)
        self.assertIsNone(shaper, "the default domain should not need a 1D shaper")
        self.assertTrue(np.allclose(dmin, 0) and np.allclose(dmax, 2),
                        f"default domain should be 0..2, file says {dmin}..{dmax}")
        u = common.lattice_points(n, 0.0, 2.0)  # red-fastest, matches table order below
        ours = table.transpose(2, 1, 0, 3).reshape(-1, 3)  # [r,g,b] -> red-fastest rows
        return u, ours

    def check_linear(self, preset, params, n):
        out = self.tmp / f"{preset}_{n}.cube"
        lut_bake(out, recipe={"ops": [{"op": "tonemap", "preset": preset}], "output": "linear"},
                 size=n, tmp=self.tmp)
        u, ours = self.nodes(out, n)
        want = filmic(srgb_decode(u), params)
        self.assertClose(ours, want, TOL, inputs=u,
                         what=f"{preset} (output linear, {n}³) nodes vs colour_hdri filmic")

    def test_gdc_linear_33(self):
        self.check_linear("uncharted2-gdc", GDC, 33)

    def test_gdc_linear_17(self):
        self.check_linear("uncharted2-gdc", GDC, 17)

    def test_blog_linear_33(self):
        self.check_linear("uncharted2-blog", BLOG, 33)

    def test_gdc_preset_display_output(self):
        """`lut bake --preset uncharted2-gdc`: nodes = sRGB encode of the curve clamped to 0..1."""
        n = 33
        out = lut_bake(self.tmp / "gdc.cube", preset="uncharted2-gdc", size=n)
        u, ours = self.nodes(out, n)
        want = srgb_encode(np.clip(filmic(srgb_decode(u), GDC), 0.0, 1.0))
        self.assertClose(ours, want, TOL, inputs=u,
                         what="--preset uncharted2-gdc nodes vs encode(clamp(colour_hdri filmic))")


if __name__ == "__main__":
    unittest.main()
