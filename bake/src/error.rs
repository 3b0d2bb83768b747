//! The baker's errors, one variant per kind of failure, so a library user can match on
//! them; each says which file, field, stage or frame it is about.

use std::path::PathBuf;

use crate::pack::PackError;
use crate::sim::meshio::MeshError;
use crate::sim::SimError;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A scene file that does not parse or is inconsistent: the file and the key (and,
    /// where the TOML parser knows it, the line).
    #[error("{}: {message}", path.display())]
    Scene { path: PathBuf, message: String },
    /// A mesh file that cannot be read: the file and line.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// The scene's simulator could not be built from its mesh and material.
    #[error("{0}")]
    Setup(String),
    /// The simulator failed while doing `during` (a rest state, a walk, a script).
    #[error("{during}: {source}")]
    Simulation {
        during: String,
        #[source]
        source: SimError,
    },
    /// The tabulated portrait could not be packed.
    #[error(transparent)]
    Pack(#[from] PackError),
    /// The player refused a portrait or a call: what, and the player's status.
    #[error("{during}: {status}")]
    Player { during: String, status: quaver::Status },
    /// Reading or writing a file.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Sampled runs (walks, hits from rest) that a merge or a sweep needs are not in the
    /// checkpoint directory.
    #[error("{} are missing or unreadable in {}: sample them (bake the scene, or its shards) first", walks.join(", "), dir.display())]
    MissingWalks { dir: PathBuf, walks: Vec<String> },
    /// Inputs that do not belong together (a portrait of another scene, say).
    #[error("{0}")]
    Mismatch(String),
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub fn simulation(during: impl Into<String>, source: SimError) -> Self {
        Error::Simulation { during: during.into(), source }
    }

    pub fn player(during: impl Into<String>, status: quaver::Status) -> Self {
        Error::Player { during: during.into(), status }
    }

    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }
}

/// Reads a whole file, naming it on failure.
pub fn read(path: &std::path::Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| Error::io(path, e))
}

/// Writes a whole file, naming it on failure.
pub fn write(path: &std::path::Path, bytes: impl AsRef<[u8]>) -> Result<()> {
    std::fs::write(path, bytes).map_err(|e| Error::io(path, e))
}

/// Creates a directory and its parents, naming it on failure.
pub fn create_dir_all(path: &std::path::Path) -> Result<()> {
    std::fs::create_dir_all(path).map_err(|e| Error::io(path, e))
}
