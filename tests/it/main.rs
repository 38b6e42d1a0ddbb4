//! Workspace integration tests: one binary, one module per area.

mod brdf;
mod editing;
mod pca;
