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
    /// The TOML does not match the schema.
    #[error("{origin}: {message}")]
    Parse {
        /// File or built-in name.
        origin: String,
        /// What TOML/serde said, including the key.
        message: String,
    },
    /// A value is out of its valid range or refers to something that does not exist.
    #[error("{origin}: `{key}`: {message}")]
    Invalid {
        /// File or built-in name.
        origin: String,
        /// Dotted key path, e.g. `box[2].size_m`.
        key: String,
        /// What was expected.
        message: String,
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
