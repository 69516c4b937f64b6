//! Strokes files (`--edits strokes.json`): JSON text into the library's scripted strokes,
//! with the file named in every error.

use std::path::Path;
use strata::edit::script::{self, ScriptedStroke};

#[derive(Debug, thiserror::Error)]
pub enum ScriptError {
    #[error("cannot read the strokes file `{path}`: {reason}")]
    Read { path: String, reason: String },
    #[error("the strokes file `{path}` is not a valid list of strokes: {reason}")]
    Parse { path: String, reason: String },
    #[error("stroke {index} of `{path}` is not valid: it needs {why}")]
    Invalid { path: String, index: usize, why: String },
}

/// Parses a script; `path` names it in errors.
pub fn parse(text: &str, path: &str) -> Result<Vec<ScriptedStroke>, ScriptError> {
    let strokes: Vec<ScriptedStroke> =
        serde_json::from_str(text).map_err(|e| ScriptError::Parse { path: path.into(), reason: e.to_string() })?;
    script::check(&strokes).map_err(|(index, why)| ScriptError::Invalid { path: path.into(), index, why })?;
    Ok(strokes)
}

/// Reads and parses a strokes file.
pub fn load(path: &Path) -> Result<Vec<ScriptedStroke>, ScriptError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ScriptError::Read { path: name.clone(), reason: e.to_string() })?;
    parse(&text, &name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;
    use strata::edit::brush::BrushShape;

    #[test]
    fn a_script_parses_with_defaults() {
        let s = parse(r#"[{"mode": "dig", "centre": [1, 2, 3], "radius": 8}, {"mode": "flatten", "shape": "cube", "centre": [0, 0, 0], "radius": 4, "steps": 3, "normal": [0, 2, 0]}]"#, "s.json")
            .expect("valid");
        assert_eq!((s[0].shape, s[0].strength, s[0].steps), (BrushShape::Sphere, 1.0, 1));
        let dabs = s[1].dabs();
        assert_eq!(dabs.len(), 3);
        assert_eq!(dabs[0].plane.map(|p| p.normal), Some(Vec3::Y));
    }

    #[test]
    fn bad_scripts_name_the_problem_in_one_sentence() {
        let cases = [
            (r#"[{"mode": "dgi", "centre": [0, 0, 0], "radius": 8}]"#, "unknown variant `dgi`"),
            (r#"[{"mode": "dig", "centre": [0, 0], "radius": 8}]"#, "not a valid list"),
            (
                r#"[{"mode": "dig", "centre": [0, 0, 0], "radius": 80}]"#,
                "stroke 1 of `s.json` is not valid: it needs a radius from 1 to 32",
            ),
            (r#"[{"mode": "dig", "centre": [0, 0, 0], "radius": 8, "steps": 0}]"#, "from 1 to 10000 steps"),
            (r#"[{"mode": "dig", "centre": [0, 0, 0], "radius": 8, "strength": -1}]"#, "a strength above 0"),
            (r#"[{"mode": "dig", "centre": [0, 0, 1e300], "radius": 8}]"#, "a centre within"),
            (r#"[{"mode": "flatten", "centre": [0, 0, 0], "radius": 8, "normal": [0, 0, 0]}]"#, "non-zero normal"),
            (r#"[{"mode": "dig", "centre": [0, 0, 0], "radius": 8, "colour": 3}]"#, "unknown field `colour`"),
            (r#"{"mode": "dig"}"#, "not a valid list"),
            ("", "not a valid list"),
        ];
        for (text, expected) in cases {
            let e = parse(text, "s.json").expect_err(text).to_string();
            assert!(e.contains(expected), "{text}: {e}");
            assert!(!e.contains('\n'), "{e}");
        }
    }
}
