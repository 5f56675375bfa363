"""Check: `lut convert IN OUT --size N [--interp I]` resamples a LUT the way OpenColorIO's Baker
samples a transform: every node of the new N³ lattice (over IN's input domain) holds what OCIO's
CPU processor gives for IN at that node, within 1e-6, tetrahedral and trilinear, down- and
upsampling, with a 1D shaper folded in.
"""

import json
import unittest

import common
from common import (EXAMPLE_RECIPE, INTERPS, RefCase, lattice_points, lut_bake, ocio_apply,
                    ocio_file_cpu, read_cube_table, run_lut)
from test_foreign_luts import ocio_bake

TOL = 1e-6


def setUpModule():
    common.require_binary()


class ResampleAgainstOcio(RefCase):
    def check(self, src, size, interp):
        out = self.tmp / f"{src.stem}-{size}-{interp}.cube"
        run_lut("convert", src, out, "--size", size, "--interp", interp)
        domain = json.loads(run_lut("info", src, "--json").stdout)["domain"]
        got_size, lo, hi, shaper, table = read_cube_table(out)
        self.assertEqual(got_size, size)
        self.assertIsNone(shaper, "the shaper is folded into the resampled cube")
        self.assertEqual((list(lo), list(hi)), (domain["min"], domain["max"]))
        nodes = lattice_points(size, lo, hi).astype("float32")
        want = ocio_apply(ocio_file_cpu(src, INTERPS[interp]), nodes)
        got = table.transpose(2, 1, 0, 3).reshape(-1, 3)  # [r, g, b] to red fastest
        self.assertClose(got, want, TOL, inputs=nodes, what=f"{src.name} → {size}³ {interp}")

    def test_a_kiln_grade_down_and_up(self):
        cube = lut_bake(self.tmp / "grade.cube", recipe=EXAMPLE_RECIPE, size=33)
        for size in (17, 36, 65):
            for interp in INTERPS:
                self.check(cube, size, interp)

    def test_a_resolve_cube_with_a_shaper(self):
        src = ocio_bake(self.tmp / "shaped.cube", "resolve_cube", 17, shaper="shaper", shaper_size=1024)
        for interp in INTERPS:
            self.check(src, 33, interp)


if __name__ == "__main__":
    unittest.main()
