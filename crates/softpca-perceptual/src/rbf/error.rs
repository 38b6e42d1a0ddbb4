//! Why RBF construction, training or evaluation failed.

/// Errors of RBF construction, training and evaluation.
#[derive(Debug, thiserror::Error)]
pub enum RbfError {
    /// Inconsistent sizes.
    #[error("RBF shape: {0}")]
    Shape(String),
    /// A hyperparameter is out of range.
    #[error("RBF parameter: {0}")]
    Parameter(String),
    /// Too few samples for the requested centres or folds.
    #[error("RBF training: {0}")]
    NotEnoughSamples(String),
    /// A value is NaN or infinite.
    #[error("RBF: non-finite {0}")]
    NotFinite(String),
    /// k-means failed.
    #[error("RBF k-means: {0}")]
    KMeans(String),
    /// The least-squares system could not be solved.
    #[error("RBF least squares: {0}")]
    Solve(String),
    /// An error from linfa.
    #[cfg(feature = "train")]
    #[error(transparent)]
    Linfa(#[from] linfa::Error),
}
