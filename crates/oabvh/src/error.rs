//! The library's one error type: every fallible public function returns [`Result`].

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

/// Everything that can go wrong in the library.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Error {
    /// An input (mesh, ray file, `.oabvh` file) that cannot be read, with the file and,
    /// where there is one, the line or element that is wrong.
    Input(InputError),
    /// A hierarchy that breaks an invariant: a hull that does not contain its subtree, a
    /// link out of range, a node path that leads nowhere.
    InvalidHierarchy(String),
    /// Settings or input that the library does not handle: an empty mesh, a mesh too
    /// large for the quadratic reference builder, an unknown name.
    Unsupported(String),
}

/// The library's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// The input problem, where this is one.
    pub fn input(&self) -> Option<&InputError> {
        match self {
            Error::Input(e) => Some(e),
            _ => None,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Input(e) => e.fmt(f),
            Error::InvalidHierarchy(m) => write!(f, "invalid hierarchy: {m}"),
            Error::Unsupported(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Error::Input(e) => Some(e),
            _ => None,
        }
    }
}

impl From<InputError> for Error {
    fn from(e: InputError) -> Self {
        Error::Input(e)
    }
}
