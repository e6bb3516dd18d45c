//! Errors that name the file and the place in it.

use std::fmt;

/// Where in an input a problem was found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Location {
    /// A 1-based line number in a text file.
    Line(usize),
    /// An element of a binary or structured file: its kind and 0-based index.
    Element(String, usize),
}

/// A problem with an input file (mesh, ray file, `.oabvh`), with the file's name and,
/// where there is one, the line or element that is wrong.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InputError {
    /// The file (or a description such as `<embedded teapot>`).
    pub file: String,
    /// Line or element, when the problem has one.
    pub location: Option<Location>,
    /// What is wrong, in one line.
    pub message: String,
}

impl InputError {
    /// An error about the whole file.
    pub fn file(file: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            file: file.into(),
            location: None,
            message: message.into(),
        }
    }

    /// An error on a 1-based line of a text file.
    pub fn line(file: impl Into<String>, line: usize, message: impl Into<String>) -> Self {
        Self {
            file: file.into(),
            location: Some(Location::Line(line)),
            message: message.into(),
        }
    }

    /// An error in the `index`-th element of kind `kind`.
    pub fn element(
        file: impl Into<String>,
        kind: impl Into<String>,
        index: usize,
        message: impl Into<String>,
    ) -> Self {
        Self {
            file: file.into(),
            location: Some(Location::Element(kind.into(), index)),
            message: message.into(),
        }
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Messages are kept to one line: callers print them as the whole diagnostic.
        let msg = self.message.replace(['\n', '\t'], " ");
        match &self.location {
            None => write!(f, "{}: {}", self.file, msg),
            Some(Location::Line(l)) => write!(f, "{}:{}: {}", self.file, l, msg),
            Some(Location::Element(k, i)) => write!(f, "{}: {} {}: {}", self.file, k, i, msg),
        }
    }
}

impl std::error::Error for InputError {}
