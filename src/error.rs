//! Library error type. Input errors name the field, the offending value and the rule it breaks.

use std::path::PathBuf;

/// Result alias used throughout the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong in gearsweep's library code.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A user-supplied value breaks a rule. `field` is the dotted input path.
    #[error("invalid input: `{field}` = {value}: {rule}")]
    Input {
        /// Dotted path of the input field, e.g. `operating.backlash_um`.
        field: String,
        /// The offending value as the user wrote it (or as resolved).
        value: String,
        /// The rule that was broken, in words.
        rule: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The underlying I/O error.
        source: std::io::Error,
    },
    /// A file could not be parsed.
    #[error("{path}: {message}")]
    Parse {
        /// The file concerned.
        path: PathBuf,
        /// What the parser said.
        message: String,
    },
    /// The GPU backend failed (no adapter, device lost, shader error, ...).
    #[error("GPU: {0}")]
    Gpu(String),
    /// The run was cancelled (Ctrl-C); completed work is on disk.
    #[error("cancelled")]
    Cancelled,
    /// Anything else, with a message.
    #[error("{0}")]
    Other(String),
}

impl Error {
    /// Builds an [`Error::Input`].
    pub fn input(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        rule: impl Into<String>,
    ) -> Self {
        Error::Input {
            field: field.into(),
            value: value.to_string(),
            rule: rule.into(),
        }
    }

    /// A form error of a document `doc` read from `path` (an unknown key, a wrong type), as
    /// its deserializer `message` says it: an [`Error::Input`] naming the dotted field where
    /// the message tells it (`… in `operating.load_n_per_mm``; an unknown key is the table's
    /// path plus the key), the value there and the rule (with the file, `<dict>` for a
    /// Python dict); else an [`Error::Parse`].
    pub fn form(path: &std::path::Path, doc: &toml::Value, message: &str) -> Self {
        let mut lines = message.trim_end().lines();
        let first = lines.next().unwrap_or("").trim().to_string();
        let loc = lines
            .last()
            .and_then(|l| l.trim().strip_prefix("in `"))
            .and_then(|l| l.strip_suffix('`'))
            .map(str::to_string);
        let unknown = first.strip_prefix("unknown field `").and_then(|r| {
            let (key, rest) = r.split_once('`')?;
            Some((
                key.to_string(),
                rest.trim_start_matches(',').trim().to_string(),
            ))
        });
        let (field, rule) = match (unknown, loc) {
            (Some((key, rest)), loc) => (
                loc.map_or(key.clone(), |l| format!("{l}.{key}")),
                format!("unknown key; {rest}"),
            ),
            (None, Some(loc)) => (loc, first.clone()),
            (None, None) => {
                return Error::Parse {
                    path: path.into(),
                    message: message.to_string(),
                }
            }
        };
        let value = lookup(doc, &field).map_or_else(|| "(missing)".to_string(), |v| v.to_string());
        Error::Input {
            field,
            value,
            rule: format!("{rule} (in {})", path.display()),
        }
    }

    /// Builds an [`Error::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}

/// The value at a dotted path (`a.b[1].c`) of a document, where there is one.
fn lookup<'a>(doc: &'a toml::Value, dotted: &str) -> Option<&'a toml::Value> {
    let mut v = doc;
    for part in dotted.split('.') {
        let (name, idx) = match part.split_once('[') {
            Some((n, i)) => (n, i.trim_end_matches(']').parse::<usize>().ok()),
            None => (part, None),
        };
        if !name.is_empty() {
            v = v.get(name)?;
        }
        if let Some(i) = idx {
            v = v.get(i)?;
        }
    }
    Some(v)
}

/// A number as a message shows it: the shortest round-trip decimal, or scientific notation
/// where that would be long (`1e300`, not 301 digits).
pub fn num(x: f64) -> String {
    let plain = format!("{x}");
    if plain.len() > 16 {
        format!("{x:e}")
    } else {
        plain
    }
}

/// Returns an input error unless `value` is finite and strictly positive.
pub fn require_positive(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::input(
            field,
            num(value),
            "must be a finite number > 0",
        ))
    }
}

/// Returns an input error unless `value` is finite and >= 0.
pub fn require_non_negative(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(Error::input(
            field,
            num(value),
            "must be a finite number >= 0",
        ))
    }
}
