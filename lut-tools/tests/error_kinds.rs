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
