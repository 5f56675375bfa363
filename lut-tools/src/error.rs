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

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },

    /// Malformed input: the file (and line) and what is wrong with it.
    #[error("{location}: {message}")]
    Parse { location: Location, message: String },

    /// A recipe that parses but cannot be baked: the field path (`ops[2].white_point`) and why.
    #[error("recipe field `{field}`: {message}")]
    Recipe { field: String, message: String },

    /// A LUT that a format cannot hold, or a feature Kiln does not read.
    #[error("{0}")]
    Unsupported(String),

    /// Arguments that contradict each other or are out of range.
    #[error("{0}")]
    Usage(String),
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

/// A parse failure before the caller has said which file it came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseError {
    pub line: Option<usize>,
    pub message: String,
}

impl ParseError {
    pub fn at(line: usize, message: impl Into<String>) -> Self {
        Self {
            line: Some(line),
            message: message.into(),
        }
    }

    pub fn whole(message: impl Into<String>) -> Self {
        Self {
            line: None,
            message: message.into(),
        }
    }

    pub fn in_source(self, source: &str) -> Error {
        Error::Parse {
            location: Location {
                source: source.to_string(),
                line: self.line,
            },
            message: self.message,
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

    /// The line of a text format the error points at, if any.
    pub fn line(&self) -> Option<usize> {
        match self {
            Error::Parse { location, .. } => location.line,
            _ => None,
        }
    }
}
