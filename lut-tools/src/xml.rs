//! XML helpers shared by the XML readers (CLF, ASC CDL, `.look`): a nesting guard run before
//! parsing, and element line numbers for errors.

use crate::error::ParseError;

/// The 1-based line an XML element starts on (CLF, CDL and `.look` errors name it).
pub fn line_of(doc: &roxmltree::Document, node: roxmltree::Node) -> usize {
    doc.text_pos_at(node.range().start).row as usize
}

/// Deepest element nesting accepted. A CLF file needs three levels; the XML parser recurses once
/// per level, so a hostile file nested 100 000 deep would overflow the stack.
const MAX_XML_DEPTH: usize = 64;

/// The element nesting depth of `text`, or the line where it first exceeds `MAX_XML_DEPTH`.
/// Quoted attribute values, comments, CDATA and processing instructions are skipped, so markup
/// inside them cannot hide nesting.
pub fn check_depth(text: &str) -> Result<(), ParseError> {
    let b = text.as_bytes();
    let skip_to = |from: usize, end: &[u8]| {
        b[from..]
            .windows(end.len())
            .position(|w| w == end)
            .map_or(b.len(), |p| from + p + end.len())
    };
    let (mut i, mut depth) = (0, 0usize);
    while i < b.len() {
        if b[i] != b'<' {
            i += 1;
            continue;
        }
        let rest = &b[i..];
        if rest.starts_with(b"<!--") {
            i = skip_to(i + 4, b"-->");
        } else if rest.starts_with(b"<![CDATA[") {
            i = skip_to(i + 9, b"]]>");
        } else if rest.starts_with(b"<?") {
            i = skip_to(i + 2, b"?>");
        } else if rest.starts_with(b"</") {
            depth = depth.saturating_sub(1);
            i = skip_to(i + 2, b">");
        } else {
            // An opening tag: find its end outside quotes; `/>` closes it at once.
            let mut j = i + 1;
            let mut quote = None;
            while j < b.len() {
                match (quote, b[j]) {
                    (None, q @ (b'"' | b'\'')) => quote = Some(q),
                    (Some(q), c) if c == q => quote = None,
                    (None, b'>') => break,
                    _ => {}
                }
                j += 1;
            }
            if b.get(j.wrapping_sub(1)) != Some(&b'/') {
                depth += 1;
                if depth > MAX_XML_DEPTH {
                    let line = text[..i].bytes().filter(|c| *c == b'\n').count() + 1;
                    return Err(ParseError::at(
                        line,
                        format!("XML nested deeper than {MAX_XML_DEPTH} elements"),
                    ));
                }
            }
            i = j + 1;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quotes_comments_and_empty_elements_do_not_fool_the_depth_count() {
        let sneaky = format!("<ProcessList>{}</ProcessList>", "<a x=\"/>\">".repeat(1000));
        assert!(check_depth(&sneaky).is_err());
        let commented = format!("<ProcessList><!-- {} --></ProcessList>", "<a>".repeat(1000));
        assert!(check_depth(&commented).is_ok());
        let flat = format!("<ProcessList>{}</ProcessList>", "<Info/>".repeat(1000));
        assert!(check_depth(&flat).is_ok());
    }
}
