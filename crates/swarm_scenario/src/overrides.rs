//! `--set PATH=VALUE`: overriding any scenario field by its path.
//!
//! A path names fields with dots and list entries with brackets, as in
//! `vehicles[0].pose.x` or `world.boundary`. The scenario is turned into a JSON tree, the
//! value is put at the path, and the tree is turned back into a [`RawScenario`], so every
//! override passes through the same schema checks as the file itself.

use serde_json::Value;

use crate::error::{ScenarioError, ValueError, shown};
use crate::raw::RawScenario;

/// One parsed override.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// The text as given, for messages.
    pub spec: String,
    path: Vec<Segment>,
    value: Value,
}

/// Whether field path `inner` lies strictly inside `outer` (`vehicles[0].gain` inside
/// `vehicles[0]` or `vehicles`).
pub(crate) fn path_inside(outer: &str, inner: &str) -> bool {
    inner
        .strip_prefix(outer)
        .is_some_and(|rest| rest.starts_with(['.', '[']))
}

#[derive(Clone, Debug, PartialEq)]
enum Segment {
    Field(String),
    Index(usize),
}

impl Override {
    /// Parses `PATH=VALUE`.
    ///
    /// The value is an integer, a float, `true`/`false`, a quoted string, or a bare word,
    /// which names an enum variant (`Torus`) or a string.
    pub fn parse(spec: &str) -> Result<Self, ScenarioError> {
        let fail = |message: String| ScenarioError::Override {
            spec: spec.to_string(),
            message,
        };
        let (path, value) = spec
            .split_once('=')
            .ok_or_else(|| fail("expected PATH=VALUE".to_string()))?;
        let path = parse_path(path.trim()).map_err(&fail)?;
        let value = parse_value(value.trim()).map_err(&fail)?;
        Ok(Override {
            spec: spec.to_string(),
            path,
            value,
        })
    }

    /// An override of `path` with a value already in the tree's form, described by `spec`.
    pub fn with_value(path: &str, value: Value, spec: String) -> Result<Self, ScenarioError> {
        let path = parse_path(path.trim()).map_err(|message| ScenarioError::Override {
            spec: spec.clone(),
            message,
        })?;
        Ok(Override { spec, path, value })
    }

    /// Parses a value written as on the command line (`0.5`, `Torus`, `Gaussian(sigma: 1)`).
    pub fn parse_value(text: &str) -> Result<Value, ValueError> {
        parse_value(text.trim()).map_err(ValueError)
    }

    /// The override's path as written.
    pub fn path_string(&self) -> String {
        let mut out = String::new();
        for seg in &self.path {
            match seg {
                Segment::Field(name) if out.is_empty() => out.push_str(name),
                Segment::Field(name) => {
                    out.push('.');
                    out.push_str(name)
                }
                Segment::Index(i) => out.push_str(&format!("[{i}]")),
            }
        }
        out
    }
}

fn parse_path(path: &str) -> Result<Vec<Segment>, String> {
    if path.is_empty() {
        return Err("the path is empty".to_string());
    }
    let mut segments = Vec::new();
    for part in path.split('.') {
        let (name, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(format!("{} is not a field name", shown(part)));
        }
        segments.push(Segment::Field(name.to_string()));
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .ok_or_else(|| format!("unclosed `[` in `{part}`"))?;
            let index: usize = rest[1..close]
                .parse()
                .map_err(|_| format!("`{}` is not a list index", &rest[1..close]))?;
            segments.push(Segment::Index(index));
            rest = &rest[close + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return Err(format!("unexpected {} in {}", shown(rest), shown(part)));
            }
        }
    }
    Ok(segments)
}

fn parse_value(text: &str) -> Result<Value, String> {
    let mut parser = ValueParser {
        text,
        pos: 0,
        depth: 0,
    };
    let value = parser.value()?;
    parser.skip_space();
    if parser.pos != text.len() {
        return Err(format!(
            "unexpected {} after the value",
            shown(&text[parser.pos..])
        ));
    }
    Ok(value)
}

/// The deepest nesting a `--set` value may have.
const MAX_VALUE_DEPTH: usize = 16;

/// A small parser for `--set` values: numbers, booleans, strings, variant names, and
/// structures written as in RON: `(x: 1.0, y: 2.0)`, `Gaussian(sigma: 0.5)`, `[1, 2]`.
struct ValueParser<'a> {
    text: &'a str,
    pos: usize,
    depth: usize,
}

impl ValueParser<'_> {
    fn rest(&self) -> &str {
        &self.text[self.pos..]
    }

    fn skip_space(&mut self) {
        let trimmed = self.rest().trim_start();
        self.pos = self.text.len() - trimmed.len();
    }

    fn eat(&mut self, c: char) -> bool {
        self.skip_space();
        if self.rest().starts_with(c) {
            self.pos += c.len_utf8();
            true
        } else {
            false
        }
    }

    fn ident(&mut self) -> Option<String> {
        self.skip_space();
        let len = self
            .rest()
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .unwrap_or(self.rest().len());
        if len == 0 || self.rest().starts_with(|c: char| c.is_ascii_digit()) {
            return None;
        }
        let id = self.rest()[..len].to_string();
        self.pos += len;
        Some(id)
    }

    fn value(&mut self) -> Result<Value, String> {
        self.depth += 1;
        if self.depth > MAX_VALUE_DEPTH {
            return Err(format!(
                "the value nests deeper than {MAX_VALUE_DEPTH} levels"
            ));
        }
        let res = self.value_inner();
        self.depth -= 1;
        res
    }

    fn value_inner(&mut self) -> Result<Value, String> {
        self.skip_space();
        if self.rest().is_empty() {
            return Err("the value is empty".to_string());
        }
        if self.eat('"') {
            let end = self.rest().find('"').ok_or("unclosed string")?;
            let s = self.rest()[..end].to_string();
            self.pos += end + 1;
            return Ok(Value::String(s));
        }
        if self.eat('[') {
            let mut items = Vec::new();
            while !self.eat(']') {
                items.push(self.value()?);
                if !self.eat(',') && !self.rest().trim_start().starts_with(']') {
                    return Err("expected `,` or `]` in a list".to_string());
                }
            }
            return Ok(Value::Array(items));
        }
        if self.rest().starts_with('(') {
            return self.fields();
        }
        if let Some(id) = self.ident() {
            return match id.as_str() {
                "true" => Ok(Value::Bool(true)),
                "false" => Ok(Value::Bool(false)),
                "NaN" | "inf" => Err(format!("`{id}` is not a finite number")),
                _ if self.rest().trim_start().starts_with('(') => {
                    let inner = self.fields()?;
                    let mut map = serde_json::Map::new();
                    map.insert(id, inner);
                    Ok(Value::Object(map))
                }
                _ => Ok(Value::String(id)),
            };
        }
        let len = self
            .rest()
            .find(|c: char| !(c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '+' | '_')))
            .unwrap_or(self.rest().len());
        let word = &self.rest()[..len];
        let number = if let Ok(i) = word.parse::<u64>() {
            Value::from(i)
        } else if let Ok(i) = word.parse::<i64>() {
            Value::from(i)
        } else if let Ok(f) = word.parse::<f64>() {
            if !f.is_finite() {
                return Err(format!("`{word}` is not a finite number"));
            }
            Value::from(f)
        } else {
            // A name that starts with a digit (a kind such as 2b) reads as a bad number.
            let hint = if word.starts_with(|c: char| c.is_ascii_digit())
                && word.contains(|c: char| c.is_ascii_alphabetic())
            {
                format!(
                    "; a name is written in quotes, as in PATH='\"{word}\"' (quoted for the shell too)"
                )
            } else {
                String::new()
            };
            return Err(format!(
                "{} is not a number, boolean, string, variant name or structure{hint}",
                shown(self.rest())
            ));
        };
        self.pos += len;
        Ok(number)
    }

    /// `(name: value, …)`.
    fn fields(&mut self) -> Result<Value, String> {
        if !self.eat('(') {
            return Err("expected `(`".to_string());
        }
        let mut map = serde_json::Map::new();
        while !self.eat(')') {
            let key = self
                .ident()
                .ok_or_else(|| format!("expected a field name at {}", shown(self.rest())))?;
            if !self.eat(':') {
                return Err(format!("expected `:` after `{key}`"));
            }
            let value = self.value()?;
            map.insert(key, value);
            if !self.eat(',') && !self.rest().trim_start().starts_with(')') {
                return Err("expected `,` or `)` between fields".to_string());
            }
        }
        Ok(Value::Object(map))
    }
}

/// Applies overrides in order.
pub fn apply_overrides(
    raw: &RawScenario,
    overrides: &[Override],
) -> Result<RawScenario, ScenarioError> {
    if overrides.is_empty() {
        return Ok(raw.clone());
    }
    let mut tree = serde_json::to_value(raw).map_err(|e| ScenarioError::Override {
        spec: String::new(),
        message: format!("the scenario cannot be edited: {e}"),
    })?;
    for ov in overrides {
        let fail = |message: String| ScenarioError::Override {
            spec: ov.spec.clone(),
            message,
        };
        let slot = locate(&mut tree, &ov.path).map_err(&fail)?;
        *slot = ov.value.clone();
        // Check each override on its own, so an error names the one at fault.
        if let Err(e) = serde_path_to_error::deserialize::<_, RawScenario>(&tree) {
            return Err(fail(format!("{} (at `{}`)", e.inner(), e.path())));
        }
    }
    serde_json::from_value(tree).map_err(|e| ScenarioError::Override {
        spec: String::new(),
        message: e.to_string(),
    })
}

fn locate<'a>(tree: &'a mut Value, path: &[Segment]) -> Result<&'a mut Value, String> {
    let mut node = tree;
    let mut walked = String::new();
    for seg in path {
        let here = if walked.is_empty() {
            "the scenario".to_string()
        } else {
            format!("`{walked}`")
        };
        node = match seg {
            Segment::Field(name) => {
                if node.is_null() {
                    *node = Value::Object(Default::default());
                }
                // An enum variant with fields is one key, its name, holding the fields; a
                // path may name a field of the variant directly, as in `field.sigma`.
                let variant = node.as_object().is_some_and(|map| {
                    map.len() == 1
                        && !map.contains_key(name)
                        && map
                            .keys()
                            .all(|k| k.starts_with(|c: char| c.is_ascii_uppercase()))
                        && map.values().all(Value::is_object)
                });
                if variant {
                    node = match node {
                        Value::Object(map) => match map.values_mut().next() {
                            Some(inner) => inner,
                            None => return Err(format!("{here} is empty")),
                        },
                        _ => return Err(format!("{here} has no fields")),
                    };
                }
                let map = node
                    .as_object_mut()
                    .ok_or_else(|| format!("{here} has no fields"))?;
                // An unset optional field is absent from the tree. A name that is no field at
                // all is inserted too, and the schema check that follows rejects it.
                map.entry(name.clone()).or_insert(Value::Null);
                if !walked.is_empty() {
                    walked.push('.');
                }
                walked.push_str(name);
                map.get_mut(name)
                    .ok_or_else(|| format!("{here} has no field `{name}`"))?
            }
            Segment::Index(i) => {
                let list = node
                    .as_array_mut()
                    .ok_or_else(|| format!("{here} is not a list"))?;
                let len = list.len();
                walked.push_str(&format!("[{i}]"));
                list.get_mut(*i)
                    .ok_or_else(|| format!("{here} has {len} entries, so [{i}] does not exist"))?
            }
        };
    }
    Ok(node)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_and_values_parse() {
        let ov = Override::parse("vehicles[0].pose.x=0.7").unwrap();
        assert_eq!(ov.path_string(), "vehicles[0].pose.x");
        assert_eq!(ov.value, Value::from(0.7));
        assert_eq!(
            Override::parse("world.boundary=Torus").unwrap().value,
            Value::from("Torus")
        );
        assert_eq!(
            Override::parse("steps=12").unwrap().value,
            Value::from(12u64)
        );
        assert!(Override::parse("steps").is_err());
        assert!(Override::parse("a[=1").is_err());
        assert!(Override::parse("x=NaN").is_err());
        assert!(Override::parse("x=inf").is_err());
        assert!(Override::parse(".x=1").is_err());
        let ov = Override::parse("sources[0].field=Gaussian(sigma: 0.5)").unwrap();
        assert_eq!(ov.value, serde_json::json!({"Gaussian": {"sigma": 0.5}}));
        let ov =
            Override::parse("world=(min: (x: 0, y: -1.5), max: (x: 2, y: 2), boundary: Torus)")
                .unwrap();
        assert_eq!(ov.value["min"]["y"], Value::from(-1.5));
        assert_eq!(
            Override::parse("a=[1, 2,]").unwrap().value,
            serde_json::json!([1, 2])
        );
        for bad in [
            "x=(a: 1",
            "x=Gaussian(sigma 1)",
            "x=1 2",
            "x=\"open",
            "x=[1",
            &format!("x={}", "[".repeat(40)),
        ] {
            assert!(Override::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn a_path_may_reach_into_an_enum_variant() {
        let text = "(steps: 1, seed: 0, sources: [(position: (x: 0.0, y: 0.0), field: Gaussian(sigma: 0.1))], vehicles: [])";
        let raw = crate::parse_scenario(std::path::Path::new("t.ron"), text.as_bytes()).unwrap();
        let changed = apply_overrides(
            &raw,
            &[Override::parse("sources[0].field.sigma=0.5").unwrap()],
        )
        .unwrap();
        assert_eq!(
            changed.sources[0].field,
            swarm_core::FieldShape::Gaussian { sigma: 0.5 }
        );
        let changed = apply_overrides(
            &raw,
            &[Override::parse("sources[0].field=InverseSquare(core: 0.2)").unwrap()],
        )
        .unwrap();
        assert_eq!(
            changed.sources[0].field,
            swarm_core::FieldShape::InverseSquare { core: 0.2 }
        );
        assert!(
            apply_overrides(
                &raw,
                &[Override::parse("sources[0].field.core=0.5").unwrap()]
            )
            .is_err()
        );
    }
}
