//! Errors of loading and validating a scenario.

use std::path::PathBuf;

/// Why a scenario could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("cannot read scenario {}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error, part of the message (not a separate source, so that an
        /// error chain does not print it twice).
        error: std::io::Error,
    },
    /// The path is a directory, a FIFO or something else that is not a regular file.
    #[error("scenario {} is not a regular file", path.display())]
    NotAFile {
        /// The path.
        path: PathBuf,
    },
    /// The file is larger than any scenario needs to be.
    #[error("scenario {} is {size} bytes, more than the limit of {limit} bytes", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size.
        size: u64,
        /// The limit.
        limit: u64,
    },
    /// The file holds no scenario at all.
    #[error("scenario {} is empty", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// The file is not UTF-8 text.
    #[error("scenario {} is not UTF-8 text (invalid byte at line {line}, column {col}); is it a binary file?", path.display())]
    NotUtf8 {
        /// The file.
        path: PathBuf,
        /// The line of the first invalid byte.
        line: usize,
        /// The column of the first invalid byte.
        col: usize,
    },
    /// The RON does not parse, or does not fit the schema.
    #[error("{}:{line}:{col}: {message}{}", path.display(), at_field(field))]
    Parse {
        /// The file.
        path: PathBuf,
        /// The line, from 1.
        line: usize,
        /// The column, from 1.
        col: usize,
        /// The field path where the parser stopped, if known.
        field: String,
        /// What the parser said.
        message: String,
    },
    /// A value parses but makes no sense.
    #[error("{}{}: {field}: {message}", path.display(), at_line(*at))]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The line and column (from 1) where the field is written, when the file holds it;
        /// for a field that the file leaves to its default, where the value holding it is.
        at: Option<(usize, usize)>,
        /// The field path, as `--set` spells it.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A `--set PATH=VALUE` override could not be applied.
    #[error("--set {spec}: {message}")]
    Override {
        /// The override as given.
        spec: String,
        /// What is wrong.
        message: String,
    },
}

fn at_line(at: Option<(usize, usize)>) -> String {
    at.map_or(String::new(), |(line, col)| format!(":{line}:{col}"))
}

impl ScenarioError {
    /// This error with the line and column of its field in `text`, the file it came from.
    pub(crate) fn located(mut self, text: &[u8]) -> Self {
        if let ScenarioError::Invalid { at, field, .. } = &mut self
            && at.is_none()
            && let Ok(text) = std::str::from_utf8(text)
        {
            *at = crate::locate::locate(text, field);
        }
        self
    }
}

fn at_field(field: &str) -> String {
    if field.is_empty() || field == "." {
        String::new()
    } else {
        format!(" (at field `{field}`)")
    }
}

/// Why a `--set` value does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ValueError(pub String);

/// Why a Slurm partition name or time limit cannot go into a job script.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SlurmWordError {
    /// Empty, or longer than 128 characters.
    #[error("must be 1 to 128 characters")]
    Length,
    /// It holds a character other than letters, digits and `_ - . , : +`.
    #[error("holds {0:?}; a Slurm partition or time may use only letters, digits and _ - . , : +")]
    Character(char),
}

/// User text as it appears in a message: quoted, with control and bidirectional characters
/// escaped, and cut to its first 60 characters.
pub(crate) fn shown(text: &str) -> String {
    const MAX: usize = 60;
    let head: String = text.chars().take(MAX).collect();
    let cut = head.len() < text.len();
    // Debug escapes control characters; bidirectional overrides are escaped too, so that no
    // message can reorder what the terminal shows.
    let mut quoted: String = format!("{head:?}")
        .chars()
        .flat_map(|c| {
            let bidi = matches!(c, '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}' | '\u{200e}' | '\u{200f}' | '\u{061c}');
            let s: Vec<char> = if bidi {
                format!("\\u{{{:x}}}", c as u32).chars().collect()
            } else {
                vec![c]
            };
            s
        })
        .collect();
    if cut {
        quoted.push_str(&format!("… ({} bytes in all)", text.len()));
    }
    quoted
}

#[cfg(test)]
mod tests {
    #[test]
    fn shown_text_is_short_quoted_and_escaped() {
        assert_eq!(super::shown("2b"), "\"2b\"");
        let long = "x".repeat(4 << 20);
        let s = super::shown(&long);
        assert!(
            s.len() < 100 && s.ends_with("(4194304 bytes in all)"),
            "{s}"
        );
        let evil = super::shown("a\u{202e}b\nc");
        assert!(!evil.contains('\u{202e}') && !evil.contains('\n'), "{evil}");
        assert!(evil.contains("\\u{202e}"), "{evil}");
    }
}
