//! [`Error`]: everything the curated API of the crate root can fail with, one enum.

/// Any failure of loading, training, editing or writing, for programs that use the curated root
/// (`softpca::setup::Models`, `softpca::EditSession`, …) and want one error type; each variant keeps its typed
/// source.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Finding, loading or training the models.
    #[error(transparent)]
    Setup(#[from] crate::setup::SetupError),
    /// A model file.
    #[error(transparent)]
    Model(#[from] crate::models::ModelError),
    /// Training.
    #[error(transparent)]
    Train(#[from] crate::train::TrainError),
    /// An edit.
    #[error(transparent)]
    Edit(#[from] softpca_edit::error::EditError),
    /// Reading or writing a MERL file.
    #[error(transparent)]
    Merl(#[from] brdf_core::io::MerlError),
}
