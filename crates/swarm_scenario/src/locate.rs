//! Finding where a field path (`obstacles[2].radius`) is written in RON text, so that a
//! validation error can name the line and column as a parse error does.
//!
//! The text has already parsed, so this is a lexical walk, not a second parser: it splits the
//! text into tokens, then follows the path's segments through `(…)`, `[…]` and `{…}` groups.
//! Where the path goes further than the text (a field left to its default), it stops at the
//! deepest value it found, which is the value that holds the missing field.

/// A token: where it starts and what it is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// An identifier (`radius`, `Circle`, `Some`).
    Ident,
    /// A string, raw string or character literal.
    Text,
    /// A number or any other run of word characters.
    Word,
    /// An opening bracket.
    Open,
    /// A closing bracket.
    Close,
    /// `:`.
    Colon,
    /// `,`.
    Comma,
    /// Any other single character (`#`, `!`).
    Other,
}

#[derive(Clone, Copy, Debug)]
struct Token {
    start: usize,
    end: usize,
    kind: Kind,
}

fn tokens(text: &str) -> Vec<Token> {
    let bytes = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    let word = |b: u8| b.is_ascii_alphanumeric() || b == b'_' || b == b'.' || b >= 0x80;
    while i < bytes.len() {
        let b = bytes[i];
        let start = i;
        let kind = match b {
            b' ' | b'\t' | b'\r' | b'\n' => {
                i += 1;
                continue;
            }
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'/' if bytes.get(i + 1) == Some(&b'*') => {
                // Block comments nest in RON.
                let mut depth = 0usize;
                while i < bytes.len() {
                    if bytes[i..].starts_with(b"/*") {
                        depth += 1;
                        i += 2;
                    } else if bytes[i..].starts_with(b"*/") {
                        depth -= 1;
                        i += 2;
                        if depth == 0 {
                            break;
                        }
                    } else {
                        i += 1;
                    }
                }
                continue;
            }
            b'"' | b'\'' => {
                i += 1;
                while i < bytes.len() && bytes[i] != b {
                    i += if bytes[i] == b'\\' { 2 } else { 1 };
                }
                i = (i + 1).min(bytes.len());
                Kind::Text
            }
            b'r' if matches!(bytes.get(i + 1), Some(b'"' | b'#')) && raw_string(bytes, i) => {
                let hashes = bytes[i + 1..].iter().take_while(|&&c| c == b'#').count();
                let body = i + 1 + hashes + 1;
                let mut close = Vec::with_capacity(hashes + 1);
                close.push(b'"');
                close.extend(std::iter::repeat_n(b'#', hashes));
                i = (body..bytes.len())
                    .find(|&k| bytes[k..].starts_with(&close))
                    .map_or(bytes.len(), |k| k + close.len());
                Kind::Text
            }
            b'(' | b'[' | b'{' => {
                i += 1;
                Kind::Open
            }
            b')' | b']' | b'}' => {
                i += 1;
                Kind::Close
            }
            b':' => {
                i += 1;
                Kind::Colon
            }
            b',' => {
                i += 1;
                Kind::Comma
            }
            b'+' | b'-' => {
                i += 1;
                while i < bytes.len() && word(bytes[i]) {
                    i += 1;
                }
                Kind::Word
            }
            _ if word(b) => {
                // `r#name` is a raw identifier.
                if bytes[i..].starts_with(b"r#") {
                    i += 2;
                }
                let ident = bytes[i].is_ascii_alphabetic() || bytes[i] == b'_';
                while i < bytes.len() && word(bytes[i]) {
                    i += 1;
                }
                if ident { Kind::Ident } else { Kind::Word }
            }
            _ => {
                // One character, whole even if it takes several bytes.
                i += text[i..].chars().next().map_or(1, char::len_utf8);
                Kind::Other
            }
        };
        out.push(Token {
            start,
            end: i,
            kind,
        });
    }
    out
}

/// Whether `r` at `i` starts a raw string (`r"…"`, `r#"…"#`) rather than a raw identifier.
fn raw_string(bytes: &[u8], i: usize) -> bool {
    let hashes = bytes[i + 1..].iter().take_while(|&&c| c == b'#').count();
    bytes.get(i + 1 + hashes) == Some(&b'"')
}

/// One step of a field path.
#[derive(Debug, PartialEq)]
enum Segment<'a> {
    Field(&'a str),
    Index(usize),
}

fn segments(path: &str) -> Option<Vec<Segment<'_>>> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (name, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
        if !name.is_empty() {
            out.push(Segment::Field(name));
        }
        while let Some(tail) = rest.strip_prefix('[') {
            let close = tail.find(']')?;
            out.push(Segment::Index(tail[..close].parse().ok()?));
            rest = &tail[close + 1..];
        }
        if !rest.is_empty() {
            return None;
        }
    }
    Some(out)
}

struct Walk<'a> {
    text: &'a str,
    tokens: Vec<Token>,
}

impl Walk<'_> {
    fn kind(&self, i: usize) -> Option<Kind> {
        self.tokens.get(i).map(|t| t.kind)
    }

    fn word(&self, i: usize) -> &str {
        let t = self.tokens[i];
        let s = &self.text[t.start..t.end];
        let s = s.strip_prefix("r#").unwrap_or(s);
        s.trim_matches('"')
    }

    /// The index just past the bracket group opening at `open`.
    fn past_group(&self, open: usize) -> usize {
        let mut depth = 0usize;
        for k in open..self.tokens.len() {
            match self.tokens[k].kind {
                Kind::Open => depth += 1,
                Kind::Close => {
                    depth -= 1;
                    if depth == 0 {
                        return k + 1;
                    }
                }
                _ => {}
            }
        }
        self.tokens.len()
    }

    /// The index just past the value starting at `i`.
    fn past_value(&self, i: usize) -> usize {
        match self.kind(i) {
            Some(Kind::Open) => self.past_group(i),
            Some(Kind::Ident | Kind::Word) if self.kind(i + 1) == Some(Kind::Open) => {
                self.past_group(i + 1)
            }
            Some(_) => i + 1,
            None => i,
        }
    }

    /// The opening bracket of the value at `i`, if it is a group (`(…)`, `Name(…)`, `[…]`).
    fn group(&self, i: usize) -> Option<usize> {
        match self.kind(i)? {
            Kind::Open => Some(i),
            Kind::Ident if self.kind(i + 1) == Some(Kind::Open) => Some(i + 1),
            _ => None,
        }
    }

    /// The entries of the group opening at `open`: for each, where it starts and, for a
    /// `name: value` entry, where its value starts.
    fn entries(&self, open: usize) -> Vec<(usize, Option<usize>)> {
        let mut out = Vec::new();
        let mut k = open + 1;
        while let Some(kind) = self.kind(k) {
            if kind == Kind::Close {
                break;
            }
            let named = matches!(kind, Kind::Ident | Kind::Text | Kind::Word)
                && self.kind(k + 1) == Some(Kind::Colon);
            let value = if named { k + 2 } else { k };
            out.push((k, named.then_some(value)));
            k = self.past_value(value);
            if self.kind(k) == Some(Kind::Comma) {
                k += 1;
            } else if self.kind(k) != Some(Kind::Close) {
                // Not the shape a parsed file has; stop rather than guess.
                break;
            }
        }
        out
    }

    /// The value that segment `seg` names inside the value at `at`, looking through wrappers
    /// of one unnamed entry (`Some(…)`).
    fn step(&self, mut at: usize, seg: &Segment) -> Option<usize> {
        // No deeper than the parser follows (`load::MAX_NESTING`).
        for _ in 0..64 {
            let open = self.group(at)?;
            let entries = self.entries(open);
            let list = self.word(open) == "[";
            match *seg {
                Segment::Field(name) => {
                    if let Some(v) = entries
                        .iter()
                        .find_map(|&(k, v)| v.filter(|_| self.word(k) == name))
                    {
                        return Some(v);
                    }
                }
                Segment::Index(n) => {
                    let tuple = entries.len() > 1 && entries.iter().all(|(_, v)| v.is_none());
                    if list || tuple {
                        return entries.get(n).map(|&(k, _)| k);
                    }
                }
            }
            match entries.as_slice() {
                [(k, None)] if !list => at = *k,
                _ => return None,
            }
        }
        None
    }

    fn line_col(&self, i: usize) -> (usize, usize) {
        let before = &self.text[..self.tokens[i].start];
        let line = before.matches('\n').count() + 1;
        let col = before
            .rfind('\n')
            .map_or(before, |nl| &before[nl + 1..])
            .chars()
            .count()
            + 1;
        (line, col)
    }
}

/// The line and column (from 1) where `field` is written in `text`, or of the deepest value
/// on its way that the text holds; `None` when the text holds no value at all or the path is
/// not a field path.
pub(crate) fn locate(text: &str, field: &str) -> Option<(usize, usize)> {
    let path = segments(field)?;
    let walk = Walk {
        text,
        tokens: tokens(text),
    };
    // Skip inner attributes such as `#![enable(implicit_some)]`.
    let mut at = 0;
    while walk.kind(at) == Some(Kind::Other) && walk.word(at) == "#" {
        at += 1;
        if walk.kind(at) == Some(Kind::Other) && walk.word(at) == "!" {
            at += 1;
        }
        at = walk.past_value(at);
    }
    walk.kind(at)?;
    for seg in &path {
        match walk.step(at, seg) {
            Some(next) => at = next,
            None => break,
        }
    }
    Some(walk.line_col(at))
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "#![enable(implicit_some)]
// a comment with (brackets [
(
    steps: 10,
    name: \"a, b: (c\",
    world: (min: (x: 0.0, y: 0.0), max: (x: 4.0, y: -4.0e0)),
    obstacles: [
        Circle(center: (x: 1.0, y: 1.0), radius: 0.3),
        /* nested /* comment */ ] */
        Polygon(points: [(x: 0.4, y: 1.8), (x: 0.8, y: 1.7)]),
    ],
    kinds: [(name: \"k\", sensors: [(modality: Proximity(range: 0.1))])],
    delay: Some(3),
)";

    fn at(field: &str) -> (usize, usize) {
        locate(TEXT, field).unwrap()
    }

    #[test]
    fn finds_fields_items_and_variant_fields() {
        assert_eq!(at("steps"), (4, 12));
        assert_eq!(at("world.max.y"), (6, 53));
        assert_eq!(at("obstacles[0].radius"), (8, 50));
        assert_eq!(at("obstacles[1]"), (10, 9));
        assert_eq!(at("obstacles[1].points[1].x"), (10, 48));
        assert_eq!(at("kinds[0].sensors[0].modality.range"), (12, 63));
        assert_eq!(at("delay"), (13, 12));
    }

    #[test]
    fn stops_at_the_deepest_value_written() {
        // A field left to its default: the value that would hold it.
        assert_eq!(at("obstacles[0].angle"), (8, 9));
        // An index past the end: the list.
        assert_eq!(at("obstacles[7]"), (7, 16));
        assert_eq!(at("nothing"), (3, 1));
    }

    #[test]
    fn refuses_what_is_no_path_and_text_with_no_value() {
        assert_eq!(locate(TEXT, "a[x]"), None);
        assert_eq!(locate("// only a comment", "steps"), None);
        assert_eq!(segments("a[1][2].b"), {
            use Segment::*;
            Some(vec![Field("a"), Index(1), Index(2), Field("b")])
        });
    }
}
