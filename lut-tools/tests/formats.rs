//! Every format: read(write(lut)) == lut, known files read to known values, and malformed input
//! is an error that says where — never a panic or an oversized allocation.

use lut_tools::formats::{Format, ThreeDlDepth, WriteOptions};
use lut_tools::lut::{Cube, Lut, Shaper};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

fn lut_strategy(domain_max: f32) -> impl Strategy<Value = Lut> {
    (2usize..7).prop_flat_map(move |n| {
        proptest::collection::vec(proptest::array::uniform3(-1.0f32..4.0), n * n * n).prop_map(
            move |data| {
                let mut lut =
                    Lut::new(Cube::new(n, [0.0; 3], [domain_max; 3], data).expect("cube"));
                lut.title = Some("prop".into());
                lut
            },
        )
    })
}

/// Display-referred LUTs: outputs in 0–1 with white reached, as integer formats need.
fn display_lut_strategy() -> impl Strategy<Value = Lut> {
    (2usize..7).prop_flat_map(|n| {
        proptest::collection::vec(proptest::array::uniform3(0.0f32..=1.0), n * n * n).prop_map(
            move |mut data| {
                data[n * n * n - 1] = [1.0; 3];
                Lut::new(Cube::new(n, [0.0; 3], [1.0; 3], data).expect("cube"))
            },
        )
    })
}

fn with_shaper(mut lut: Lut) -> Lut {
    let max = lut.cube.domain_max[0];
    let table = (0..64)
        .map(|i| [(i as f32 / 63.0).powf(0.7) * max; 3])
        .collect();
    lut.shaper = Some(Shaper::new([0.0; 3], [2.0; 3], table).expect("shaper"));
    lut
}

fn round_trip(lut: &Lut, format: Format, options: WriteOptions) -> Lut {
    let bytes = format.write(lut, options).expect("write");
    format.read(&bytes, "mem").expect("read back")
}

/// `a` and `b` give the same results within 1e-5 (relative above 1) at 200 points of `[0, max]³`.
fn assert_apply_alike(a: &Lut, b: &Lut, max: f32) -> Result<(), TestCaseError> {
    let tetrahedral = |lut| lut_tools::Sampler::new(lut, lut_tools::Interpolation::Tetrahedral);
    let (a, b) = (tetrahedral(a), tetrahedral(b));
    for i in 0..200 {
        let x = [i, i * 7 % 200, i * 13 % 200].map(|k| k as f32 / 200.0 * max);
        let (p, q) = (a.sample(x), b.sample(x));
        for c in 0..3 {
            prop_assert!(
                (p[c] - q[c]).abs() <= 1e-5 * (1.0 + p[c].abs()),
                "{:?}: {:?} vs {:?}",
                x,
                p,
                q
            );
        }
    }
    Ok(())
}

/// Formats that keep values exactly compare cube data and domains bit for bit.
fn assert_same_table(a: &Lut, b: &Lut, format: Format) {
    assert_eq!(a.cube.size(), b.cube.size(), "{format:?}");
    assert_eq!(a.cube.data(), b.cube.data(), "{format:?}");
    assert_eq!(a.input_domain(), b.input_domain(), "{format:?}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn exact_formats_round_trip_bit_for_bit(lut in lut_strategy(2.0), unit in lut_strategy(1.0)) {
        for format in [Format::Cube, Format::Csp, Format::Clf, Format::Exr, Format::NukeVf] {
            let back = round_trip(&lut, format, WriteOptions::default());
            assert_same_table(&lut, &back, format);
        }
        let float_3dl = WriteOptions { threedl_depth: ThreeDlDepth::Float, ..Default::default() };
        for (format, options) in [(Format::Spi3d, WriteOptions::default()), (Format::Itx, WriteOptions::default()), (Format::Houdini, WriteOptions::default()), (Format::Truelight, WriteOptions::default()), (Format::Look, WriteOptions::default()), (Format::ThreeDl, float_3dl)] {
            let back = round_trip(&unit, format, options);
            assert_same_table(&unit, &back, format);
        }
        prop_assert_eq!(round_trip(&lut, Format::Cube, WriteOptions::default()).title, lut.title.clone());
    }

    #[test]
    fn shaper_luts_round_trip_through_the_formats_that_hold_one(lut in lut_strategy(1.0)) {
        let lut = with_shaper(lut);
        let written = lut.shaper.as_ref().map(|s| s.data().to_vec()).unwrap_or_default();
        for format in [Format::Cube, Format::Clf, Format::Houdini] {
            let back = round_trip(&lut, format, WriteOptions::default());
            assert_same_table(&lut, &back, format);
            prop_assert_eq!(back.shaper.as_ref().map(|s| s.data().to_vec()), Some(written.clone()));
        }
        // .csp pre-LUTs are splines, resampled to 65536 points on reading; the ends are exact.
        let back = round_trip(&lut, Format::Csp, WriteOptions::default());
        assert_same_table(&lut, &back, Format::Csp);
        let shaper = back.shaper.as_ref().map(|s| s.data().to_vec()).unwrap_or_default();
        prop_assert_eq!(shaper.len(), 65536);
        prop_assert_eq!((shaper[0], shaper[65535]), (written[0], written[written.len() - 1]));
    }

    #[test]
    fn quantising_formats_are_stable_after_one_trip(lut in display_lut_strategy()) {
        let cases = [
            (Format::Png, WriteOptions::default()),
            (Format::Tiff, WriteOptions::default()),
            (Format::Exr, WriteOptions { exr_half: true, ..Default::default() }),
            (Format::ThreeDl, WriteOptions { threedl_depth: ThreeDlDepth::Integer(12), ..Default::default() }),
            (Format::Pandora, WriteOptions::default()),
        ];
        for (format, options) in cases {
            let once = round_trip(&lut, format, options);
            let twice = round_trip(&once, format, options);
            assert_same_table(&once, &twice, format);
        }
    }

    #[test]
    fn truelight_input_luts_apply_the_same_after_a_trip(lut in lut_strategy(1.0)) {
        let mut lut = lut;
        let curve = (0..64).map(|i| [(i as f32 / 63.0).powf(0.7), (i as f32 / 63.0).powf(1.3), i as f32 / 63.0]).collect();
        lut.shaper = Some(Shaper::new([0.0; 3], [1.0; 3], curve).expect("shaper"));
        let back = round_trip(&lut, Format::Truelight, WriteOptions::default());
        prop_assert_eq!(back.cube.data(), lut.cube.data());
        assert_apply_alike(&lut, &back, 1.0)?;
    }

    #[test]
    fn houdini_luts_of_other_ranges_apply_the_same_after_a_trip(lut in lut_strategy(2.0)) {
        // A 0–2 LUT goes in as Type 3D+1D with a linear two-point pre-curve.
        let back = round_trip(&lut, Format::Houdini, WriteOptions::default());
        prop_assert_eq!(back.input_domain(), lut.input_domain());
        assert_apply_alike(&lut, &back, 2.0)?;
    }

    #[test]
    fn one_dimensional_luts_round_trip_through_spi1d_and_cube(
        values in proptest::collection::vec(proptest::array::uniform3(-1.0f32..4.0), 2..64),
        lo in -1.0f32..0.5,
        width in 0.01f32..8.0,
        per_channel in any::<bool>(),
    ) {
        let data = values.iter().map(|v| if per_channel { *v } else { [v[0]; 3] }).collect();
        let shaper = Shaper::new([lo; 3], [lo + width; 3], data).expect("shaper");
        let lut = Lut::one_dimensional(shaper.clone()).expect("1D");
        for format in [Format::Spi1d, Format::Cube] {
            let back = round_trip(&lut, format, WriteOptions::default());
            let got = back.as_one_dimensional().expect("still 1D");
            prop_assert_eq!(got.data(), shaper.data(), "{:?}", format);
            prop_assert_eq!((got.domain_min, got.domain_max), (shaper.domain_min, shaper.domain_max));
        }
        // A 3D LUT has no .spi1d form.
        prop_assert!(Format::Spi1d.write(&Lut::new(Cube::identity(3, [0.0; 3], [1.0; 3]).expect("id")), WriteOptions::default()).is_err());
    }

    #[test]
    fn hald_cluts_are_stable_after_one_trip(level in 2usize..4, seed in any::<u64>()) {
        let n = level * level;
        let mut rng = fastrand::Rng::with_seed(seed);
        let data = (0..n * n * n).map(|_| [rng.f32(), rng.f32(), rng.f32()]).collect();
        let lut = Lut::new(Cube::new(n, [0.0; 3], [1.0; 3], data).expect("cube"));
        let once = round_trip(&lut, Format::Hald, WriteOptions::default());
        let twice = round_trip(&once, Format::Hald, WriteOptions::default());
        assert_same_table(&once, &twice, Format::Hald);
        for (a, b) in lut.cube.data().iter().zip(once.cube.data()) {
            for c in 0..3 {
                prop_assert!((a[c] - b[c]).abs() <= 0.5 / 65535.0 + 1e-7, "{a:?} {b:?}");
            }
        }
    }

    #[test]
    fn damaged_files_error_and_never_panic(lut in lut_strategy(1.0), cut in 0.0f64..1.0, flip in any::<(usize, u8)>()) {
        for format in Format::ALL {
            // Kiln does not write Discreet 1D LUTs: damage a hand-written one.
            let bytes = if format == Format::Discreet {
                discreet_sample().into_bytes()
            } else {
                let Ok(bytes) = format.write(&lut, WriteOptions::default()) else { continue };
                bytes
            };
            let truncated = &bytes[..(bytes.len() as f64 * cut) as usize];
            let _ = format.read(truncated, "cut");
            let mut flipped = bytes.clone();
            let at = flip.0 % flipped.len();
            flipped[at] ^= flip.1 | 1;
            let _ = format.read(&flipped, "flipped");
        }
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        for format in Format::ALL {
            let _ = format.read(&bytes, "noise");
        }
    }
}

/// A Discreet 1D LUT: three 12-bit tables of 4096 entries.
fn discreet_sample() -> String {
    let mut text = "LUT: 3 4096\n".to_string();
    for c in 0..3 {
        for i in 0..4096 {
            text += &format!("{}\n", (i * (c + 1) / 3).min(4095));
        }
    }
    text
}

fn read_text(format: Format, text: &str) -> Result<Lut, String> {
    format
        .read(text.as_bytes(), "test.lut")
        .map_err(|e| e.to_string())
}

#[test]
fn a_lying_size_header_is_refused_before_allocating() {
    let err = read_text(Format::Cube, "# huge\nLUT_3D_SIZE 100000\n0 0 0\n").expect_err("too big");
    assert!(
        err.contains("test.lut:2") && err.contains("100000"),
        "{err}"
    );
    // Within the limit but far more entries than the file holds.
    let err = read_text(Format::Cube, "LUT_3D_SIZE 256\n0 0 0\n").expect_err("too short");
    assert!(err.contains("entries") && err.contains("bytes"), "{err}");
    let err = read_text(Format::Clf, r#"<ProcessList id="x" compCLFversion="3"><LUT3D><Array dim="4000000000 4000000000 4000000000 3">0 0 0</Array></LUT3D></ProcessList>"#).expect_err("dims");
    assert!(err.contains("dim"), "{err}");
    let err =
        read_text(Format::Spi3d, "SPILUT 1.0\n3 3\n200 200 200\n0 0 0 0 0 0\n").expect_err("spi3d");
    assert!(err.contains("test.lut:3"), "{err}");
    let err = read_text(
        Format::Spi1d,
        "Version 1\nFrom 0 1\nLength 131072\nComponents 3\n{\n0 0 0\n}\n",
    )
    .expect_err("spi1d");
    assert!(err.contains("test.lut:3") && err.contains("bytes"), "{err}");
}

#[test]
fn errors_name_the_line_and_the_problem() {
    let cases: [(Format, &str, &str, &str); 19] = [
        (Format::NukeVf, "#Inventor V2.1 ascii\ngrid_size 2 2 2\nglobal_transform 1 0 0 0 0 1 0 0 0 0 1 0 0.1 0 0 1\n", "test.lut:3", "translations"),
        (Format::Pandora, "channel 3d\nin 8\nout 4096\nformat lut\nvalues red green blue\n0 0 0 0\n2 0 0 0\n# a comment as long as the six entries that are missing\n", "test.lut:7", "numbered 2"),
        (Format::Truelight, "# Truelight Cube v2.0\n# iDims 3\n# oDims 3\n# width 2 3 2\n", "test.lut:4", "three equal sizes"),
        (Format::Truelight, "# Truelight Cube v2.0\n# width 2 2 2\n# a comment as long as the seven rows that are missing\n# Cube\n0 0 0\n# end\n", "test.lut:6", "1 Cube rows, but the header declares 8"),
        (Format::Houdini, "Version 2\nType RGBA\nFrom 0 1\nLength 4\nLUT:\n", "test.lut:2", "`C` and `RGB` LUTs"),
        (Format::Houdini, "Version 2\nType 3D\nFrom 0 1\nTo 0 2\n", "test.lut:4", "only `To 0 1`"),
        (Format::Houdini, &format!("Version 2\nType 3D\nFrom 0 1\nLength 2\nLUT:\n{{\n{}}}\n", "0 0 0\n".repeat(9)), "test.lut:15", "more than the 8 entries"),
        (Format::Spi1d, "Version 1\nFrom 0 1\nLength 3\nComponents 1\n{\n0\n0.5\n}\n", "test.lut:8", "2 entries, but `Length` declares 3"),
        (Format::Spi1d, "Version 1\nFrom 0 1\nLength 2\nComponents 3\n{\n0 0 0\n1 1\n}\n", "test.lut:7", "expected 3 numbers, found 2"),
        (Format::Spi1d, "Version 1\nFrom 0 1\nComponents 1\n{\n0\n1\n}\n", "test.lut:4", "no `Length` line"),
        (Format::Spi1d, "Version 1\nFrom 0 1\nLength 2\nComponents 1\nGamma 2\n", "test.lut:5", "found `Gamma 2`"),
        (Format::Cube, "LUT_3D_SIZE 2\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 nan\n0 1 1\n1 1 1\n", "test.lut:7", "not finite"),
        (Format::Cube, "LUT_3D_SIZE 2\n0.00000 0 0\n1.00000 0 0\n0.00000 1 0\n1.00000 1 0\n0.00000 0 1\n1.00000 0 1\n0.00000 1 1\n", "test.lut:8", "expected 8 entries"),
        (Format::Cube, "LUT_3D_SIZE 2\nDOMAIN_MAX 1 1\n", "test.lut:2", "DOMAIN_MAX"),
        (Format::Cube, "LUT_3D_SIZE 2\nGAMMA 2.2\n", "test.lut:2", "unknown keyword `GAMMA`"),
        (Format::Cube, "LUT_3D_SIZE 2\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 1\n0 1 x\n1 1 1\n", "test.lut:8", "`x` is not a number"),
        (Format::Spi3d, "SPILUT 1.0\n3 3\n2 2 2\n0 0 0 0 0 0\n0 0 0 1 1 1\n0 0 1 0 0 0\n0 1 0 0 0 0\n0 1 1 0 0 0\n1 0 0 0 0 0\n1 0 1 0 0 0\n1 1 0 0 0 0\n", "test.lut:5", "twice"),
        (Format::Csp, "CSPLUTV100\n3D\n\n2\n0 1\n0 1\n2\n0 1\n0\n", "test.lut:9", "expected 2 values"),
        (Format::Clf, "<ProcessList id=\"a\" compCLFversion=\"3\">\n<Log style=\"log2\"/>\n</ProcessList>", "test.lut:2", "<Log>"),
    ];
    for (format, text, location, message) in cases {
        let err = read_text(format, text).expect_err(text);
        assert!(
            err.contains(location) && err.contains(message),
            "{format:?}: `{err}` lacks `{location}` / `{message}`"
        );
    }
}

#[test]
fn windows_line_ends_and_a_byte_order_mark_are_accepted() {
    let text = "\u{feff}TITLE \"bom\"\r\nLUT_3D_SIZE 2\r\n0 0 0\r\n1 0 0\r\n0 1 0\r\n1 1 0\r\n0 0 1\r\n1 0 1\r\n0 1 1\r\n1 1 1\r\n";
    let lut = read_text(Format::Cube, text).expect("cube with BOM and CRLF");
    assert_eq!(
        (lut.title.as_deref(), lut.cube.at(1, 1, 0)),
        (Some("bom"), [1.0, 1.0, 0.0])
    );
}

#[test]
fn resolve_cube_with_a_shaper_reads_both_tables() {
    let text = "TITLE \"resolve\"\nLUT_1D_SIZE 3\nLUT_1D_INPUT_RANGE 0 2\nLUT_3D_SIZE 2\nLUT_3D_INPUT_RANGE 0 1\n\
                0 0 0\n0.25 0.25 0.25\n1 1 1\n\
                0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 1\n0 1 1\n1 1 1\n";
    let lut = read_text(Format::Cube, text).expect("resolve");
    let shaper = lut.shaper.as_ref().expect("shaper");
    assert_eq!(
        (shaper.size(), shaper.domain_max, lut.cube.domain_max),
        (3, [2.0; 3], [1.0; 3])
    );
    assert_eq!(lut.title.as_deref(), Some("resolve"));
    let sampler = lut_tools::Sampler::new(&lut, lut_tools::Interpolation::Trilinear);
    // 1.0 → shaper 0.25 → identity cube → 0.25.
    assert_eq!(sampler.sample([1.0, 2.0, 0.0]), [0.25, 1.0, 0.0]);
}

#[test]
fn one_dimensional_cube_becomes_a_shaper_with_an_exact_identity_cube() {
    let text = "LUT_1D_SIZE 2\nDOMAIN_MIN 0 0 0\nDOMAIN_MAX 2 2 2\n0 0 0\n0.5 1 2\n";
    let lut = read_text(Format::Cube, text).expect("1D");
    let out = lut_tools::Sampler::new(&lut, lut_tools::Interpolation::Tetrahedral)
        .sample([1.0, 1.0, 1.0]);
    assert_eq!(out, [0.25, 0.5, 1.0]);
}

#[test]
fn integer_3dl_scales_by_its_bit_depth_and_blue_is_fastest() {
    let mut text = String::from("0 1023\n");
    for r in 0..2 {
        for g in 0..2 {
            for b in 0..2 {
                text.push_str(&format!("{} {} {}\n", r * 4095, g * 4095, b * 2048));
            }
        }
    }
    let lut = read_text(Format::ThreeDl, &text).expect("3dl");
    assert_eq!(lut.cube.at(1, 0, 1), [1.0, 0.0, 2048.0 / 4095.0]);
}

#[test]
fn clf_at_ten_bits_and_with_a_range_reads_to_floats() {
    let text = r#"<?xml version="1.0"?>
<ProcessList id="t" compCLFversion="3.0">
  <Range inBitDepth="32f" outBitDepth="32f"><minInValue>0</minInValue><maxInValue>2</maxInValue><minOutValue>0</minOutValue><maxOutValue>1</maxOutValue></Range>
  <LUT3D interpolation="tetrahedral" inBitDepth="32f" outBitDepth="10i">
    <Array dim="2 2 2 3">
      0 0 0  0 0 1023  0 1023 0  0 1023 1023  1023 0 0  1023 0 1023  1023 1023 0  1023 1023 1023
    </Array>
  </LUT3D>
</ProcessList>"#;
    let lut = read_text(Format::Clf, text).expect("clf");
    assert_eq!(lut.cube.domain_max, [2.0; 3]);
    assert_eq!(lut.cube.at(1, 0, 1), [1.0, 0.0, 1.0]);
}

/// The lattice an artist grades elsewhere: integer image strips carry each coordinate as a
/// fraction of the domain (their codes hold 0–1), the rest carry the coordinate, and every one
/// reads back with the domain it was made for.
#[test]
fn grading_identity_holds_the_lattice_each_format_can_carry() {
    for (format, max, fraction) in [
        (Format::Png, 2.0f32, true),
        (Format::Tiff, 4.0, true),
        (Format::Hald, 1.0, true),
        (Format::Exr, 2.0, false),
        (Format::Cube, 2.0, false),
    ] {
        let size = if format == Format::Hald { 4 } else { 5 };
        let lut = format.grading_identity(size, max).expect("identity");
        let bytes = format.write(&lut, WriteOptions::default()).expect("write");
        let back = format.read(&bytes, "identity").expect("read");
        assert_eq!(back.cube.domain_max, [max; 3], "{format:?}");
        let top = if fraction { 1.0 } else { max };
        let half = (size - 1) / 2;
        let corner = back.cube.at(size - 1, half, 0);
        let want = [top, top * half as f32 / (size - 1) as f32, 0.0];
        for (got, want) in corner.iter().zip(want) {
            assert!(
                (got - want).abs() < 1e-4,
                "{format:?}: {corner:?}, want {want}"
            );
        }
    }
}

#[test]
fn zero_to_one_formats_refuse_the_talks_domain_and_say_which_can() {
    let lut = Lut::new(Cube::identity(3, [0.0; 3], [2.0; 3]).expect("identity"));
    for format in [Format::Spi3d, Format::ThreeDl] {
        let err = format
            .write(&lut, WriteOptions::default())
            .expect_err("0–2 domain")
            .to_string();
        assert!(err.contains("0–1") && err.contains(".cube"), "{err}");
    }
}

#[test]
fn integer_3dl_refuses_what_it_cannot_hold_unambiguously() {
    let dark = Lut::new(Cube::new(2, [0.0; 3], [1.0; 3], vec![[0.05; 3]; 8]).expect("cube"));
    let err = Format::ThreeDl
        .write(&dark, WriteOptions::default())
        .expect_err("dark")
        .to_string();
    assert!(
        err.contains("read back as 12-bit") && err.contains("no integer depth"),
        "{err}"
    );
    let hot = Lut::new(Cube::new(2, [0.0; 3], [1.0; 3], vec![[1.5; 3]; 8]).expect("cube"));
    let err = Format::ThreeDl
        .write(&hot, WriteOptions::default())
        .expect_err("above 1")
        .to_string();
    assert!(err.contains("0–1"), "{err}");
}

#[test]
fn non_uniform_csp_prelut_follows_the_cinespace_spline() {
    let text = "CSPLUTV100\n3D\n\n3\n0 0.25 1\n0 0.5 1\n3\n0 0.25 1\n0 0.5 1\n3\n0 0.25 1\n0 0.5 1\n\n2 2 2\n\
                0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 1\n0 1 1\n1 1 1\n";
    let lut = read_text(Format::Csp, text).expect("csp");
    let out = lut_tools::Sampler::new(&lut, lut_tools::Interpolation::Trilinear)
        .sample([0.125, 0.25, 0.625]);
    // The spline through (0, 0), (0.25, 0.5), (1, 1), as OpenColorIO evaluates it.
    for (got, want) in out.iter().zip([0.3125, 0.5, 0.8125]) {
        assert!((got - want).abs() < 1e-4, "{out:?}");
    }
}

#[test]
fn strips_lay_out_blue_tiles_with_red_across_and_green_down() {
    let n = 3;
    let data = (0..n * n * n)
        .map(|i| [(i % n) as f32, (i / n % n) as f32, (i / (n * n)) as f32])
        .collect();
    let lut = Lut::new(Cube::new(n, [0.0; 3], [2.0; 3], data).expect("cube"));
    let bytes = Format::Exr
        .write(&lut, WriteOptions::default())
        .expect("exr");
    let back = Format::Exr.read(&bytes, "strip.exr").expect("read");
    assert_eq!(back.cube.data(), lut.cube.data());
    assert_eq!(back.cube.domain_max, [2.0; 3]);
}

/// Hald pixel i is lattice entry i (red fastest, then green, then blue), so every layout reads
/// back to the same cube: a strip of the same entries differs from the Hald only in where
/// pixels sit.
#[test]
fn hald_scanline_order_is_the_lattice_order() {
    let n = 4;
    let code = |i: usize| (i as f32 * 1000.0).round() / 65535.0;
    let data = (0..n * n * n)
        .map(|i| [code(i % n), code(i / n % n + 4), code(i / (n * n) + 8)])
        .collect();
    let lut = Lut::new(Cube::new(n, [0.0; 3], [1.0; 3], data).expect("cube"));
    let hald = Format::Hald
        .write(&lut, WriteOptions::default())
        .expect("hald");
    // Read as a Hald under both names; the strip of the same LUT reads to the same cube.
    for format in [Format::Hald, Format::Png] {
        assert_eq!(
            format.read(&hald, "x.png").expect("read").cube.data(),
            lut.cube.data()
        );
    }
    let strip = Format::Png
        .write(&lut, WriteOptions::default())
        .expect("strip");
    assert_ne!(strip, hald);
    let from_strip = Format::Png.read(&strip, "s.png").expect("strip");
    assert_eq!(from_strip.cube.data(), lut.cube.data());
    // A strip handed to the Hald reader is refused by its shape.
    let e = Format::Hald
        .read(&strip, "s.png")
        .expect_err("strip")
        .to_string();
    assert!(e.contains("16×4"), "{e}");
}

#[test]
fn sniffing_finds_every_format() {
    // Size 4: the smallest a Hald CLUT holds (level 2). `.spi1d` holds only 1D LUTs.
    let lut = Lut::new(Cube::identity(4, [0.0; 3], [1.0; 3]).expect("identity"));
    let curve = Lut::one_dimensional(
        Shaper::new([0.0; 3], [1.0; 3], vec![[0.0; 3], [1.0; 3]]).expect("shaper"),
    )
    .expect("1D");
    for format in Format::ALL {
        let lut = if format == Format::Spi1d {
            &curve
        } else {
            &lut
        };
        let bytes = if format == Format::Discreet {
            discreet_sample().into_bytes()
        } else {
            format.write(lut, WriteOptions::default()).expect("write")
        };
        // `.itx` is a subset of `.cube`'s grammar, and reads the same through it.
        let expected = if format == Format::Itx {
            Format::Cube
        } else {
            format
        };
        assert_eq!(Format::sniff(&bytes), Some(expected), "{format:?}");
    }
}

/// Text whose first characters are not ASCII is no panic (a byte-order mark across the end of
/// `LUT:` once was, found by `cargo fuzz`), and a 4 KB head cut inside a character still sniffs.
#[test]
fn sniffing_survives_characters_that_are_not_ascii() {
    for text in ["Ve\u{feff}k", "lu\u{feff}", "\u{feff}", "é", "LUT\u{e9}"] {
        assert_eq!(Format::sniff(text.as_bytes()), None, "{text:?}");
        assert!(
            Format::Houdini.read(text.as_bytes(), "x.lut").is_err(),
            "{text:?}"
        );
    }
    let mut long = String::from("CSPLUTV100\n3D\n#");
    while long.len() < 4095 {
        long.push('x');
    }
    long.push('é'); // bytes 4095 and 4096: the head ends inside it
    assert_eq!(long.len(), 4097);
    assert_eq!(Format::sniff(long.as_bytes()), Some(Format::Csp));
}

/// An EXR whose chunks the file does not hold is refused from its offset table, before the
/// exr crate sizes a buffer by a chunk's declared length (a fuzzed one asked for 1 GiB).
#[test]
fn exr_chunks_past_the_end_of_the_file_are_refused() {
    let lut = Lut::new(Cube::identity(5, [0.0; 3], [2.0; 3]).expect("identity"));
    let bytes = Format::Exr
        .write(&lut, WriteOptions::default())
        .expect("write");
    assert!(Format::Exr.read(&bytes, "whole.exr").is_ok());
    let e = Format::Exr
        .read(&bytes[..bytes.len() - 9], "cut.exr")
        .expect_err("truncated")
        .to_string();
    assert!(
        e.contains("cut.exr") && e.contains("truncated") && e.contains("chunk"),
        "{e}"
    );
    let huge = include_bytes!("fuzz-regressions/exr-oom-tiled-chunk-declares-1-gib");
    let e = Format::Exr
        .read(huge, "huge.exr")
        .expect_err("lying chunk")
        .to_string();
    assert!(
        e.contains("declares") && e.contains("more than the file holds"),
        "{e}"
    );
}

/// A PNG header that declares more rows than its bytes can decode to (deflate expands at most
/// 1032-fold) is refused from the header, before the rows are allocated.
#[test]
fn png_headers_that_declare_more_than_the_file_holds_are_refused() {
    let cases: [(Format, &[u8]); 3] = [
        (
            Format::Hald,
            include_bytes!("fuzz-regressions/hald-nasty-4096-square-truncated-idat"),
        ),
        (
            Format::Png,
            include_bytes!("fuzz-regressions/png-nasty-4096-square-truncated-idat"),
        ),
        (
            Format::Png,
            include_bytes!("fuzz-regressions/png-nasty-65536x256-truncated-idat"),
        ),
    ];
    for (format, bytes) in cases {
        let e = format
            .read(bytes, "lying.png")
            .expect_err("lying header")
            .to_string();
        assert!(e.contains("lying.png") && e.contains("can hold"), "{e}");
    }
}

#[test]
fn houdini_1d_luts_read_and_write_as_1d_luts() {
    let curve = |c: usize| -> Vec<f32> {
        (0..17)
            .map(|i| (i as f32 / 16.0).powf(0.5 + c as f32 * 0.3))
            .collect()
    };
    let three: Vec<[f32; 3]> = (0..17)
        .map(|i| [curve(0)[i], curve(1)[i], curve(2)[i]])
        .collect();
    let one: Vec<[f32; 3]> = curve(1).into_iter().map(|v| [v; 3]).collect();
    for (table, kind, section) in [(three, "RGB", "R {"), (one, "C", "RGB {")] {
        let lut =
            Lut::one_dimensional(Shaper::new([0.0; 3], [2.0; 3], table.clone()).expect("shaper"))
                .expect("1D LUT");
        let text = String::from_utf8(
            Format::Houdini
                .write(&lut, WriteOptions::default())
                .expect("write"),
        )
        .expect("utf-8");
        assert!(
            text.contains(&format!("Type\t\t{kind}\n")) && text.contains(section),
            "{text}"
        );
        let back = Format::Houdini
            .read(text.as_bytes(), "mem")
            .expect("read back");
        let shaper = back.as_one_dimensional().expect("a 1D LUT");
        assert_eq!(shaper.data(), &table[..], "{kind}");
        assert_eq!((shaper.domain_min, shaper.domain_max), ([0.0; 3], [2.0; 3]));
    }
    let head =
        "Version 1\nFormat any\nType C\nFrom 0 1\nTo 0 1\nBlack 0\nWhite 1\nLength 3\nLUT:\n";
    let padding = "# a comment long enough for the allocation guard\n";
    for (body, location, says) in [
        ("RGB {\n0\n0.5\n}\n", "test.lut:13", "holds 2 entries"),
        ("R {\n0\n0.5\n1\n}\n", "test.lut:10", "expected `RGB {`"),
        (
            "RGB {\n0\n0.5\n1\n0\n}\n",
            "test.lut:14",
            "more than the 3 entries",
        ),
        (
            "RGB {\n0\n0.5\n1\n}\nG {\n}\n",
            "test.lut:15",
            "after the last section",
        ),
    ] {
        let err = read_text(Format::Houdini, &format!("{head}{body}{padding}")).expect_err(body);
        assert!(
            err.contains(location) && err.contains(says),
            "{body:?}: {err}"
        );
    }
}

#[test]
fn a_lut_file_is_houdini_or_discreet_by_its_content() {
    let houdini = Format::Houdini
        .write(
            &Lut::new(Cube::identity(2, [0.0; 3], [1.0; 3]).expect("identity")),
            WriteOptions::default(),
        )
        .expect("write");
    let discreet = discreet_sample().into_bytes();
    assert_eq!(Format::Houdini.of_content(&houdini), Format::Houdini);
    assert_eq!(Format::Houdini.of_content(&discreet), Format::Discreet);
    let lut = Format::Houdini
        .read(&discreet, "grade.lut")
        .expect("read as Discreet");
    let shaper = lut.as_one_dimensional().expect("a 1D LUT");
    assert_eq!(shaper.data()[4095], [1365.0 / 4095.0, 2730.0 / 4095.0, 1.0]);
    let err = Format::Discreet
        .write(&lut, WriteOptions::default())
        .expect_err("read only");
    assert!(err.to_string().contains("does not write"), "{err}");
}

/// `image` as a TIFF, as another tool writes one.
fn tiff_of(image: image::DynamicImage) -> Vec<u8> {
    let mut bytes = std::io::Cursor::new(Vec::new());
    image
        .write_to(&mut bytes, image::ImageFormat::Tiff)
        .expect("tiff");
    bytes.into_inner()
}

/// TIFF strips: the domain survives in the image description; 8-bit, 16-bit and float strips
/// as editors save them read back; what is not a strip is refused by name.
#[test]
fn tiff_strips_keep_the_domain_and_read_what_editors_save() {
    let n = 5;
    let code = |i: usize| (i as f32 * 523.0 % 65536.0).round() / 65535.0;
    let data: Vec<[f32; 3]> = (0..n * n * n)
        .map(|i| [code(i), code(i + 7), code(3 * i)])
        .collect();
    for max in [1.0, 2.0] {
        let lut = Lut::new(Cube::new(n, [0.0; 3], [max; 3], data.clone()).expect("cube"));
        let bytes = Format::Tiff
            .write(&lut, WriteOptions::default())
            .expect("write");
        assert_eq!(Format::sniff(&bytes), Some(Format::Tiff));
        let back = Format::Tiff.read(&bytes, "s.tif").expect("read");
        assert_eq!(
            (back.cube.domain_min, back.cube.domain_max),
            ([0.0; 3], [max; 3])
        );
        assert_eq!(
            back.cube.data(),
            lut.cube.data(),
            "16-bit codes read back exactly"
        );
        // The same strip as a PNG: the same cube.
        let png = Format::Png
            .write(&lut, WriteOptions::default())
            .expect("png");
        assert_eq!(
            Format::Png.read(&png, "s.png").expect("png").cube.data(),
            back.cube.data()
        );
    }
    // Strip pixel (x, y) is lattice entry (x mod N, y, x div N), as in every strip.
    let (w, h) = ((n * n) as u32, n as u32);
    let value = |x: u32, y: u32, c: u32| (x * 31 + y * 7 + c) as f32 / 1000.0 - 0.25;
    let float =
        image::Rgb32FImage::from_fn(w, h, |x, y| image::Rgb([0, 1, 2].map(|c| value(x, y, c))));
    let back = Format::Tiff
        .read(
            &tiff_of(image::DynamicImage::ImageRgb32F(float)),
            "nuke.tif",
        )
        .expect("float strip");
    assert_eq!(
        back.cube.domain_max, [2.0; 3],
        "no description: the 0–2 default"
    );
    for (x, y) in [(0, 0), (7, 3), (24, 4)] {
        let (r, g, b) = (x as usize % n, y as usize, x as usize / n);
        assert_eq!(
            back.cube.at(r, g, b),
            [0, 1, 2].map(|c| value(x, y, c)),
            "({x}, {y})"
        );
    }
    let rgba8 = image::RgbaImage::from_fn(w, h, |x, y| image::Rgba([x as u8, y as u8, 9, 128]));
    let back = Format::Tiff
        .read(&tiff_of(image::DynamicImage::ImageRgba8(rgba8)), "ps.tif")
        .expect("8-bit RGBA strip");
    assert_eq!(
        back.cube.at(3, 2, 4),
        [23.0 / 255.0, 2.0 / 255.0, 9.0 / 255.0]
    );

    let refused = |image: image::DynamicImage, name: &str| {
        let e = Format::Tiff
            .read(&tiff_of(image), name)
            .expect_err(name)
            .to_string();
        assert!(e.contains(name), "{e}");
        e
    };
    let grey = refused(
        image::DynamicImage::ImageLuma16(image::ImageBuffer::new(w, h)),
        "grey.tif",
    );
    assert!(grey.contains("RGB or RGBA"), "{grey}");
    let shape = refused(
        image::DynamicImage::ImageRgb16(image::ImageBuffer::new(w, h + 1)),
        "tall.tif",
    );
    assert!(shape.contains("N·N × N"), "{shape}");
}

/// TIFF headers that declare more pixels than the file can hold are refused before the pixels
/// are allocated (see `fuzz_regressions.rs` for the allocation bound).
#[test]
fn tiff_headers_that_declare_more_than_the_file_holds_are_refused() {
    let cases: [(&str, &[u8]); 3] = [
        (
            "can hold",
            include_bytes!("fuzz-regressions/tiff-nasty-65536x256-header-only"),
        ),
        (
            "can hold",
            include_bytes!("fuzz-regressions/tiff-nasty-65536x256-deflate-tiny"),
        ),
        (
            "N·N × N",
            include_bytes!("fuzz-regressions/tiff-nasty-huge-not-a-strip"),
        ),
    ];
    for (why, bytes) in cases {
        let e = Format::Tiff
            .read(bytes, "lying.tif")
            .expect_err("lying header")
            .to_string();
        assert!(e.contains("lying.tif") && e.contains(why), "{e}");
    }
}

// Read limits: a lattice size over `ReadLimits::max_cube_size` is refused from the header.

fn limited(max_cube_size: usize) -> lut_tools::formats::ReadLimits {
    lut_tools::formats::ReadLimits { max_cube_size }
}

/// The refusal a lattice of `size` over `max` must get: invalid (422 from the server), naming
/// the size and the limit and no CLI flag, since the message reaches HTTP bodies.
fn assert_over_the_limit(result: lut_tools::Result<Lut>, size: usize, max: usize) -> Option<usize> {
    let e = result.expect_err("over the limit");
    let line = e.line();
    let lut_tools::Error::Parse { kind, message, .. } = e else {
        panic!("expected a parse error, got {e}");
    };
    assert_eq!(kind, lut_tools::ParseKind::Invalid, "{message}");
    assert_eq!(
        message,
        format!("lattice size {size} is over the limit of {max}")
    );
    line
}

/// A level-16 Hald CLUT (4096×4096, a 256³ lattice) of one grey, as small as such files get:
/// 8-bit, streamed a row at a time so that the test itself holds no image.
fn level_16_hald_png() -> Vec<u8> {
    use std::io::Write;
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, 4096, 4096);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Best);
    let mut writer = encoder.write_header().expect("header");
    let mut stream = writer.stream_writer().expect("stream");
    let row = vec![128u8; 4096 * 3];
    for _ in 0..4096 {
        stream.write_all(&row).expect("row");
    }
    stream.finish().expect("finish");
    drop(writer);
    out
}

#[test]
fn a_hald_png_over_the_limit_is_refused_from_its_header() {
    let bytes = level_16_hald_png();
    assert!(bytes.len() < 100_000, "{} bytes", bytes.len());
    assert_eq!(Format::sniff(&bytes), Some(Format::Hald));
    // Under any `.png` name too: a square PNG is read as a Hald CLUT.
    for format in [Format::Hald, Format::Png] {
        let line = assert_over_the_limit(
            format.read_limited(&bytes, "h.png", &limited(129)),
            256,
            129,
        );
        assert_eq!(line, None);
    }
    // The pixel data is never decoded: with it damaged the refusal is the same.
    let mut damaged = bytes.clone();
    let middle = damaged.len() / 2;
    damaged[middle..middle + 64].fill(0xA5);
    assert_over_the_limit(
        Format::Hald.read_limited(&damaged, "h.png", &limited(129)),
        256,
        129,
    );
}

#[test]
fn a_hald_png_within_the_limit_reads() {
    let lut = Lut::new(Cube::identity(36, [0.0; 3], [1.0; 3]).expect("identity"));
    let bytes = Format::Hald
        .write(&lut, WriteOptions::default())
        .expect("level 6");
    for max in [129, 36] {
        let back = Format::Hald
            .read_limited(&bytes, "h.png", &limited(max))
            .expect("within the limit");
        assert_eq!(back.cube.size(), 36);
    }
    assert_over_the_limit(
        Format::Hald.read_limited(&bytes, "h.png", &limited(35)),
        36,
        35,
    );
}

#[test]
fn a_cube_header_over_the_limit_is_refused_at_its_line() {
    // Nothing follows the size: the limit must come before the check that entries fit.
    let text = "TITLE \"big\"\nLUT_3D_SIZE 200\n0 0 0\n";
    let line = assert_over_the_limit(
        Format::Cube.read_limited(text.as_bytes(), "big.cube", &limited(129)),
        200,
        129,
    );
    assert_eq!(line, Some(2));
    let unlimited = Format::Cube
        .read(text.as_bytes(), "big.cube")
        .expect_err("too few entries")
        .to_string();
    assert!(
        unlimited.contains("declares 8000000 entries"),
        "{unlimited}"
    );

    let lut = Lut::new(Cube::identity(33, [0.0; 3], [1.0; 3]).expect("identity"));
    let cube = Format::Cube
        .write(&lut, WriteOptions::default())
        .expect("write");
    let back = Format::Cube
        .read_limited(&cube, "a.cube", &limited(129))
        .expect("33³ is within 129");
    assert_eq!(back, Format::Cube.read(&cube, "a.cube").expect("read"));
}

#[test]
fn image_strips_over_the_limit_are_refused_before_their_pixels_are_read() {
    let lut = Lut::new(Cube::identity(33, [0.0; 3], [1.0; 3]).expect("identity"));
    for format in [Format::Exr, Format::Png, Format::Tiff] {
        let bytes = format.write(&lut, WriteOptions::default()).expect("write");
        let line = assert_over_the_limit(format.read_limited(&bytes, "s", &limited(17)), 33, 17);
        assert_eq!(line, None, "{format:?}");
        let back = format
            .read_limited(&bytes, "s", &limited(33))
            .expect("at the limit");
        assert_eq!(back.cube.size(), 33, "{format:?}");
    }
    // An EXR cut after its header and offset table, and a PNG cut inside its pixel data, get
    // the same refusal: nothing past the header was looked at.
    let exr = Format::Exr
        .write(&lut, WriteOptions::default())
        .expect("exr");
    let png = Format::Png
        .write(&lut, WriteOptions::default())
        .expect("png");
    let idat = png.windows(4).position(|w| w == b"IDAT").expect("IDAT");
    for (format, cut) in [
        (Format::Exr, &exr[..exr.len() / 4]),
        (Format::Png, &png[..idat + 64]),
    ] {
        assert!(format.read(cut, "cut").is_err(), "{format:?} is cut short");
        assert_over_the_limit(format.read_limited(cut, "cut", &limited(17)), 33, 17);
    }
}

/// Every reader of a 3D format checks the limit from its header, and a text format names the
/// line the size is on (a check after parsing would name none).
#[test]
fn every_format_refuses_a_lattice_over_the_limit() {
    let lut = Lut::new(Cube::identity(33, [0.0; 3], [1.0; 3]).expect("identity"));
    let hald = Lut::new(Cube::identity(36, [0.0; 3], [1.0; 3]).expect("identity"));
    let images = [Format::Exr, Format::Png, Format::Tiff, Format::Hald];
    let mut tried = 0;
    for format in Format::ALL {
        if matches!(format, Format::Spi1d | Format::Discreet) {
            continue; // 1D only: their lattice is the exact 2³ identity.
        }
        let source = if format == Format::Hald { &hald } else { &lut };
        let n = source.cube.size();
        let bytes = format
            .write(source, WriteOptions::default())
            .expect("write");
        let line = assert_over_the_limit(format.read_limited(&bytes, "f", &limited(17)), n, 17);
        assert_eq!(
            line.is_some(),
            !images.contains(&format),
            "{format:?}: line {line:?}"
        );
        format
            .read_limited(&bytes, "f", &limited(n))
            .unwrap_or_else(|e| panic!("{format:?} at the limit: {e}"));
        tried += 1;
    }
    assert_eq!(tried, Format::ALL.len() - 2);
    // A 1D LUT stays readable under any limit a lattice can meet.
    let one_d = Lut::one_dimensional(
        Shaper::new([0.0; 3], [1.0; 3], vec![[0.0; 3], [1.0; 3]]).expect("1D"),
    )
    .expect("1D LUT");
    let spi1d = Format::Spi1d
        .write(&one_d, WriteOptions::default())
        .expect("spi1d");
    assert!(Format::Spi1d.read_limited(&spi1d, "c", &limited(2)).is_ok());
}
