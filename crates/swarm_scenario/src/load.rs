//! Reading RON text into a [`RawScenario`], with positions and field paths in every error.

use std::io::Read;
use std::path::Path;

use ron::extensions::Extensions;

use crate::error::ScenarioError;
use crate::raw::RawScenario;

/// The largest scenario file accepted. Populations are written as groups, so real scenarios
/// are a few kilobytes; anything near this is refused before it is parsed.
pub const MAX_SCENARIO_BYTES: u64 = 4 * 1024 * 1024;

/// The deepest nesting the parser follows before refusing the file.
pub const MAX_NESTING: usize = 64;

fn ron_options() -> ron::Options {
    ron::Options::default()
        .with_default_extension(Extensions::IMPLICIT_SOME)
        .with_recursion_limit(MAX_NESTING)
}

/// Reads a scenario file, refusing non-files and oversized files before reading them.
pub fn read_scenario_file(path: &Path) -> Result<Vec<u8>, ScenarioError> {
    let io = |error| ScenarioError::Io {
        path: path.to_path_buf(),
        error,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(ScenarioError::NotAFile {
            path: path.to_path_buf(),
        });
    }
    if meta.len() > MAX_SCENARIO_BYTES {
        return Err(ScenarioError::TooLarge {
            path: path.to_path_buf(),
            size: meta.len(),
            limit: MAX_SCENARIO_BYTES,
        });
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .map_err(io)?
        .take(MAX_SCENARIO_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > MAX_SCENARIO_BYTES {
        return Err(ScenarioError::TooLarge {
            path: path.to_path_buf(),
            size: bytes.len() as u64,
            limit: MAX_SCENARIO_BYTES,
        });
    }
    Ok(bytes)
}

/// Parses scenario bytes; `path` only names the source in errors.
pub fn parse_scenario(path: &Path, bytes: &[u8]) -> Result<RawScenario, ScenarioError> {
    parse_ron(path, bytes)
}

/// Parses RON text into any strict type, with the checks and error positions of
/// [`parse_scenario`].
pub fn parse_ron<T: serde::de::DeserializeOwned>(
    path: &Path,
    bytes: &[u8],
) -> Result<T, ScenarioError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let (line, col) = line_col(&bytes[..e.valid_up_to()]);
        ScenarioError::NotUtf8 {
            path: path.to_path_buf(),
            line,
            col,
        }
    })?;
    if text.contains('\0') {
        let offset = text.find('\0').unwrap_or(0);
        let (line, col) = line_col(&bytes[..offset]);
        return Err(ScenarioError::NotUtf8 {
            path: path.to_path_buf(),
            line,
            col,
        });
    }
    // A byte-order mark, as some editors write, is not part of the text.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    if is_blank(text) {
        return Err(ScenarioError::Empty {
            path: path.to_path_buf(),
        });
    }
    // A file that does not even start like RON is not echoed: it may be anything at all.
    if let Some(start) = first_token(text)
        && !starts_like_ron(&text[start..])
    {
        let (line, col) = line_col(&text.as_bytes()[..start]);
        return Err(ScenarioError::Parse {
            path: path.to_path_buf(),
            line,
            col,
            field: String::new(),
            message: "expected `(`: a scenario or sweep file is one RON structure, `( ... )`"
                .to_string(),
        });
    }
    let parse_error = |err: ron::error::SpannedError, field: String| {
        let (line, col) = at_token(text, err.span.start.line, err.span.start.col);
        ScenarioError::Parse {
            path: path.to_path_buf(),
            line,
            col,
            field,
            message: err.code.to_string(),
        }
    };
    let options = ron_options();
    let mut de = ron::Deserializer::from_str_with_options(text, &options)
        .map_err(|e| parse_error(e, String::new()))?;
    let raw: T = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let field = e.path().to_string();
        let spanned = de.span_error(e.into_inner());
        parse_error(spanned, field)
    })?;
    de.end()
        .map_err(|e| parse_error(de.span_error(e), String::new()))?;
    Ok(raw)
}

/// Serializes a scenario back to RON, in the form [`parse_scenario`] reads.
pub fn to_ron(raw: &RawScenario) -> String {
    let config = ron::ser::PrettyConfig::new()
        .struct_names(false)
        .extensions(Extensions::IMPLICIT_SOME)
        .indentor("    ".to_string());
    // A scenario holds only plain numbers, strings and enums, which RON can always write.
    ron::Options::default()
        .with_default_extension(Extensions::IMPLICIT_SOME)
        .to_string_pretty(raw, config)
        .unwrap_or_else(|e| format!("// cannot serialize scenario: {e}\n"))
}

/// True when the text holds nothing but white space and comments.
fn is_blank(text: &str) -> bool {
    first_token(text).is_none()
}

/// True when `text` opens a RON structure: `(`, an attribute `#![…]`, or a named structure
/// `Name(`.
fn starts_like_ron(text: &str) -> bool {
    let name = text
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(text.len());
    text.starts_with('(') || text.starts_with("#!") || text[name..].trim_start().starts_with('(')
}

/// Where the first token after whitespace and comments starts, if there is one.
fn first_token(text: &str) -> Option<usize> {
    let mut rest = text.trim_start();
    loop {
        if rest.is_empty() {
            return None;
        }
        if let Some(after) = rest.strip_prefix("//") {
            rest = after.split_once('\n').map_or("", |(_, r)| r).trim_start();
        } else if let Some(after) = rest.strip_prefix("/*") {
            match after.split_once("*/") {
                Some((_, r)) => rest = r.trim_start(),
                None => return Some(text.len() - rest.len()),
            }
        } else {
            return Some(text.len() - rest.len());
        }
    }
}

/// Where the first token at or after RON's position `line`:`col` (counted in characters,
/// from 1) stands, counted alike. RON reports a value of the wrong type where the blank
/// before it starts (`overlapping_start: 1` at the space); the error is about the value.
fn at_token(text: &str, line: usize, col: usize) -> (usize, usize) {
    let line_start: usize = text
        .split_inclusive('\n')
        .take(line.saturating_sub(1))
        .map(str::len)
        .sum();
    let Some(rest) = text.get(line_start..) else {
        return (line, col);
    };
    let offset = match rest.char_indices().nth(col.saturating_sub(1)) {
        Some((i, _)) => line_start + i,
        None => return (line, col),
    };
    match first_token(&text[offset..]) {
        Some(skip) if skip > 0 => {
            let before = &text[..offset + skip];
            let line = 1 + before.matches('\n').count();
            let col = 1 + before.chars().rev().take_while(|&c| c != '\n').count();
            (line, col)
        }
        _ => (line, col),
    }
}

fn line_col(prefix: &[u8]) -> (usize, usize) {
    let line = 1 + prefix.iter().filter(|&&b| b == b'\n').count();
    let col = 1 + prefix.iter().rev().take_while(|&&b| b != b'\n').count();
    (line, col)
}

#[cfg(test)]
mod tests {
    use super::at_token;

    #[test]
    fn errors_point_at_the_token_after_the_blank() {
        // `steps:` then a blank: the value starts at column 9.
        assert_eq!(at_token("(steps: x)", 1, 8), (1, 9));
        // Already at a token: unchanged.
        assert_eq!(at_token("(steps: x)", 1, 9), (1, 9));
        // Over a line break and a comment, counting characters, not bytes.
        let text = "(name: \"é\", steps:\n  // the count\n  x)";
        assert_eq!(at_token(text, 1, 19), (3, 3));
        // Nothing after the blank (the end of the text), or a position past it: unchanged.
        assert_eq!(at_token("(steps: ", 1, 8), (1, 8));
        assert_eq!(at_token("(steps: x)", 4, 2), (4, 2));
    }
}
