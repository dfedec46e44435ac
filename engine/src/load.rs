//! Reading and writing model files (RON). Errors say `file:line:col: what was expected`.

use crate::diagram::Diagram;
use crate::error::{Error, Result};
use ron::extensions::Extensions;
use std::path::Path;

fn options() -> ron::Options {
    ron::Options::default().with_default_extension(Extensions::IMPLICIT_SOME)
}

/// Parses a model from RON text; `source` names it in messages.
pub fn parse_diagram(text: &str, source: &str) -> Result<Diagram> {
    if text.trim().is_empty()
        || text
            .lines()
            .all(|l| l.trim().is_empty() || l.trim_start().starts_with("//"))
    {
        return Err(Error::Load(format!("{source}: empty model file (expected `Model(...)` or `(name: ..., blocks: {{...}}, ...)`)")));
    }
    if text.contains('\0') {
        return Err(Error::Load(format!(
            "{source}: not a text model file (binary data)"
        )));
    }
    let body = strip_model_tag(text);
    let mut d: Diagram = options().from_str(&body).map_err(|e| {
        Error::Load(format!(
            "{source}:{}:{}: {}",
            e.span.start.line, e.span.start.col, e.code
        ))
    })?;
    d.header = leading_comment(text);
    Ok(d)
}

/// Loads a model file.
pub fn load_diagram(path: &Path) -> Result<Diagram> {
    let bytes = std::fs::read(path)
        .map_err(|e| Error::Load(format!("{}: cannot read: {e}", path.display())))?;
    let text = String::from_utf8(bytes).map_err(|_| {
        Error::Load(format!(
            "{}: not a text model file (invalid UTF-8)",
            path.display()
        ))
    })?;
    parse_diagram(&text, &path.display().to_string())
}

/// Renders a model as RON, with its header comment.
pub fn to_ron(d: &Diagram) -> Result<String> {
    let pretty = ron::ser::PrettyConfig::new()
        .struct_names(false)
        .indentor("    ".to_string())
        .compact_arrays(true);
    let body = options()
        .to_string_pretty(d, pretty)
        .map_err(|e| Error::Usage(format!("cannot serialise model '{}': {e}", d.name)))?;
    let mut out = String::new();
    for line in d.header.lines() {
        out.push_str(line);
        out.push('\n');
    }
    out.push_str("#![enable(implicit_some)]\nModel");
    out.push_str(&body);
    out.push('\n');
    Ok(out)
}

/// Saves a model atomically (temporary file, then rename): a failed save leaves any
/// existing file untouched.
pub fn save_diagram(d: &Diagram, path: &Path) -> Result<()> {
    let text = to_ron(d)?;
    crate::atomic_file::atomic_write(path, text.as_bytes())
}

/// Accepts an optional `Model` struct name before the opening parenthesis, and the
/// `#![enable(...)]` attribute line, keeping line numbers intact.
fn strip_model_tag(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut done = false;
    for line in text.split_inclusive('\n') {
        let t = line.trim_start();
        if !done && t.starts_with("#![") {
            out.push('\n');
            continue;
        }
        if !done && t.starts_with("Model") {
            out.push_str(&line.replacen("Model", "     ", 1));
            done = true;
            continue;
        }
        if !done && !t.is_empty() && !t.starts_with("//") {
            done = true;
        }
        out.push_str(line);
    }
    out
}

fn leading_comment(text: &str) -> String {
    text.lines()
        .take_while(|l| l.trim_start().starts_with("//"))
        .map(|l| format!("{l}\n"))
        .collect()
}

/// The 1-based line of the first occurrence of `needle` (for pointing errors at a file).
pub fn line_of(text: &str, needle: &str) -> Option<usize> {
    text.lines().position(|l| l.contains(needle)).map(|i| i + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = r#"// A tiny model
// second header line
Model(
    name: "tiny",
    parameters: {
        "k": (value: 2.0, unit: "", bounds: (1.0, 3.0)),
    },
    inports: [(name: "u", quantity: signal)],
    outports: [(name: "y", from: "g.y")],
    blocks: {
        "g": (kind: "gain", params: {"k": "k"}),
    },
    wires: [(from: "u", to: ["g.u"])],
)
"#;

    #[test]
    fn parses_and_round_trips() {
        let d = parse_diagram(SMALL, "tiny.ron").unwrap();
        assert_eq!(d.name, "tiny");
        assert_eq!(d.parameters["k"].bounds, Some((1.0, 3.0)));
        assert!(d.header.contains("second header line"));
        let text = to_ron(&d).unwrap();
        let again = parse_diagram(&text, "again.ron").unwrap();
        assert_eq!(d, again);
        assert_eq!(
            text,
            to_ron(&again).unwrap(),
            "save of a saved file is identical"
        );
    }

    #[test]
    fn errors_give_file_line_and_column() {
        let broken = SMALL.replace("quantity: signal)]", "quantity: signal]");
        let e = parse_diagram(&broken, "tiny.ron").unwrap_err().to_string();
        assert!(e.starts_with("tiny.ron:8:"), "{e}");
        let e = parse_diagram("", "empty.ron").unwrap_err().to_string();
        assert!(e.contains("empty model file"), "{e}");
        let e = parse_diagram(&SMALL.replace("name: \"tiny\"", "name: 3"), "t.ron")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("t.ron:4:"), "{e}");
        let e = parse_diagram(&SMALL.replace("wires", "wirez"), "t.ron")
            .unwrap_err()
            .to_string();
        assert!(e.contains("wirez"), "{e}");
    }

    #[test]
    fn lists_take_expressions_and_other_values_are_named() {
        let with_list = SMALL.replace(r#"{"k": "k"}"#, r#"{"k": "k", "den": ["1/w_c", 1.0]}"#);
        let d = parse_diagram(&with_list, "tiny.ron").unwrap();
        let den = &d.blocks["g"].params["den"];
        assert_eq!(den, &crate::ParamValue::Text("[1/w_c, 1]".into()));
        let scope: crate::expr::Scope = [("w_c".to_string(), 4.0)].into_iter().collect();
        let values = d.blocks["g"].params.clone();
        let p = crate::Params::new(&values, &scope);
        assert_eq!(p.list("den", &[], "s^k", "").unwrap(), vec![0.25, 1.0]);
        let bad = SMALL.replace(r#"{"k": "k"}"#, r#"{"k": {"a": 1}}"#);
        let e = parse_diagram(&bad, "tiny.ron").unwrap_err().to_string();
        assert!(e.contains("a list of numbers or expressions"), "{e}");
    }
}
