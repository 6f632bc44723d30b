//! Scenario errors. A user error names the file, the line, the key, the value and what is
//! allowed: `scenarios/quickstart.toml:14: contact[0].kn = "1e5 N": expected a stiffness …`.

use std::fmt;
use thiserror::Error;
use tilth_engine::EngineError;

/// A problem at one place in a scenario file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Located {
    /// The file as given by the user.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column (in characters).
    pub column: usize,
    /// Key path such as `contact[0].kn`; empty for the whole file.
    pub key: String,
    /// The offending value as written in the file, when there is one.
    pub value: Option<String>,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl fmt::Display for Located {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: ", self.file, self.line)?;
        match (&self.value, self.key.is_empty()) {
            (Some(v), false) => write!(f, "{} = {}: ", self.key, v)?,
            (Some(v), true) => write!(f, "{}: ", v)?,
            (None, false) => write!(f, "{}: ", self.key)?,
            (None, true) => {}
        }
        f.write_str(&self.message)
    }
}

#[derive(Debug, Error)]
pub enum SceneError {
    /// The scenario file could not be read.
    #[error("cannot read scenario file {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// A mistake in the scenario, with its place in the file.
    #[error("{0}")]
    Scenario(Box<Located>),
    /// The engine refused the set-up or the run failed (blow-up); its message is kept as is.
    #[error("{context}: {source}")]
    Engine {
        context: String,
        #[source]
        source: EngineError,
    },
}

impl SceneError {
    /// The located scenario problem, if this is one.
    pub fn located(&self) -> Option<&Located> {
        match self {
            SceneError::Scenario(l) => Some(l),
            _ => None,
        }
    }
}

/// 1-based (line, column) of byte offset `at` in `text`.
pub fn line_col(text: &str, at: usize) -> (usize, usize) {
    let at = at.min(text.len());
    let at = (0..=at).rev().find(|&i| text.is_char_boundary(i)).unwrap_or(0);
    let before = &text[..at];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map(|l| l.chars().count()).unwrap_or(0) + 1;
    (line, col)
}

/// Turns serde's wording into the scenario's: `unknown field `x`, expected one of `a`, `b``
/// becomes `unknown key 'x'; allowed keys: a, b`.
pub(crate) fn reword(message: &str) -> String {
    let ticks = |s: &str| -> Vec<String> { s.split('`').skip(1).step_by(2).map(str::to_string).collect() };
    if let Some(rest) = message.strip_prefix("unknown field ") {
        let names = ticks(rest);
        if let Some((key, allowed)) = names.split_first() {
            if allowed.is_empty() {
                return format!("unknown key '{key}'; this table takes no keys");
            }
            return format!("unknown key '{key}'; allowed keys: {}", allowed.join(", "));
        }
    }
    if let Some(rest) = message.strip_prefix("unknown variant ") {
        let names = ticks(rest);
        if let Some((v, allowed)) = names.split_first() {
            let allowed: Vec<String> = allowed.iter().map(|a| format!("\"{a}\"")).collect();
            return format!("unknown value \"{v}\"; allowed: {}", allowed.join(", "));
        }
    }
    if let Some(rest) = message.strip_prefix("missing field ") {
        if let Some(key) = ticks(rest).first() {
            return format!("missing required key '{key}'");
        }
    }
    let mut m = message.to_string();
    for (serde_word, ours) in [
        ("expected u64", "expected a whole number ≥ 0"),
        ("expected u32", "expected a whole number ≥ 0 (at most 4294967295)"),
        ("expected a boolean", "expected true or false"),
    ] {
        m = m.replace(serde_word, ours);
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_and_columns() {
        let t = "a = 1\nbb = 2\n";
        assert_eq!(line_col(t, 0), (1, 1));
        assert_eq!(line_col(t, 6), (2, 1));
        assert_eq!(line_col(t, 11), (2, 6));
    }

    #[test]
    fn rewording() {
        assert_eq!(
            reword("unknown field `densty`, expected one of `name`, `density`, `damp`"),
            "unknown key 'densty'; allowed keys: name, density, damp"
        );
        assert_eq!(reword("unknown field `x`, expected `a` or `b`"), "unknown key 'x'; allowed keys: a, b");
        assert_eq!(
            reword("unknown variant `lin`, expected `linear` or `linearpbond`"),
            "unknown value \"lin\"; allowed: \"linear\", \"linearpbond\""
        );
        assert_eq!(reword("missing field `name`"), "missing required key 'name'");
    }
}
