//! Errors of a scenario: bad files (with file, line and field), bad input, failed output.

use std::fmt;

/// Why a scenario could not be read, or a run could not start or write its outputs.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum ScenarioError {
    /// TOML that does not parse or does not fit the format; `span` is a byte range.
    Parse {
        /// What toml said.
        message: String,
        /// Where, as a byte range of the source.
        span: Option<std::ops::Range<usize>>,
    },
    /// A value out of range, by its dotted path in the scenario.
    Field {
        /// E.g. `follower.gains.k_d`.
        path: String,
        /// What is wrong with it.
        message: String,
    },
    /// Bad input with a complete message (unknown scenario, a located file error, a bad option).
    Input(String),
    /// An output file could not be written.
    Output(String),
}

impl ScenarioError {
    /// A field error.
    pub fn field(path: &str, message: impl Into<String>) -> Self {
        ScenarioError::Field {
            path: path.to_string(),
            message: message.into(),
        }
    }

    /// True for errors of the user's input (exit code 2), false for output failures.
    pub fn is_input(&self) -> bool {
        !matches!(self, ScenarioError::Output(_))
    }

    /// The error with its origin (a file name) and, where the source tells, its line:
    /// `file:line: field: message`.
    pub fn located(self, origin: &str, source: &str) -> ScenarioError {
        match self {
            ScenarioError::Parse { message, span } => {
                let message = message.trim().replace('\n', " ");
                match span {
                    Some(s) => {
                        let (line, col) = line_col(source, s.start);
                        ScenarioError::Input(format!("{origin}:{line}:{col}: {message}"))
                    }
                    None => ScenarioError::Input(format!("{origin}: {message}")),
                }
            }
            ScenarioError::Field { path, message } => match key_offset(source, &path) {
                Some(offset) => {
                    let (line, _) = line_col(source, offset);
                    ScenarioError::Input(format!("{origin}:{line}: {path}: {message}"))
                }
                None => {
                    ScenarioError::Input(format!("{origin}: {path} (default value): {message}"))
                }
            },
            other => other,
        }
    }
}

/// 1-based line and column of a byte offset.
fn line_col(source: &str, offset: usize) -> (usize, usize) {
    let before = source.get(..offset).unwrap_or(source);
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// Byte offset of the deepest key of a dotted path that the source spells out; a key may
/// index an array of tables, as in `followers[2].gains.k_d`.
fn key_offset(source: &str, path: &str) -> Option<usize> {
    let root = toml::de::DeTable::parse(source).ok()?;
    let mut table = root.get_ref();
    let mut found = None;
    for part in path.split('.') {
        let (key, index) = match part.split_once('[') {
            Some((k, rest)) => (
                k,
                rest.strip_suffix(']').and_then(|i| i.parse::<usize>().ok()),
            ),
            None => (part, None),
        };
        let (k, v) = table.iter().find(|(k, _)| k.get_ref().as_ref() == key)?;
        found = Some(k.span().start);
        let mut value = v.get_ref();
        if let (Some(i), toml::de::DeValue::Array(items)) = (index, value) {
            let item = items.get(i)?;
            found = Some(item.span().start);
            value = item.get_ref();
        }
        match value {
            toml::de::DeValue::Table(t) => table = t,
            _ => break,
        }
    }
    found
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScenarioError::Parse { message, .. } => {
                write!(f, "{}", message.trim().replace('\n', " "))
            }
            ScenarioError::Field { path, message } => write!(f, "{path}: {message}"),
            ScenarioError::Input(m) | ScenarioError::Output(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for ScenarioError {}

/// `Ok` when `ok`, else the error of the field at `path` with `message`.
pub(crate) fn check(path: &str, ok: bool, message: impl Into<String>) -> Result<(), ScenarioError> {
    if ok {
        Ok(())
    } else {
        Err(ScenarioError::field(path, message))
    }
}

/// A field error from the core: its dotted path in the file and what is wrong.
pub(crate) fn field<T>(path: &str, r: Result<T, lf_core::Error>) -> Result<T, ScenarioError> {
    r.map_err(|e| ScenarioError::field(path, e.to_string()))
}

/// `Ok` when `ok`, else the error `error` makes. For the checks made once a robot: their
/// paths and messages are formatted only when they fail (validating a 10,000-robot file
/// formatted about 180,000 strings that no one read).
pub(crate) fn ensure(ok: bool, error: impl FnOnce() -> ScenarioError) -> Result<(), ScenarioError> {
    if ok { Ok(()) } else { Err(error()) }
}

/// [`field`] with its path formatted only if `r` is an error.
pub(crate) fn field_at<T>(
    path: impl FnOnce() -> String,
    r: Result<T, lf_core::Error>,
) -> Result<T, ScenarioError> {
    r.map_err(|e| ScenarioError::field(&path(), e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_errors_are_located_by_line() {
        let source = "name = \"x\"\n[follower]\ngains = { k_d = -1.0 }\n";
        let e = ScenarioError::field("follower.gains.k_d", "must be positive")
            .located("s.toml", source);
        assert_eq!(
            e,
            ScenarioError::Input("s.toml:3: follower.gains.k_d: must be positive".into())
        );
        let e = ScenarioError::field("noise.quantum", "must be >= 0").located("s.toml", source);
        assert_eq!(
            e,
            ScenarioError::Input("s.toml: noise.quantum (default value): must be >= 0".into())
        );
    }
}
