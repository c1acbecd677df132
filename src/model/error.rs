//! [`ModelError`] and [`MeshObjectError`]: the errors of the model subsystem, in a leaf of
//! its own so that the files that build the robot and the objects, and the types they
//! share, can all return them without importing one another.

/// Errors of the model subsystem.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// A hand name that is not one of `allegro`, `hand1`, `hand2`.
    #[error("unknown hand '{0}' (expected one of: allegro, hand1, hand2)")]
    UnknownHand(String),
    /// An object name that is not built in.
    #[error("unknown object '{name}' (expected one of: {known})")]
    UnknownObject {
        /// The name asked for.
        name: String,
        /// The built-in names, comma separated.
        known: String,
    },
    /// MuJoCo refused the generated or given MJCF.
    #[error("MuJoCo could not load the model: {0}")]
    Load(String),
    /// The MJCF lacks a body, joint or site the robot spec names.
    #[error("model has no {kind} named '{name}'")]
    Missing {
        /// `joint`, `actuator`, `body` or `site`.
        kind: &'static str,
        /// The missing name.
        name: String,
    },
    /// A user mesh object that cannot be built.
    #[error(transparent)]
    MeshObject(#[from] MeshObjectError),
}

/// Why a `[object_mesh]` table cannot give an object.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshObjectError {
    /// An option out of range.
    #[error("invalid object_mesh: {0}")]
    Invalid(String),
    /// The file was never loaded into the table.
    #[error(
        "object_mesh '{file}' is not loaded (load it with palpate::object_file::load_mesh_object)"
    )]
    NotLoaded {
        /// The file.
        file: String,
    },
}
