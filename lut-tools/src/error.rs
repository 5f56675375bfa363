//! One error type for the crate. Every variant says what is wrong and where.

use std::fmt;
use std::path::{Path, PathBuf};

/// Where in an input a problem sits: a file (or "<stdin>", "<body>") and, for text formats, a line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    pub source: String,
    pub line: Option<usize>,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "{}:{}", self.source, line),
            None => write!(f, "{}", self.source),
        }
    }
}

/// Why input could not be read: it is not well-formed, or it is well-formed but breaks a rule.
/// The server answers 400 for the first and 422 for the second.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParseKind {
    /// Not well-formed: a token that is not a number, bad XML or JSON, an unknown keyword.
    Malformed,
    /// Well-formed but not usable: a non-finite value, a size out of range, an entry count that
    /// does not match the header, a recipe op or field that does not exist or has the wrong type.
    Invalid,
}

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },

    /// Input that could not be read: the file (and line), what is wrong with it, and whether
    /// it is malformed or well-formed but invalid.
    #[error("{location}: {message}")]
    Parse {
        location: Location,
        message: String,
        kind: ParseKind,
    },

    /// A recipe that parses but cannot be baked: the field path (`ops[2].white_point`) and why.
    #[error("recipe field `{field}`: {message}")]
    Recipe { field: String, message: String },

    /// A LUT that a format cannot hold, or a feature Kiln does not read.
    #[error("{0}")]
    Unsupported(String),

    /// Arguments that contradict each other or are out of range.
    #[error("{0}")]
    Usage(String),

    /// The caller asked a long-running bake to stop.
    #[error("the bake was cancelled")]
    Cancelled,
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

/// A parse failure before the caller has said which file it came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseError {
    pub line: Option<usize>,
    pub message: String,
    pub kind: ParseKind,
}

/// Messages quote the offending text; a megabyte token must not become a megabyte message.
const MAX_MESSAGE_CHARS: usize = 300;

fn clipped(message: String) -> String {
    match message.char_indices().nth(MAX_MESSAGE_CHARS) {
        None => message,
        Some((end, _)) => format!("{}… ({} bytes in all)", &message[..end], message.len()),
    }
}

impl ParseError {
    /// Malformed text on `line`.
    pub fn at(line: usize, message: impl Into<String>) -> Self {
        Self {
            line: Some(line),
            message: clipped(message.into()),
            kind: ParseKind::Malformed,
        }
    }

    /// A malformed file, with no line to point at.
    pub fn whole(message: impl Into<String>) -> Self {
        Self {
            line: None,
            message: clipped(message.into()),
            kind: ParseKind::Malformed,
        }
    }

    /// Well-formed text on `line` whose content breaks a rule.
    pub fn invalid_at(line: usize, message: impl Into<String>) -> Self {
        Self {
            kind: ParseKind::Invalid,
            ..Self::at(line, message)
        }
    }

    /// A well-formed file whose content breaks a rule, with no line to point at.
    pub fn invalid_whole(message: impl Into<String>) -> Self {
        Self {
            kind: ParseKind::Invalid,
            ..Self::whole(message)
        }
    }

    /// A lattice or shaper that `Cube::new` or `Shaper::new` refused, reported at `line`.
    pub fn refused_at(line: usize, refusal: Error) -> Self {
        Self::invalid_at(line, refusal.to_string())
    }

    pub fn in_source(self, source: &str) -> Error {
        Error::Parse {
            location: Location {
                source: source.to_string(),
                line: self.line,
            },
            message: self.message,
            kind: self.kind,
        }
    }
}

impl Error {
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    pub fn recipe(field: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Recipe {
            field: field.into(),
            message: message.into(),
        }
    }

    /// A malformed input with no line to point at.
    pub fn malformed(source: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Parse {
            location: Location {
                source: source.into(),
                line: None,
            },
            message: message.into(),
            kind: ParseKind::Malformed,
        }
    }

    /// The line of a text format the error points at, if any.
    pub fn line(&self) -> Option<usize> {
        match self {
            Error::Parse { location, .. } => location.line,
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_messages_are_clipped_where_a_character_ends() {
        let long = format!("`{}` is not a number", "é".repeat(1000));
        let e = ParseError::at(3, long.clone());
        assert_eq!(
            e.message.chars().count(),
            MAX_MESSAGE_CHARS + format!("… ({} bytes in all)", long.len()).chars().count()
        );
        assert!(
            e.message.starts_with("`éé")
                && e.message
                    .ends_with(&format!("({} bytes in all)", long.len()))
        );
        assert_eq!(ParseError::whole("short").message, "short");
    }
}
