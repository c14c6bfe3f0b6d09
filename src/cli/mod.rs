//! One module per subcommand.

pub mod bench;
pub mod info;

/// Errors the CLI reports: the library's, or its own about files and arguments.
pub type CliResult<T = ()> = Result<T, Box<dyn std::error::Error>>;
