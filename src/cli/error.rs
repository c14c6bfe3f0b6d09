//! What the commands return.

/// Errors the CLI reports: the libraries', or its own about files and arguments.
pub type CliResult<T = ()> = Result<T, Box<dyn std::error::Error>>;
