//! Scene errors: each names the file, the key and what was expected.

use thiserror::Error;

/// Why a scene could not be loaded.
#[derive(Debug, Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("{origin}: cannot read: {source}")]
    Read {
        /// File or built-in name.
        origin: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The text is not TOML, or the TOML does not match the schema.
    #[error("{origin}: {}{message}{}", position(*.line, *.column), key_suffix(.key.as_deref()))]
    Parse {
        /// File or built-in name.
        origin: String,
        /// 1-based line of the offending text, when known.
        line: Option<usize>,
        /// 1-based column (in characters) of the offending text, when known.
        column: Option<usize>,
        /// Dotted key path, e.g. `robot.plan[2].kind`, when known (not for syntax errors).
        key: Option<String>,
        /// What TOML/serde said, on one line.
        message: String,
    },
    /// A value is out of its valid range, refers to something that does not exist, or
    /// (for `mesh[i].path`) names a mesh file that cannot be read or parsed.
    #[error("{origin}: `{key}`: {message}")]
    Invalid {
        /// File or built-in name.
        origin: String,
        /// Dotted key path, e.g. `box[2].size_m`.
        key: String,
        /// What was expected.
        message: String,
    },
    /// A `generated:` name whose seed is not a whole number.
    #[error("`{name}`: expected a whole number from 0 to 2^64 − 1 after the `:`")]
    GeneratedSeed {
        /// The name asked for.
        name: String,
    },
    /// A generated room where no calibration circle keeps its clearance.
    #[error(
        "generated room {seed} has no calibration drive: no circle of radius ≥ {least_m} m keeps \
         {clearance_m} m from its walls and obstacles (the largest: {largest_m} m)"
    )]
    NoCalibrationCircle {
        /// The room's seed.
        seed: u64,
        /// The largest radius that clears them, m (0 when not even a point does).
        largest_m: f64,
        /// The least radius of a calibration circle, m.
        least_m: f64,
        /// The clearance kept, m.
        clearance_m: f64,
    },
    /// No built-in scene has this name, and it is not a file.
    #[error("no built-in scene `{name}` and no such file (built-ins: {known})")]
    Unknown {
        /// The name asked for.
        name: String,
        /// The built-in names.
        known: String,
    },
}

fn position(line: Option<usize>, column: Option<usize>) -> String {
    match (line, column) {
        (Some(line), Some(column)) => format!("line {line}, column {column}: "),
        (Some(line), None) => format!("line {line}: "),
        _ => String::new(),
    }
}

fn key_suffix(key: Option<&str>) -> String {
    key.map(|k| format!(" (key `{k}`)")).unwrap_or_default()
}

impl SceneError {
    /// The key the error is about, when it is known.
    pub fn key(&self) -> Option<&str> {
        match self {
            SceneError::Parse { key, .. } => key.as_deref(),
            SceneError::Invalid { key, .. } => Some(key),
            SceneError::Read { .. }
            | SceneError::Unknown { .. }
            | SceneError::GeneratedSeed { .. }
            | SceneError::NoCalibrationCircle { .. } => None,
        }
    }

    pub(crate) fn invalid(
        origin: &str,
        key: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        SceneError::Invalid {
            origin: origin.to_owned(),
            key: key.into(),
            message: message.into(),
        }
    }
}
