//! The one error type of the crate: every failure names the file (when there is one) and the problem.

use std::path::PathBuf;

/// What went wrong, with enough context for a user to fix it.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file was read but its content is not valid for its format.
    #[error("{}: {message}", path.display())]
    Parse { path: PathBuf, message: String },
    /// The geometry is readable but unusable: empty, open, self-intersecting, NaN, degenerate...
    #[error("{}: {message}", path.display())]
    InvalidInput { path: PathBuf, message: String },
    /// Geometry handed in through the library API is unusable.
    #[error("invalid geometry: {0}")]
    Geometry(String),
    /// The mesher's output broke an invariant (DESIGN.md §3); the problems say which.
    /// The `_unchecked` meshing calls return such a mesh instead.
    #[error("the mesh failed its invariant check: {}", .0.join("; "))]
    InvalidMesh(Vec<String>),
    /// An option is out of range or two options contradict each other.
    #[error("invalid option: {0}")]
    Options(String),
    /// The run would make more elements than the limit allows (see [`crate::limits`]).
    #[error("{0}")]
    TooLarge(String),
    /// A stage of the pipeline failed or broke its contract (`docs/architecture.md`): a
    /// system returned an error or panicked, or what the stage must leave for the next ones is
    /// missing. Names the stage and what went wrong.
    #[error("stage {stage}: {message}")]
    Stage {
        stage: &'static str,
        message: String,
    },
}

impl Error {
    /// Attaches a path to a [`Error::Geometry`] or [`Error::InvalidMesh`] error found while
    /// meshing a file's content, or to a [`Error::TooLarge`] refusal.
    pub fn in_file(self, path: impl Into<PathBuf>) -> Error {
        match self {
            Error::Geometry(message) => Error::InvalidInput {
                path: path.into(),
                message,
            },
            invalid @ Error::InvalidMesh(_) => Error::InvalidInput {
                path: path.into(),
                message: invalid.to_string(),
            },
            Error::TooLarge(message) => {
                Error::TooLarge(format!("{}: {message}", path.into().display()))
            }
            other => other,
        }
    }
}

/// Result with the crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
