#!/usr/bin/env python3
"""Writes the hand-made nasty inputs of lut-tools/tests/fuzz-regressions/ (the `*-nasty-*` files).

Each is small on disk but declares something huge, nests deeply or holds a megabyte line; every
parser must refuse it quickly (or read it) without panicking or allocating for what it declares.
Run from anywhere: python3 fuzz/make_nasty_inputs.py
"""

import os
import struct
import zlib

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "lut-tools", "tests", "fuzz-regressions")
MEGA_DIGITS = "1" * (1 << 20)


def write(name, data):
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(OUT, name), "wb") as f:
        f.write(data)


def identity_lines(n, fmt="{} {} {}"):
    return "".join(fmt.format(r, g, b) + "\n" for b in range(n) for g in range(n) for r in range(n))


def text_inputs():
    # .cube: the largest sizes with a one-entry body; sizes that overflow; a megabyte data line.
    write("cube-nasty-size-256-tiny-body", "LUT_3D_SIZE 256\n0 0 0\n")
    write("cube-nasty-1d-131072-and-3d-256-tiny-body", "LUT_1D_SIZE 131072\nLUT_3D_SIZE 256\n0 0 0\n1 1 1\n")
    write("cube-nasty-size-overflows-usize", "LUT_3D_SIZE 18446744073709551616\n0 0 0\n")
    write("cube-nasty-size-1mb-digits", "LUT_3D_SIZE " + MEGA_DIGITS + "\n0 0 0\n")
    write("cube-nasty-1mb-digit-data-line", "LUT_3D_SIZE 2\n" + MEGA_DIGITS + "\n" + identity_lines(2)[6:])
    # .spi1d: the longest Length over a one-entry body, a Length past it, a megabyte entry line,
    # and entries that never close.
    write("spi1d-nasty-length-131072-tiny-body", "Version 1\nFrom 0 1\nLength 131072\nComponents 3\n{\n0 0 0\n}\n")
    write("spi1d-nasty-length-overflows-usize", "Version 1\nFrom 0 1\nLength 18446744073709551616\nComponents 1\n{\n0\n}\n")
    write("spi1d-nasty-1mb-digit-entry", "Version 1\nFrom 0 1\nLength 2\nComponents 1\n{\n" + MEGA_DIGITS + "\n1\n}\n")
    write("spi1d-nasty-never-closes", "Version 1\nFrom 0 1\nLength 2\nComponents 1\n{\n0\n1\n" + "0\n" * 1000)
    # Houdini .lut: the largest 3D and 1D sizes over a tiny body, and a section that never closes.
    write("houdini-nasty-3d-256-tiny-body", "Version 3\nType 3D+1D\nFrom 0 1\nLength 256 131072\nLUT:\nPre {\n0\n1\n}\n3D {\n0 0 0\n}\n")
    write("houdini-nasty-length-overflows-usize", "Version 2\nType 3D\nFrom 0 1\nLength 18446744073709551616\nLUT:\n{\n0 0 0\n}\n")
    write("houdini-nasty-never-closes", "Version 2\nType 3D\nFrom 0 1\nLength 2\nLUT:\n{\n" + "0 0 0\n" * 8)
    # Discreet 1D .lut (read through the Houdini target, which hands it on by content): the
    # largest tables over a tiny body, a count past usize, half-float codes that are NaN.
    write("houdini-nasty-discreet-4-tables-65535-tiny-body", "LUT: 4 65535\n0\n")
    write("houdini-nasty-discreet-count-overflows-usize", "LUT: 3 18446744073709551616\n0\n")
    write("houdini-nasty-discreet-half-nan", "LUT: 1 4 65536f\n" + "65535\n" * 4)
    # Truelight .cub: the largest width and input LUT over a tiny body, rows before any section.
    write("truelight-nasty-width-256-tiny-body", "# Truelight Cube v2.0\n# lutLength 131072\n# width 256 256 256\n# Cube\n0 0 0\n# end\n")
    write("truelight-nasty-width-overflows-usize", "# Truelight Cube v2.0\n# width 18446744073709551616 2 2\n# Cube\n0 0 0\n")
    write("truelight-nasty-rows-outside-sections", "# Truelight Cube v2.0\n" + "0 0 0\n" * 1000)
    # Nuke .vf: the largest grid over a tiny body, a size past usize, a megabyte matrix entry.
    write("vf-nasty-grid-256-tiny-body", "#Inventor V2.1 ascii\ngrid_size 256 256 256\ndata\n0 0 0\n")
    write("vf-nasty-grid-overflows-usize", "#Inventor V2.1 ascii\ngrid_size 18446744073709551616 2 2\ndata\n0 0 0\n")
    write("vf-nasty-1mb-digit-transform", "#Inventor V2.1 ascii\ngrid_size 2 2 2\nglobal_transform " + MEGA_DIGITS + " 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\ndata\n" + identity_lines(2))
    # Pandora .mga: the largest entry count over a tiny body, one past usize, huge codes.
    write("pandora-nasty-in-16777216-tiny-body", "channel 3d\nin 16777216\nout 4096\nformat lut\nvalues red green blue\n0 0 0 0\n")
    write("pandora-nasty-in-overflows-usize", "channel 3d\nin 18446744073709551616\nout 4096\nvalues red green blue\n0 0 0 0\n")
    write("pandora-nasty-codes-past-u64", "channel 3d\nin 8\nout 4096\nvalues red green blue\n" + "".join(f"{i} 99999999999999999999999 0 0\n" for i in range(8)))
    # Iridas .look: the largest size over a tiny data block, a megabyte of hex, an entity bomb.
    write("look-nasty-size-256-tiny-data", '<look><LUT><size>"256"</size><data>"0000803F"</data></LUT></look>')
    write("look-nasty-1mb-hex-odd-length", '<look><LUT><size>"2"</size><data>"' + "A" * ((1 << 20) + 1) + '"</data></LUT></look>')
    write("look-nasty-billion-laughs", '<?xml version="1.0"?>\n<!DOCTYPE l [<!ENTITY a "aaaaaaaaaa">' + "".join(f'<!ENTITY {chr(98 + i)} "' + f"&{chr(97 + i)};" * 10 + '">' for i in range(8)) + ']>\n<look><LUT><size>"2"</size><data>&i;</data></LUT></look>')
    # ASC CDL: nesting past the limit, a megabyte number, a billion-laughs entity bomb.
    write("cdl-nasty-nested-100000-deep", "<ColorCorrection>" + "<a>" * 100000 + "</a>" * 100000 + "</ColorCorrection>")
    write("cdl-nasty-1mb-digit-slope", "<ColorCorrection><SOPNode><Slope>" + MEGA_DIGITS + " 1 1</Slope></SOPNode></ColorCorrection>")
    laughs = '<?xml version="1.0"?>\n<!DOCTYPE l [<!ENTITY a "aaaaaaaaaa">' + "".join(f'<!ENTITY {chr(98 + i)} "' + f"&{chr(97 + i)};" * 10 + '">' for i in range(8)) + "]>\n<ColorCorrection id=\"&i;\"/>"
    write("cdl-nasty-billion-laughs", laughs)
    # .spi3d
    write("spi3d-nasty-size-256-tiny-body", "SPILUT 1.0\n3 3\n256 256 256\n0 0 0 0 0 0\n")
    write("spi3d-nasty-sizes-overflow", "SPILUT 1.0\n3 3\n4294967296 4294967296 4294967296\n0 0 0 0 0 0\n")
    write("spi3d-nasty-index-1mb-digits", "SPILUT 1.0\n3 3\n2 2 2\n" + MEGA_DIGITS + " 0 0 0 0 0\n")
    write("spi3d-nasty-huge-float-index", "SPILUT 1.0\n3 3\n2 2 2\n" + "1e30 0 0 0 0 0\n" * 8)
    # .3dl
    write("threedl-nasty-1mb-digit-line", MEGA_DIGITS + "\n")
    write("threedl-nasty-mesh-256-tiny-body", " ".join(str(i * 4) for i in range(256)) + "\n0 0 0\n")
    write("threedl-nasty-beyond-16-bit", "0 1023\n" + identity_lines(2, "{} {} 99999999"))
    # .csp
    csp_head = "CSPLUTV100\n3D\n\n"
    identity_prelut = "2\n0 1\n0 1\n" * 3
    write("csp-nasty-prelut-131072-points-tiny-rows", csp_head + "131072\n0 1\n0 1\n" + identity_prelut + "\n2 2 2\n")
    write("csp-nasty-size-256-tiny-body", csp_head + identity_prelut + "\n256 256 256\n0 0 0\n")
    write("csp-nasty-prelut-count-1mb-digits", csp_head + MEGA_DIGITS + "\n0 1\n0 1\n")
    write("csp-nasty-metadata-never-ends", csp_head + "BEGIN METADATA\n" + "x\n" * 10000)
    # A pre-LUT whose spline overshoots past f32: inputs a subnormal apart, outputs at f32 max.
    write(
        "csp-nasty-spline-overflows-f32",
        csp_head
        + "3\n0 1e-45 1\n-3.4e38 3.4e38 -3.4e38\n"
        + identity_prelut[: len("2\n0 1\n0 1\n") * 2]
        + "\n2 2 2\n"
        + identity_lines(2),
    )
    # CLF
    clf = '<?xml version="1.0"?>\n<ProcessList id="x" compCLFversion="3.0">\n{}\n</ProcessList>\n'
    write("clf-nasty-dim-65536-cubed", clf.format('<LUT3D><Array dim="65536 65536 65536 3">0 0 0</Array></LUT3D>'))
    write(
        "clf-nasty-dim-overflows-usize",
        clf.format('<LUT3D><Array dim="4294967296 4294967296 4294967296 3">0 0 0</Array></LUT3D>'),
    )
    write("clf-nasty-lut1d-dim-huge", clf.format('<LUT1D><Array dim="18446744073709551615 3">0 0 0</Array></LUT1D>'))
    write("clf-nasty-dim-1mb-digits", clf.format('<LUT3D><Array dim="' + MEGA_DIGITS + ' 2 2 3">0</Array></LUT3D>'))
    depth = 100_000
    write("clf-nasty-nested-100000-deep", clf.format("<Info>" * depth + "</Info>" * depth))
    write(
        "clf-nasty-billion-laughs",
        '<?xml version="1.0"?>\n<!DOCTYPE lolz [\n<!ENTITY lol "lol">\n'
        + "".join(
            '<!ENTITY lol{} "{}">\n'.format(i, ("&lol{};".format(i - 1) if i > 1 else "&lol;") * 10)
            for i in range(1, 10)
        )
        + "]>\n<ProcessList><Description>&lol9;</Description></ProcessList>\n",
    )
    write(
        "clf-nasty-range-extremes",
        clf.format(
            "<Range><minInValue>-1.7e308</minInValue><maxInValue>1.7e308</maxInValue>"
            "<minOutValue>0</minOutValue><maxOutValue>1e-308</maxOutValue></Range>"
            '<LUT3D><Array dim="2 2 2 3">' + "0 0 0 " * 8 + "</Array></LUT3D>"
        ),
    )
    # Recipes
    write("recipe-nasty-nested-arrays", "[" * 100_000 + "]" * 100_000)
    write("recipe-nasty-1mb-number", '{"ops":[{"op":"exposure","stops":' + MEGA_DIGITS + "}]}")
    write("recipe-nasty-10000-ops", '{"ops":[' + ",".join(['{"op":"exposure","stops":0.001}'] * 10000) + "]}")
    write(
        "recipe-nasty-extreme-params",
        '{"domain":{"max":16,"shaper":"log2","log2_offset":1e-300},"ops":['
        '{"op":"exposure","stops":1000},{"op":"contrast","amount":1e300,"pivot":1e-300},'
        '{"op":"tonemap","preset":"uncharted2-blog","white_point":1e-300}]}',
    )


def exr_attribute(name, kind, value):
    return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(value)) + value


def exr_attributes(width, height, names=(b"B", b"G", b"R"), compression=0):
    channels = b"".join(c + b"\0" + struct.pack("<iB3xii", 1, 0, 1, 1) for c in names) + b"\0"
    window = struct.pack("<iiii", 0, 0, width - 1, height - 1)
    return (
        exr_attribute("channels", "chlist", channels)
        + exr_attribute("compression", "compression", bytes([compression]))
        + exr_attribute("dataWindow", "box2i", window)
        + exr_attribute("displayWindow", "box2i", window)
        + exr_attribute("lineOrder", "lineOrder", b"\0")
        + exr_attribute("pixelAspectRatio", "float", struct.pack("<f", 1.0))
        + exr_attribute("screenWindowCenter", "v2f", struct.pack("<ff", 0.0, 0.0))
        + exr_attribute("screenWindowWidth", "float", struct.pack("<f", 1.0))
    )


def exr_header(width, height, compression=0):
    return b"\x76\x2f\x31\x01" + struct.pack("<i", 2) + exr_attributes(width, height, compression=compression) + b"\0"


def exr_multipart(parts):
    """A multi-part scanline EXR, uncompressed half channels; `parts` is a list of
    (width, height, channel names, with_pixels)."""
    headers = b""
    for i, (width, height, names, _) in enumerate(parts):
        headers += (
            exr_attributes(width, height, names)
            + exr_attribute("name", "string", b"part%d" % i)
            + exr_attribute("type", "string", b"scanlineimage")
            + exr_attribute("chunkCount", "int", struct.pack("<i", height))
            + b"\0"
        )
    head = b"\x76\x2f\x31\x01" + struct.pack("<i", 2 | 0x1000) + headers + b"\0"
    position = len(head) + 8 * sum(h for _, h, _, _ in parts)
    tables, chunks = b"", b""
    for i, (width, height, names, with_pixels) in enumerate(parts):
        for y in range(height if with_pixels else 0):
            pixels = struct.pack("<e", 0.5) * (width * len(names))
            chunk = struct.pack("<iii", i, y, len(pixels)) + pixels
            tables += struct.pack("<Q", position + len(chunks))
            chunks += chunk
        if not with_pixels:
            tables += struct.pack("<Q", 1 << 40) * height
    return head + tables + chunks


def image_inputs():
    # EXR: a 256³ strip (65536×256 half RGB, uncompressed: one chunk per scanline) cut short.
    header = exr_header(65536, 256)
    write("exr-nasty-65536x256-header-only", header)
    table_end = len(header) + 8 * 256
    chunk = struct.pack("<ii", 0, 65536 * 3 * 2) + b"\0" * 64
    write("exr-nasty-65536x256-one-short-chunk", header + struct.pack("<Q", table_end) * 256 + chunk)
    # The same with the offset table pointing far past the end of the file.
    write("exr-nasty-65536x256-offsets-past-end", header + struct.pack("<Q", 1 << 62) * 256)
    # Not a strip: 2^31−1 × 1 pixels; must be refused from the header alone.
    # Two parts: the first a valid 2³ strip size (4×2) without RGB channels, the second, the one
    # with RGB that the pixel reader picks, of another size.
    write("exr-multipart-rgb-part-larger-than-first", exr_multipart([(4, 2, (b"Y",), True), (16, 4, (b"B", b"G", b"R"), True)]))
    write("exr-multipart-rgb-part-huge", exr_multipart([(4, 2, (b"Y",), True), (65536, 4096, (b"B", b"G", b"R"), False)]))
    write("exr-nasty-huge-not-a-strip", exr_header(0x7FFFFFFF, 1) + struct.pack("<Q", 0) * 1)

    # PNG: a 256³ strip (65536×256, 16-bit RGB) with almost no image data.
    def chunk_bytes(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    def png(width, height, depth, colour, interlace, idat, extra=b""):
        ihdr = struct.pack(">IIBBBBB", width, height, depth, colour, 0, 0, interlace)
        return (
            b"\x89PNG\r\n\x1a\n"
            + chunk_bytes(b"IHDR", ihdr)
            + extra
            + (chunk_bytes(b"IDAT", idat) if idat is not None else b"")
            + chunk_bytes(b"IEND", b"")
        )

    tiny = zlib.compress(b"\0" * 32)
    write("png-nasty-65536x256-truncated-idat", png(65536, 256, 16, 2, 0, tiny))
    write("png-nasty-65536x256-interlaced-truncated", png(65536, 256, 16, 6, 1, tiny))
    write("png-nasty-65536x256-no-idat", png(65536, 256, 16, 2, 0, None))
    write("png-nasty-huge-not-a-strip", png(0x7FFFFFFF, 0x7FFFFFFF, 16, 6, 0, tiny))
    # Hald CLUTs: a level-16 square (4096×4096, a 256³ cube) over a tiny body, read by the Hald
    # target and by the PNG one (which reads square images as Hald CLUTs); and a square that is
    # no level's size.
    for target in ("hald", "png"):
        write(f"{target}-nasty-4096-square-truncated-idat", png(4096, 4096, 16, 2, 0, tiny))
        write(f"{target}-nasty-4096-square-interlaced-truncated", png(4096, 4096, 16, 6, 1, tiny))
    write("hald-nasty-huge-square", png(0x7FFFFFFF, 0x7FFFFFFF, 16, 2, 0, tiny))
    domain = chunk_bytes(b"tEXt", b"kiln:domain\0nan inf")
    rows = b"".join(b"\0" + b"\0" * (4 * 6) for _ in range(2))
    write("png-nasty-domain-not-finite", png(4, 2, 16, 2, 0, zlib.compress(rows), domain))


def tiff(width, height, strip_offset, strip_bytes, data=b"", compression=1, bits=16):
    """A little-endian RGB TIFF with one strip, whose header says what the arguments say."""
    entries = [
        (256, 4, 1, width), (257, 4, 1, height), (258, 3, 3, 0), (259, 3, 1, compression),
        (262, 3, 1, 2), (273, 4, 1, strip_offset), (277, 3, 1, 3), (278, 4, 1, height),
        (279, 4, 1, strip_bytes), (284, 3, 1, 1),
    ]
    ifd_size = 2 + 12 * len(entries) + 4
    bits_at = 8 + ifd_size
    out = b"II*\0" + struct.pack("<I", 8) + struct.pack("<H", len(entries))
    for tag, kind, count, value in entries:
        if tag == 258:
            value = bits_at
        packed = struct.pack("<HH", value, 0) if kind == 3 else struct.pack("<I", value)
        out += struct.pack("<HHI", tag, kind, count) + packed
    return out + struct.pack("<I", 0) + struct.pack("<HHH", bits, bits, bits) + data


def tiff_inputs():
    # A 256³ strip (65536×256 16-bit RGB, 96 MiB of pixels) with almost none of them present.
    write("tiff-nasty-65536x256-strip-past-end", tiff(65536, 256, 1 << 30, 65536 * 256 * 6))
    write("tiff-nasty-65536x256-header-only", tiff(65536, 256, 72, 65536 * 256 * 6, b"\0" * 64))
    # The same declared as Deflate-compressed, with a few bytes of stream.
    write("tiff-nasty-65536x256-deflate-tiny", tiff(65536, 256, 72, 16, zlib.compress(b"\0" * 4096)[:16], compression=8))
    # Not a strip: 2^31−1 × 1 pixels; refused from the header alone.
    write("tiff-nasty-huge-not-a-strip", tiff(0x7FFFFFFF, 1, 72, 0x7FFFFFFF))


if __name__ == "__main__":
    os.makedirs(OUT, exist_ok=True)
    text_inputs()
    image_inputs()
    tiff_inputs()
    print("\n".join(sorted(n for n in os.listdir(OUT) if "-nasty-" in n)))
