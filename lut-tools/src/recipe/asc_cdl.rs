//! ASC CDL files (`.cc`, `.ccc`, `.cdl`: the XML an on-set grading tool such as Livegrade or a
//! LUT box exports) as recipes: a `cdl` op on linear input, over 0–1, with linear output, which
//! is what OpenColorIO's `FileTransform` applies for such a file (its no-clamp style).
//!
//! A `.cc` holds one `ColorCorrection`; a `.ccc` (`ColorCorrectionCollection`) and a `.cdl`
//! (`ColorDecisionList`, one per `ColorDecision`) hold several, picked by `id` (the first when
//! none is asked for). A missing `SOPNode` or `SatNode` is the identity.

use roxmltree::{Document, Node};

use super::{Domain, Input, LatticeSpacing, Op, Output, Recipe};
use crate::error::{ParseError, Result};
use crate::xml::{check_depth, line_of};

/// The element's three (or, for `Saturation`, one) numbers, each passing `ok` (the rule in
/// words: `rule`).
fn numbers<const N: usize>(
    node: Option<Node>,
    name: &str,
    doc: &Document,
    (ok, rule): (fn(f64) -> bool, &str),
) -> Result<Option<[f64; N]>, ParseError> {
    let Some(child) = node.and_then(|n| n.children().find(|c| c.tag_name().name() == name)) else {
        return Ok(None);
    };
    let line = line_of(doc, child);
    let text = child.text().unwrap_or("").trim();
    let values: Vec<f64> = text
        .split_ascii_whitespace()
        .map(|t| match t.parse::<f64>() {
            Ok(v) if v.is_finite() && ok(v) => Ok(v),
            Ok(v) if v.is_finite() => Err(ParseError::invalid_at(
                line,
                format!("<{name}>: {t} is not {rule}"),
            )),
            _ => Err(ParseError::at(
                line,
                format!("<{name}>: `{t}` is not a finite number"),
            )),
        })
        .collect::<Result<_, _>>()?;
    values.try_into().map(Some).map_err(|v: Vec<f64>| {
        ParseError::at(line, format!("<{name}> holds {} numbers, not {N}", v.len()))
    })
}

/// The CDL with `id` (the first when `None`) as a recipe over `[0, 1]`.
pub fn read(text: &str, id: Option<&str>) -> Result<Recipe, ParseError> {
    check_depth(text)?;
    let doc = Document::parse(text)
        .map_err(|e| ParseError::at(e.pos().row as usize, format!("not well-formed XML: {e}")))?;
    let root = doc.root_element();
    let root_name = root.tag_name().name();
    if ![
        "ColorCorrection",
        "ColorCorrectionCollection",
        "ColorDecisionList",
    ]
    .contains(&root_name)
    {
        return Err(ParseError::at(
            line_of(&doc, root),
            format!("the root element is <{root_name}>, not <ColorCorrection>, <ColorCorrectionCollection> or <ColorDecisionList>"),
        ));
    }
    let corrections: Vec<Node> = root
        .descendants()
        .filter(|n| n.tag_name().name() == "ColorCorrection")
        .collect();
    let ids: Vec<&str> = corrections
        .iter()
        .map(|c| c.attribute("id").unwrap_or(""))
        .collect();
    let chosen = match id {
        None => corrections.first(),
        Some(want) => corrections.iter().find(|c| c.attribute("id") == Some(want)),
    };
    let Some(cc) = chosen else {
        let message = match id {
            None => "no <ColorCorrection> in the file".to_string(),
            Some(want) => format!(
                "no <ColorCorrection id=\"{want}\">; the file holds ids: {}",
                ids.join(", ")
            ),
        };
        return Err(ParseError::invalid_whole(message));
    };
    let sop = cc.children().find(|c| c.tag_name().name() == "SOPNode");
    let sat = cc.children().find(|c| c.tag_name().name() == "SatNode");
    let (any, at_least_0, over_0): (fn(f64) -> bool, _, _) = (|_| true, |v| v >= 0.0, |v| v > 0.0);
    let slope = numbers::<3>(sop, "Slope", &doc, (at_least_0, ">= 0"))?.unwrap_or([1.0; 3]);
    let offset = numbers::<3>(sop, "Offset", &doc, (any, "finite"))?.unwrap_or([0.0; 3]);
    let power = numbers::<3>(sop, "Power", &doc, (over_0, "> 0"))?.unwrap_or([1.0; 3]);
    let saturation =
        numbers::<1>(sat, "Saturation", &doc, (at_least_0, ">= 0"))?.map_or(1.0, |[s]| s);
    Ok(Recipe {
        input: Input::Linear,
        domain: Domain {
            shaper: LatticeSpacing::Srgb,
            max: 1.0,
            ..Domain::default()
        },
        ops: vec![Op::Cdl {
            slope,
            offset,
            power,
            saturation,
        }],
        output: Output::Linear,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const CCC: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<ColorCorrectionCollection xmlns="urn:ASC:CDL:v1.01">
  <ColorCorrection id="a">
    <SOPNode><Slope>1.1 1 0.9</Slope><Offset>0.01 0 -0.01</Offset><Power>1 1.1 0.95</Power></SOPNode>
  </ColorCorrection>
  <ColorCorrection id="b">
    <SatNode><Saturation>0.8</Saturation></SatNode>
  </ColorCorrection>
</ColorCorrectionCollection>"#;

    #[test]
    fn picks_the_first_correction_or_the_one_named() {
        let Op::Cdl {
            slope, saturation, ..
        } = read(CCC, None).expect("first").ops[0]
        else {
            panic!("not a cdl op");
        };
        assert_eq!((slope, saturation), ([1.1, 1.0, 0.9], 1.0));
        let Op::Cdl {
            slope,
            power,
            saturation,
            ..
        } = read(CCC, Some("b")).expect("b").ops[0]
        else {
            panic!("not a cdl op");
        };
        assert_eq!((slope, power, saturation), ([1.0; 3], [1.0; 3], 0.8));
        let e = read(CCC, Some("c")).expect_err("no c").message;
        assert!(e.contains("id=\"c\"") && e.contains("a, b"), "{e}");
    }

    #[test]
    fn malformed_numbers_name_the_line() {
        let text = "<ColorCorrection id=\"x\">\n<SOPNode>\n<Slope>1 1</Slope>\n</SOPNode>\n</ColorCorrection>";
        let e = read(text, None).expect_err("two numbers");
        assert_eq!(e.line, Some(3));
        assert!(e.message.contains("2 numbers, not 3"), "{}", e.message);
        let e = read("<ProcessList/>", None).expect_err("not a CDL").message;
        assert!(e.contains("<ProcessList>"), "{e}");
    }
}
