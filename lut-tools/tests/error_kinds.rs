//! Every read error says whether the input is malformed or well-formed but invalid; the server
//! turns these into 400 and 422.

use lut_tools::formats::Format;
use lut_tools::{Error, ParseKind, Recipe};

fn kind_of(result: Result<impl std::fmt::Debug, Error>) -> (ParseKind, String) {
    match result.expect_err("input should be refused") {
        e @ Error::Parse { kind, .. } => (kind, e.to_string()),
        other => panic!("expected a parse error, got {other}"),
    }
}

#[test]
fn lut_files_are_malformed_or_invalid() {
    use ParseKind::{Invalid, Malformed};
    let cube_2 = "LUT_3D_SIZE 2\n";
    let entries = "0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 0 1\n1 0 1\n0 1 1\n";
    let cases: [(Format, String, ParseKind); 9] = [
        (Format::Cube, format!("{cube_2}{entries}1 1 x\n"), Malformed),
        (Format::Cube, "LUT_3D_SIZE two\n".into(), Malformed),
        (Format::Cube, format!("{cube_2}{entries}1 1 nan\n"), Invalid),
        (Format::Cube, format!("{cube_2}{entries}"), Invalid),
        (
            Format::Cube,
            format!("{cube_2}{entries}1 1 1\n1 1 1\n"),
            Invalid,
        ),
        (Format::Cube, "LUT_3D_SIZE 100000\n0 0 0\n".into(), Invalid),
        (
            Format::Cube,
            format!("DOMAIN_MIN 1 1 1\nDOMAIN_MAX 0 0 0\n{cube_2}{entries}1 1 1\n"),
            Invalid,
        ),
        (
            Format::Spi3d,
            "SPILUT 1.0\n3 3\n2 2 2\n0 0 0 0 0 0\n".into(),
            Invalid,
        ),
        (Format::Clf, "<ProcessList".into(), Malformed),
    ];
    for (format, text, expected) in cases {
        let (kind, message) = kind_of(format.read(text.as_bytes(), "t"));
        assert_eq!(kind, expected, "{format:?} {text:?}: {message}");
    }
    let (kind, _) = kind_of(Format::Cube.read(b"\xff\xfe\xfd", "t"));
    assert_eq!(kind, Malformed, "bytes that are not UTF-8");
}

#[test]
fn recipes_are_malformed_or_invalid() {
    let cases = [
        ("{", ParseKind::Malformed),
        ("not json", ParseKind::Malformed),
        (r#"{"ops": [{"op": "sharpen"}]}"#, ParseKind::Invalid),
        (
            r#"{"ops": [{"op": "exposure", "stops": "one"}]}"#,
            ParseKind::Invalid,
        ),
        (r#"{"ops": [], "colour": 1}"#, ParseKind::Invalid),
    ];
    for (text, expected) in cases {
        let (kind, message) = kind_of(Recipe::from_json(text, "r.json"));
        assert_eq!(kind, expected, "{text}: {message}");
    }
}

/// `nan`, `inf`, `-inf` and numbers that overflow f32 (`1e999`) are refused as invalid by every
/// text format with decimal entries, with "not finite" and the line they are on. Each file is
/// what Kiln writes, with the last number of one line replaced.
#[test]
fn non_finite_numbers_are_invalid_and_name_their_line() {
    use lut_tools::formats::{ThreeDlDepth, WriteOptions};
    use lut_tools::{Cube, Lut, Shaper};

    let cube = Lut::new(Cube::identity(3, [0.0; 3], [1.0; 3]).expect("identity"));
    let curve = vec![[0.0; 3], [0.25; 3], [1.0; 3]];
    let one_d = Lut::one_dimensional(Shaper::new([0.0; 3], [1.0; 3], curve.clone()).expect("1D"))
        .expect("1D LUT");
    let mut shaped = Lut::new(Cube::identity(3, [0.0; 3], [1.0; 3]).expect("identity"));
    shaped.shaper = Some(Shaper::new([0.0; 3], [2.0; 3], curve).expect("shaper"));
    let float_3dl = WriteOptions {
        threedl_depth: ThreeDlDepth::Float,
        ..WriteOptions::default()
    };
    let is_number = |t: &str| t.parse::<f32>().is_ok();
    // The 0-based line to damage: the last with a number, or `skip` lines after the first that
    // starts with `start` (a header value, or the first 1D entry of a Resolve `.cube`).
    let pick = |text: &str, after: Option<(&str, usize)>| match after {
        None => {
            let lines: Vec<&str> = text.lines().collect();
            lines
                .iter()
                .rposition(|l| l.split_ascii_whitespace().any(is_number))
                .expect("a line with numbers")
        }
        Some((start, skip)) => {
            text.lines()
                .position(|l| l.starts_with(start))
                .expect("the line")
                + skip
        }
    };
    let plain = WriteOptions::default();
    let cases = [
        (Format::Cube, &cube, plain, None),
        (Format::Cube, &cube, plain, Some(("DOMAIN_MAX", 0))),
        (
            Format::Cube,
            &shaped,
            plain,
            Some(("LUT_3D_INPUT_RANGE", 1)),
        ),
        (Format::Itx, &cube, plain, None),
        (Format::Spi3d, &cube, plain, None),
        (Format::Spi1d, &one_d, plain, None),
        (Format::ThreeDl, &cube, float_3dl, None),
        (Format::Houdini, &shaped, plain, None),
        (Format::Truelight, &cube, plain, None),
        (Format::NukeVf, &cube, plain, None),
        (Format::Csp, &shaped, plain, None),
        (Format::Clf, &shaped, plain, None),
    ];
    for (format, lut, options, after) in cases {
        let text = String::from_utf8(format.write(lut, options).expect("write")).expect("text");
        let target = pick(&text, after);
        for bad in ["nan", "inf", "-inf", "1e999", "-1e999"] {
            let mut lines: Vec<String> = text.lines().map(String::from).collect();
            let mut tokens: Vec<&str> = lines[target].split_ascii_whitespace().collect();
            let at = tokens.iter().rposition(|t| is_number(t)).expect("a number");
            tokens[at] = bad;
            lines[target] = tokens.join(" ");
            let damaged = lines.join("\n") + "\n";
            let e = format
                .read(damaged.as_bytes(), "t")
                .expect_err("a non-finite number");
            let line = e.line();
            let (kind, message) = kind_of(Err::<(), _>(e));
            let case = format!("{format:?}, `{bad}` on line {}: {message}", target + 1);
            assert_eq!(kind, ParseKind::Invalid, "{case}");
            assert!(message.contains("not finite"), "{case}");
            assert_eq!(line, Some(target + 1), "{case}");
        }
    }
}
