"""Check 6: `lut check --dump-samples` reports ΔE2000 and ΔE ITP that colour-science recomputes
from the dumped code values, within 1e-6 (absolute below 1, relative above); and the dumped
"ours" / "reference" values are what OCIO (our LUT) and the references give at each input.

Conventions (the CLI's, reproduced with colour-science 0.4.7):
- ΔE2000: code value -> colour.models.eotf_sRGB (IEC 61966-2-1) -> linear BT.709 -> XYZ with the
  normalised primary matrix of the BT.709 primaries and white xy (0.3127, 0.3290), computed by
  colour.normalised_primary_matrix -> colour.XYZ_to_Lab(XYZ, illuminant=(0.3127, 0.3290)) ->
  colour.delta_E(Lab_ours, Lab_ref, method="CIE 2000").
  NB colour.sRGB_to_XYZ is *not* this: it uses IEC 61966-2-1's matrix rounded to 4 decimals.
- ΔE ITP: linear BT.709 -> linear BT.2020 (inverse NPM(2020) @ NPM(709)) -> x 100 (code value 1
  = 100 cd/m²) -> colour.RGB_to_ICtCp(method="ITU-R BT.2100-2 PQ", L_p=10000: the PQ curve's
  absolute normalisation) -> colour.delta_E(ICtCp_ours, ICtCp_ref, method="ITP")
  (= 720 sqrt(ΔI² + (ΔCt/2)² + ΔCp²), BT.2124).
"""

import json
import unittest

import numpy as np

import common
from common import EXAMPLE_RECIPE, RefCase, lut_bake, run_lut, srgb_decode, srgb_encode

TOL = 1e-6
D65 = np.array([0.3127, 0.3290])
BT709 = np.array([[0.64, 0.33], [0.30, 0.60], [0.15, 0.06]])
BT2020 = np.array([[0.708, 0.292], [0.170, 0.797], [0.131, 0.046]])

TONEMAP_ONLY = {"ops": [{"op": "tonemap", "preset": "uncharted2-gdc"}], "output": "srgb"}


def setUpModule():
    common.require_binary()


def colour_delta_e(ours, ref):
    """(ΔE2000, ΔE ITP) per sample from display sRGB code values, with colour-science."""
    import colour

    npm709 = colour.normalised_primary_matrix(BT709, D65)
    npm2020 = colour.normalised_primary_matrix(BT2020, D65)
    to2020 = np.linalg.inv(npm2020) @ npm709

    def lab(code):
        lin = colour.models.eotf_sRGB(np.asarray(code, np.float64))
        return colour.XYZ_to_Lab(colour.algebra.vecmul(npm709, lin), illuminant=D65)

    def ictcp(code):
        lin = colour.models.eotf_sRGB(np.asarray(code, np.float64))
        rgb2020 = colour.algebra.vecmul(to2020, lin)
        return colour.RGB_to_ICtCp(rgb2020 * 100.0, method="ITU-R BT.2100-2 PQ", L_p=10000)

    de2000 = colour.delta_E(lab(ours), lab(ref), method="CIE 2000")
    itp = colour.delta_E(ictcp(ours), ictcp(ref), method="ITP")
    return np.atleast_1d(de2000), np.atleast_1d(itp)


class DeltaEVsColour(RefCase):
    def run_check(self, lut, against, samples=2000, interp=None):
        dump = self.tmp / "samples.json"
        args = ["check", lut, "--against", against, "--samples", samples, "--json",
                "--dump-samples", dump, "--max-delta-e", 1e9, "--max-abs", 1e9]
        if interp:
            args += ["--interp", interp]
        proc = run_lut(*args)
        json.loads(proc.stdout)  # --json prints one JSON document
        common.expect_output(dump, args)
        doc = json.loads(dump.read_text())
        self.assertIn("samples", doc)
        s = doc["samples"]
        self.assertGreater(len(s), 0)
        get = lambda k: np.array([row[k] for row in s], dtype=np.float64)  # noqa: E731
        return {k: get(k) for k in ("input", "ours", "reference", "delta_e_2000", "delta_e_itp")}

    def check_delta_e(self, d, what):
        de2000, itp = colour_delta_e(d["ours"], d["reference"])
        self.assertClose(d["delta_e_2000"][:, None], de2000[:, None], TOL, TOL,
                         inputs=d["input"], what=f"{what}: ΔE2000 vs colour.delta_E('CIE 2000')")
        self.assertClose(d["delta_e_itp"][:, None], itp[:, None], TOL, TOL,
                         inputs=d["input"], what=f"{what}: ΔE ITP vs colour.delta_E('ITP')")

    def test_lut_against_recipe(self):
        recipe = self.tmp / "recipe.json"
        recipe.write_text(json.dumps(EXAMPLE_RECIPE))
        lut = lut_bake(self.tmp / "r17.cube", recipe=EXAMPLE_RECIPE, size=17, tmp=self.tmp)
        d = self.run_check(lut, recipe)
        self.check_delta_e(d, "17³ recipe LUT --against recipe.json")
        with self.subTest(what="dumped 'ours' = OCIO tetrahedral on the LUT at 'input'"):
            want = common.ocio_apply_file(lut, d["input"].astype(np.float32)[None])[0]
            self.assertClose(d["ours"], want, TOL, inputs=d["input"], what="dump 'ours' vs OCIO")

    def test_lut_against_lut_trilinear(self):
        lut = lut_bake(self.tmp / "p17.cube", preset="uncharted4-talk", size=17)
        ref = lut_bake(self.tmp / "p65.cube", preset="uncharted4-talk", size=65)
        d = self.run_check(lut, ref, interp="trilinear")
        self.check_delta_e(d, "17³ LUT --against 65³ LUT (trilinear)")
        inp = d["input"].astype(np.float32)[None]
        with self.subTest(what="dumped 'ours' = OCIO INTERP_LINEAR on the LUT"):
            self.assertClose(d["ours"], common.ocio_apply_file(lut, inp, "trilinear")[0], TOL,
                             inputs=d["input"], what="dump 'ours' vs OCIO")
        with self.subTest(what="dumped 'reference' = OCIO on the reference LUT"):
            ref_t = common.ocio_apply_file(ref, inp, "trilinear")[0]
            ref_q = common.ocio_apply_file(ref, inp, "tetrahedral")[0]
            if common.compare(d["reference"], ref_t, TOL) and common.compare(d["reference"], ref_q, TOL):
                self.fail(common.compare(d["reference"], ref_t, TOL, inputs=d["input"],
                                         what="dump 'reference' vs OCIO on the 65³ LUT "
                                              "(neither trilinear nor tetrahedral)"))

    def test_tonemap_reference_is_colour_hdri(self):
        """For a tonemap-only recipe the dumped reference is encode(clamp(filmic(decode(in))))."""
        from colour_hdri import tonemapping_operator_filmic

        recipe = self.tmp / "tonemap.json"
        recipe.write_text(json.dumps(TONEMAP_ONLY))
        lut = lut_bake(self.tmp / "t17.cube", recipe=TONEMAP_ONLY, size=17, tmp=self.tmp)
        d = self.run_check(lut, recipe)
        self.check_delta_e(d, "tonemap-only recipe")
        want = srgb_encode(np.clip(tonemapping_operator_filmic(srgb_decode(d["input"])), 0, 1))
        self.assertClose(d["reference"], want, TOL, inputs=d["input"],
                         what="dump 'reference' vs colour_hdri filmic (GDC defaults)")


if __name__ == "__main__":
    unittest.main()
