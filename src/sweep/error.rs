//! The error of a sweep file that cannot be used.

use std::fmt;
use std::path::{Path, PathBuf};

/// Why a sweep file was refused: the file, the key (a dotted path such as
/// `ribbon[2].tension.logspace[1]`), where it is, and what was expected.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepError {
    /// The sweep file.
    pub file: PathBuf,
    /// Dotted path of the offending key (`None` for I/O or syntax errors with no key).
    pub key: Option<String>,
    /// 1-based line and column of the offending text, when known.
    pub position: Option<(usize, usize)>,
    /// What was expected and what was found.
    pub message: String,
}

impl SweepError {
    pub(crate) fn new(file: &Path, key: Option<String>, message: impl Into<String>) -> Self {
        SweepError {
            file: file.to_path_buf(),
            key,
            position: None,
            message: message.into(),
        }
    }

    pub(crate) fn at(mut self, text: &str, offset: Option<usize>) -> Self {
        self.position = offset.map(|o| line_col(text, o));
        self
    }
}

impl fmt::Display for SweepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some((line, col)) = self.position {
            write!(f, ":{line}:{col}")?;
        }
        write!(f, ": ")?;
        if let Some(key) = &self.key {
            write!(f, "`{key}`: ")?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for SweepError {}

/// 1-based line and column (in characters) of a byte offset.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let mut start = offset;
    while !text.is_char_boundary(start) {
        start -= 1;
    }
    let before = &text[..start];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let col = before[line_start..].chars().count() + 1;
    (line, col)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_are_one_based() {
        let t = "a = 1\nbb = 2\n";
        assert_eq!(line_col(t, 0), (1, 1));
        assert_eq!(line_col(t, 6), (2, 1));
        assert_eq!(line_col(t, 9), (2, 4));
        assert_eq!(line_col(t, 1000), (3, 1));
    }

    #[test]
    fn display_names_file_position_and_key() {
        let e = SweepError::new(
            Path::new("s.toml"),
            Some("grid.tension".into()),
            "expected x",
        )
        .at("a\nbc", Some(3));
        assert_eq!(e.to_string(), "s.toml:2:2: `grid.tension`: expected x");
    }
}
