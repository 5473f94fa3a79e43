//! The two errors a caller shows as bad input rather than as a failure: both print as one
//! line, and the command line exits with code 2 for them (1 for every other error).

use std::fmt;

/// Arguments that parse but do not fit together (`--seeds` with `--param seed=…`, a
/// parameter given twice): one line, exit code 2 like clap's own usage errors, nothing
/// written.
#[derive(Debug)]
pub struct UsageError(pub String);

impl fmt::Display for UsageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

/// An input file whose content cannot be used (a bad line, data that determine
/// nothing): one line naming the file (and line), exit code 2, nothing written.
#[derive(Debug)]
pub struct InputError(pub String);

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for InputError {}
