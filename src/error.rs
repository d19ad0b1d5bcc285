//! Error types used by every stage.
//!
//! Bad input is always an [`Error::Input`], which names the file (when there is one), the field
//! and the allowed range; the CLI maps it to exit status 2. A failed dataset audit is an
//! [`Error::AuditFailed`] (exit status 3), an interruption [`Error::Interrupted`] (130).
//! Everything else (a diverging integration, an unexpected library failure) maps to exit
//! status 1.

use std::fmt;

/// A rejected input value: where it came from, which field, and what would have been accepted.
#[derive(Debug, Clone, PartialEq)]
pub struct InputError {
    /// The file the value came from, if any (a config, recipe or command-line flag).
    pub source_name: Option<String>,
    /// Dotted field path, e.g. `gearbox.sun.teeth` or `--fault`.
    pub field: String,
    /// What is wrong and what is allowed, e.g. `must be in [0, 1], got 1.5`.
    pub problem: String,
}

impl InputError {
    /// An input error without a file (command-line flags, programmatic use).
    pub fn new(field: impl Into<String>, problem: impl Into<String>) -> Self {
        Self {
            source_name: None,
            field: field.into(),
            problem: problem.into(),
        }
    }

    /// Attach the file the value came from (kept if already set).
    pub fn in_file(mut self, file: impl Into<String>) -> Self {
        if self.source_name.is_none() {
            self.source_name = Some(file.into());
        }
        self
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.source_name {
            Some(file) => write!(f, "{file}: {}: {}", self.field, self.problem),
            None => write!(f, "{}: {}", self.field, self.problem),
        }
    }
}

impl std::error::Error for InputError {}

/// Every error the library returns.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input (exit status 2).
    #[error("{0}")]
    Input(#[from] InputError),
    /// A numerical failure: divergence, NaN, an eigen-solver residual too large.
    #[error("numerical failure: {0}")]
    Numerical(String),
    /// File system errors (only the dataset writer and the CLI do I/O).
    #[error("I/O error: {0}")]
    Io(#[from] std::io::Error),
    /// Errors from the HDF5 library.
    #[error("HDF5 error: {0}")]
    Hdf5(String),
    /// The user interrupted the work (SIGINT/SIGTERM/SIGHUP); exit status 130.
    #[error("interrupted: {0}")]
    Interrupted(String),
    /// A dataset file was read but its audit (`inspect`) found problems: run overlap between
    /// splits, inconsistent labels, a corrupted chunk. Exit status 3.
    #[error("audit failed: {0}")]
    AuditFailed(String),
}

impl Error {
    /// Shorthand for an input error without a file.
    pub fn input(field: impl Into<String>, problem: impl Into<String>) -> Self {
        Error::Input(InputError::new(field, problem))
    }

    /// Attach a file name to an input error (other errors are returned unchanged).
    pub fn in_file(self, file: impl Into<String>) -> Self {
        match self {
            Error::Input(e) => Error::Input(e.in_file(file)),
            other => other,
        }
    }

    /// True for bad input (the CLI exits with status 2).
    pub fn is_input(&self) -> bool {
        matches!(self, Error::Input(_))
    }
}

impl From<hdf5::Error> for Error {
    fn from(e: hdf5::Error) -> Self {
        Error::Hdf5(e.to_string())
    }
}

/// One-line input error for a TOML document that did not parse or did not match its schema:
/// `SOURCE: WHAT line L, column C: MESSAGE`, with Rust type names in the message put in words
/// ("an integer ≥ 0", "a number").
pub fn toml_error(e: &toml::de::Error, text: &str, source: &str, what: &str) -> Error {
    let field = match e.span() {
        Some(span) => {
            let (line, col) = line_column(text, span.start);
            format!("{what} line {line}, column {col}")
        }
        None => what.to_string(),
    };
    Error::Input(InputError {
        source_name: Some(source.to_string()),
        field,
        problem: type_names_in_words(&e.message().replace('\n', " ")),
    })
}

/// 1-based line and column (in characters) of byte offset `at` in `text`.
pub fn line_column(text: &str, at: usize) -> (usize, usize) {
    let (mut line, mut col) = (1, 1);
    for (i, ch) in text.char_indices() {
        if i >= at {
            break;
        }
        if ch == '\n' {
            line += 1;
            col = 1;
        } else {
            col += 1;
        }
    }
    (line, col)
}

/// Replace serde's Rust type names ("expected usize") by words a recipe author reads.
pub fn type_names_in_words(msg: &str) -> String {
    const WORDS: &[(&str, &str)] = &[
        ("usize", "an integer ≥ 0"),
        ("u64", "an integer ≥ 0"),
        ("u32", "an integer ≥ 0"),
        ("u16", "an integer ≥ 0"),
        ("u8", "an integer ≥ 0"),
        ("i64", "an integer"),
        ("i32", "an integer"),
        ("f64", "a number"),
        ("f32", "a number"),
        ("bool", "true or false"),
    ];
    let mut out = String::with_capacity(msg.len());
    let mut word = String::new();
    let flush = |word: &mut String, out: &mut String| {
        match WORDS.iter().find(|(k, _)| *k == word.as_str()) {
            Some((_, w)) => out.push_str(w),
            None => out.push_str(word),
        }
        word.clear();
    };
    for ch in msg.chars() {
        if ch.is_ascii_alphanumeric() || ch == '_' {
            word.push(ch);
        } else {
            flush(&mut word, &mut out);
            out.push(ch);
        }
    }
    flush(&mut word, &mut out);
    out
}

/// Library result type.
pub type Result<T> = std::result::Result<T, Error>;

/// Check that `value` is finite and lies in `[lo, hi]`; the message names the field, the range
/// and the unit.
pub fn check_range(field: &str, value: f64, lo: f64, hi: f64, unit: &str) -> Result<()> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(Error::input(
            field,
            format!("must be in [{lo}, {hi}] {unit}, got {value}")
                .trim_end()
                .to_string(),
        ))
    }
}

/// Check that `value` is finite and strictly positive, and at most `hi`.
pub fn check_positive(field: &str, value: f64, hi: f64, unit: &str) -> Result<()> {
    if value.is_finite() && value > 0.0 && value <= hi {
        Ok(())
    } else {
        Err(Error::input(
            field,
            format!("must be in (0, {hi}] {unit}, got {value}"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_columns_and_type_words() {
        assert_eq!(line_column("a = 1\nbé = x", 10), (2, 4));
        assert_eq!(line_column("x", 0), (1, 1));
        assert_eq!(
            type_names_in_words("invalid type: string \"a\", expected usize"),
            "invalid type: string \"a\", expected an integer ≥ 0"
        );
        assert_eq!(
            type_names_in_words("expected f64 or u64x"),
            "expected a number or u64x"
        );
    }
}
