//! `--set PATH=VALUE`: overriding any scenario field by its path.
//!
//! A path names fields with dots and list entries with brackets, as in
//! `vehicles[0].pose.x` or `world.boundary`. The scenario is turned into a JSON tree, the
//! value is put at the path, and the tree is turned back into a [`RawScenario`], so every
//! override passes through the same schema checks as the file itself.

use serde_json::Value;

use crate::error::ScenarioError;
use crate::raw::RawScenario;

/// One parsed override.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// The text as given, for messages.
    pub spec: String,
    path: Vec<Segment>,
    value: Value,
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
            return Err(format!("`{part}` is not a field name"));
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
                return Err(format!("unexpected `{rest}` in `{part}`"));
            }
        }
    }
    Ok(segments)
}

fn parse_value(text: &str) -> Result<Value, String> {
    if text.is_empty() {
        return Err("the value is empty".to_string());
    }
    if let Ok(i) = text.parse::<u64>() {
        return Ok(Value::from(i));
    }
    if let Ok(i) = text.parse::<i64>() {
        return Ok(Value::from(i));
    }
    if let Ok(f) = text.parse::<f64>() {
        if !f.is_finite() {
            return Err(format!("`{text}` is not a finite number"));
        }
        return Ok(Value::from(f));
    }
    match text {
        "true" => return Ok(Value::Bool(true)),
        "false" => return Ok(Value::Bool(false)),
        _ => {}
    }
    if let Some(inner) = text.strip_prefix('"').and_then(|t| t.strip_suffix('"')) {
        return Ok(Value::String(inner.to_string()));
    }
    if text.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Ok(Value::String(text.to_string()));
    }
    Err(format!(
        "`{text}` is not a number, boolean, string or variant name"
    ))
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
    }
}
